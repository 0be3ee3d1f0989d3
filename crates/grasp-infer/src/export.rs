//! `grasp export`: a TorchScript module traced from our network (batch norm folded, fp32), that
//! `torch.jit.load` in Python and `torch::jit::load` in C++ read. Tracing records the shapes
//! the Rust code computes, so the module takes exactly the traced input shape, `[1, C, S, S]`
//! (one image per call; `input_shape` in the JSON). Input prepared
//! as the data pipeline does (`[depth, r, g, b]`, see `grasp_dataset::to_input`); output one
//! tensor `[N, C_out, S, S]`, the full-scale maps stacked on the channels: quality, then the K
//! angle-class scores or cos 2theta and sin 2theta (the net's angle head), then width. A JSON
//! file beside the module (`model.pt.json`) says the same for programs.
use crate::checkpoint::ModelCheckpoint;
use crate::error::{InferError, Result};
use grasp_net::{InferenceModel, InferenceOptions, NetOutput, Precision};
use serde::Serialize;
use std::path::{Path, PathBuf};
use tch::{CModule, Device, Kind, Tensor};

#[derive(Clone, Debug, Serialize)]
pub struct ExportInfo {
    pub module: String,
    pub checkpoint: String,
    pub input_shape: [i64; 4],
    pub input_channels: String,
    pub outputs: Vec<String>,
    pub crop: grasp_dataset::CropConfig,
    pub decode: grasp_labels::DecodeConfig,
    pub code_version: String,
}

/// The full-scale maps concatenated along the channels, `[N, C_out, S, S]`: what the traced
/// module returns (TorchScript methods return one value; decoding needs only scale 0).
pub fn full_scale_stack(out: &NetOutput) -> Tensor {
    let s = out.full();
    let mut parts = vec![s.quality.shallow_clone()];
    parts.extend([&s.angle, &s.cos2, &s.sin2].into_iter().flatten().map(Tensor::shallow_clone));
    parts.push(s.width.shallow_clone());
    Tensor::cat(&parts, 1)
}

/// What each channel of [`full_scale_stack`] holds, as ranges: e.g. `quality: 0`,
/// `angle: 1..19` (class i = i * 180 / K degrees), `width: 19`.
pub fn output_channels(out: &NetOutput) -> Vec<String> {
    let s = out.full();
    let mut v = vec!["quality: 0".to_string()];
    let mut next = 1;
    for (name, t) in [("angle classes", &s.angle), ("cos2", &s.cos2), ("sin2", &s.sin2)] {
        if let Some(t) = t {
            let k = t.size()[1];
            v.push(if k == 1 { format!("{name}: {next}") } else { format!("{name}: {next}..{}", next + k) });
            next += k;
        }
    }
    v.push(format!("width (x width_max): {next}"));
    v
}

/// The inference model of a checkpoint, as traced (fp32 on the CPU, direct convolutions: under
/// the tracer the Winograd and FFT ones give way to them anyway, so this model computes exactly what the
/// exported module does).
pub fn inference_model(ckpt: &ModelCheckpoint) -> Result<InferenceModel> {
    let (vs, _) = ckpt.load_model(Device::Cpu)?;
    let options = InferenceOptions {
        winograd: false,
        fft: false,
        ..InferenceOptions::fastest(Device::Cpu, Precision::Fp32)
    };
    Ok(InferenceModel::with_options(&vs, &ckpt.meta.net, options)?)
}

/// Traces the checkpoint's network and saves the module at `out` (atomically) and its
/// description at `out` + `.json`.
pub fn export(checkpoint: &Path, out: &Path) -> Result<ExportInfo> {
    let ckpt = ModelCheckpoint::open(checkpoint)?;
    let model = inference_model(&ckpt)?;
    let meta = &ckpt.meta;
    let shape = [1, meta.net.input_channels, meta.crop.size_px as i64, meta.crop.size_px as i64];
    let example = Tensor::zeros(shape, (Kind::Float, Device::Cpu));
    let names = output_channels(&model.forward(&example));
    let mut closure = |inputs: &[Tensor]| vec![full_scale_stack(&model.forward(&inputs[0]))];
    // Under the tracer the deformable conv samples with tensor ops, which it records op by op
    // (its fused CPU kernel would be replayed as constants: grasp-net's `deform::native`).
    let module = tch::no_grad(|| {
        CModule::create_by_tracing("GraspNet", "forward", &[example.shallow_clone()], &mut closure)
    })?;
    crate::files::write_via_temp(out, |tmp| module.save(tmp).map_err(InferError::from), |_| {})?;
    let info = ExportInfo {
        module: out.display().to_string(),
        checkpoint: ckpt.sidecar.display().to_string(),
        input_shape: shape,
        input_channels: match meta.config.input {
            grasp_dataset::InputMode::Rgbd => "depth, r, g, b".into(),
            grasp_dataset::InputMode::Depth => "depth".into(),
            grasp_dataset::InputMode::Rgb => "r, g, b".into(),
        },
        outputs: names,
        crop: meta.crop,
        decode: meta.decode.clone(),
        code_version: crate::checkpoint::code_version(),
    };
    let sidecar = sidecar_of(out);
    crate::files::write_bytes(&sidecar, crate::files::json_text(&sidecar, &info)?.as_bytes(), |_| {})?;
    Ok(info)
}

pub fn sidecar_of(module: &Path) -> PathBuf {
    PathBuf::from(format!("{}.json", module.display()))
}

/// Runs an exported module (as any libtorch program would) on `input`.
pub fn run_module(module: &Path, input: &Tensor) -> Result<Tensor> {
    let m = CModule::load(module)?;
    Ok(tch::no_grad(|| m.forward_ts(&[input.shallow_clone()]))?)
}
