//! The inference fast path: batch norm folded into the preceding conv, channels-last tensors and
//! weights, optional bf16, all under `no_grad`.
use std::str::FromStr;

use tch::{nn, Device, Kind, Tensor};

use crate::config::NetConfig;
use crate::error::NetError;
use crate::layers::{to_channels_last, Converter};
use crate::model::NetOutput;
use crate::net::Net;

/// Arithmetic precision of inference.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Precision {
    Fp32,
    /// bfloat16 weights and activations (fp32 sampling positions in the deformable conv).
    Bf16,
}

impl Precision {
    pub fn kind(self) -> Kind {
        match self {
            Precision::Fp32 => Kind::Float,
            Precision::Bf16 => Kind::BFloat16,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Precision::Fp32 => "fp32",
            Precision::Bf16 => "bf16",
        }
    }
}

impl FromStr for Precision {
    type Err = NetError;
    fn from_str(s: &str) -> Result<Self, NetError> {
        match s.to_ascii_lowercase().as_str() {
            "fp32" => Ok(Precision::Fp32),
            "bf16" => Ok(Precision::Bf16),
            _ => Err(NetError::UnknownName { what: "precision", got: s.into(), expected: "fp32, bf16" }),
        }
    }
}

/// Memory layout of activations and conv weights.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Layout {
    Nchw,
    ChannelsLast,
}

impl Layout {
    pub fn name(self) -> &'static str {
        match self {
            Layout::Nchw => "nchw",
            Layout::ChannelsLast => "channels-last",
        }
    }
}

impl FromStr for Layout {
    type Err = NetError;
    fn from_str(s: &str) -> Result<Self, NetError> {
        match s.to_ascii_lowercase().as_str() {
            "nchw" => Ok(Layout::Nchw),
            "channels-last" | "channels_last" | "nhwc" => Ok(Layout::ChannelsLast),
            _ => {
                Err(NetError::UnknownName { what: "layout", got: s.into(), expected: "nchw, channels-last" })
            }
        }
    }
}

/// How an [`InferenceModel`] runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct InferenceOptions {
    #[serde(skip, default = "cpu")]
    pub device: Device,
    pub precision: Precision,
    pub layout: Layout,
    pub fold_bn: bool,
    /// Winograd forms of the stride-1 3x3 and 9x9 convolutions where they apply
    /// ([`InferenceOptions::uses_winograd`]: the CPU in fp32; elsewhere asking is ignored): 2-4x
    /// fewer multiply-adds than oneDNN's direct convolutions, outputs within about 1e-5 relative
    /// of them.
    #[serde(default)]
    pub winograd: bool,
    /// FFT forms of the large-kernel (9x9) convolutions ([`InferenceOptions::uses_fft`]: the CPU
    /// in fp32), taken before their Winograd forms: about 1/20 of the direct convolution's
    /// multiply-adds in its products, outputs within about 1e-6 relative.
    #[serde(default)]
    pub fft: bool,
}

fn cpu() -> Device {
    Device::Cpu
}

impl InferenceOptions {
    /// The fastest path at `precision`: channels-last, folded batch norm, FFT and Winograd
    /// convolutions where they apply.
    pub fn fastest(device: Device, precision: Precision) -> Self {
        Self { device, precision, layout: Layout::ChannelsLast, fold_bn: true, winograd: true, fft: true }
    }

    /// What eager PyTorch does by default: NCHW, batch norm as a separate op, direct convolutions.
    pub fn eager(device: Device, precision: Precision) -> Self {
        Self { device, precision, layout: Layout::Nchw, fold_bn: false, winograd: false, fft: false }
    }

    /// Whether the Winograd convolutions run: asked for, on the CPU, in fp32 (the one place that
    /// decides; in bf16 its rounding would add to bf16's, and on CUDA cuDNN picks its own).
    pub fn uses_winograd(&self) -> bool {
        self.winograd && self.cpu_fp32()
    }

    /// Whether the FFT convolutions run: asked for, on the CPU, in fp32 (as Winograd, for the
    /// same reasons).
    pub fn uses_fft(&self) -> bool {
        self.fft && self.cpu_fp32()
    }

    fn cpu_fp32(&self) -> bool {
        self.device == Device::Cpu && self.precision == Precision::Fp32
    }
}

/// A trained net converted for inference. Owns copies of the weights: further training of the
/// source variables does not change it.
pub struct InferenceModel {
    net: Net,
    cfg: NetConfig,
    options: InferenceOptions,
}

impl InferenceModel {
    /// The fastest path ([`InferenceOptions::fastest`]) for weights trained with
    /// `build(&vs.root(), cfg)` (or loaded into such a var store).
    pub fn from_trained(
        vs: &nn::VarStore,
        cfg: &NetConfig,
        device: Device,
        precision: Precision,
    ) -> Result<Self, NetError> {
        Self::with_options(vs, cfg, InferenceOptions::fastest(device, precision))
    }

    pub fn with_options(
        vs: &nn::VarStore,
        cfg: &NetConfig,
        options: InferenceOptions,
    ) -> Result<Self, NetError> {
        let mut fresh = nn::VarStore::new(vs.device());
        let net = tch::no_grad(|| Net::new(&fresh.root(), cfg))?;
        if fresh.len() != vs.len() {
            return Err(NetError::Config(format!(
                "the trained var store has {} variables but a {} net with this configuration has {}",
                vs.len(),
                cfg.model,
                fresh.len()
            )));
        }
        let theirs = vs.variables();
        for (name, ours) in fresh.variables() {
            let size = theirs.get(&name).map(Tensor::size);
            if size.as_ref() != Some(&ours.size()) {
                return Err(NetError::Shape(format!(
                    "variable {name}: trained shape {size:?}, configuration expects {:?}",
                    ours.size()
                )));
            }
        }
        fresh.copy(vs)?;
        let cv = Converter {
            device: options.device,
            kind: options.precision.kind(),
            channels_last: options.layout == Layout::ChannelsLast,
            fold_bn: options.fold_bn,
            winograd: options.uses_winograd(),
            fft: options.uses_fft(),
        };
        let net = tch::no_grad(|| net.convert(&cv));
        Ok(Self { net, cfg: cfg.clone(), options })
    }

    pub fn config(&self) -> &NetConfig {
        &self.cfg
    }

    pub fn options(&self) -> &InferenceOptions {
        &self.options
    }

    /// `x` `[N, C, S, S]` on any device, any float kind. Outputs fp32, NCHW-contiguous, on the
    /// model's device.
    pub fn forward(&self, x: &Tensor) -> NetOutput {
        tch::no_grad(|| {
            let mut x = x.to_device(self.options.device).to_kind(self.options.precision.kind());
            if self.options.layout == Layout::ChannelsLast {
                x = to_channels_last(&x);
            }
            let out = self.net.forward_t(&x, false);
            NetOutput {
                scales: out.scales.iter().map(|s| s.map(|t| t.to_kind(Kind::Float).contiguous())).collect(),
            }
        })
    }
}

/// `cpu`, `cuda` (device 0) or `cuda:N`, any case, without asking libtorch what is there: the one
/// device parser of every command (`grasp_train::DeviceKind` and the `--device` texts), so that a
/// saved configuration naming a GPU still reads on a machine without one.
pub fn parse_device_name(s: &str) -> Result<Device, NetError> {
    let lower = s.to_ascii_lowercase();
    match lower.as_str() {
        "cpu" => Ok(Device::Cpu),
        "cuda" => Ok(Device::Cuda(0)),
        other => match other.strip_prefix("cuda:").and_then(|i| i.parse::<usize>().ok()) {
            Some(i) => Ok(Device::Cuda(i)),
            None => {
                Err(NetError::UnknownName { what: "device", got: s.into(), expected: "cpu, cuda, cuda:N" })
            }
        },
    }
}

/// The name [`parse_device_name`] reads back: `cpu`, `cuda` for device 0, `cuda:N`.
pub fn device_name(device: Device) -> String {
    match device {
        Device::Cpu => "cpu".into(),
        Device::Cuda(0) => "cuda".into(),
        Device::Cuda(i) => format!("cuda:{i}"),
        other => format!("{other:?}").to_ascii_lowercase(),
    }
}

/// `device` when libtorch can run on it: the CPU always, a CUDA device when libtorch sees it.
pub fn check_device(device: Device) -> Result<Device, NetError> {
    let available = tch::Cuda::device_count();
    match device {
        Device::Cpu => Ok(device),
        Device::Cuda(i) if (i as i64) < available => Ok(device),
        _ => Err(NetError::DeviceMissing { name: device_name(device), available }),
    }
}

/// [`parse_device_name`], then [`check_device`].
pub fn parse_device(s: &str) -> Result<Device, NetError> {
    check_device(parse_device_name(s)?)
}
