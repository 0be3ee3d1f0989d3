//! `grasp export`: a TorchScript module traced from our network (batch norm folded, fp32), that
//! `torch.jit.load` in Python and `torch::jit::load` in C++ read. Input `[N, C, S, S]` prepared
//! as the data pipeline does (`[depth, r, g, b]`, see `grasp_dataset::to_input`); outputs a
//! tuple of tensors, for each scale (0 = S first) `quality, angle` (paper net: `[N, K, H, W]`
//! angle-class scores) or `quality, cos2, sin2` (GR-ConvNet), then `width`. A JSON file beside
//! the module (`model.pt.json`) says the same for programs.
use crate::checkpoint::Checkpoint;
use crate::error::{Result, TrainError};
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

/// The outputs of a network as the flat list the traced module returns.
pub fn flatten(out: &NetOutput) -> Vec<Tensor> {
    let mut v = Vec::new();
    for s in &out.scales {
        v.push(s.quality.shallow_clone());
        for t in [&s.angle, &s.cos2, &s.sin2].into_iter().flatten() {
            v.push(t.shallow_clone());
        }
        v.push(s.width.shallow_clone());
    }
    v
}

/// Names of [`flatten`]'s tensors, e.g. `scale0.quality`.
pub fn output_names(out: &NetOutput) -> Vec<String> {
    let mut v = Vec::new();
    for (i, s) in out.scales.iter().enumerate() {
        v.push(format!("scale{i}.quality"));
        for (name, t) in [("angle", &s.angle), ("cos2", &s.cos2), ("sin2", &s.sin2)] {
            if t.is_some() {
                v.push(format!("scale{i}.{name}"));
            }
        }
        v.push(format!("scale{i}.width"));
    }
    v
}

/// The inference model of a checkpoint, as traced (fp32 on the CPU).
pub fn inference_model(ckpt: &Checkpoint) -> Result<InferenceModel> {
    let (vs, _) = ckpt.load_model(Device::Cpu)?;
    Ok(InferenceModel::with_options(
        &vs,
        &ckpt.meta.net,
        InferenceOptions::fastest(Device::Cpu, Precision::Fp32),
    )?)
}

/// Traces the checkpoint's network and saves the module at `out` (atomically) and its
/// description at `out` + `.json`.
pub fn export(checkpoint: &Path, out: &Path) -> Result<ExportInfo> {
    let ckpt = Checkpoint::open(checkpoint)?;
    let model = inference_model(&ckpt)?;
    let meta = &ckpt.meta;
    let shape = [1, meta.net.input_channels, meta.crop.size as i64, meta.crop.size as i64];
    let example = Tensor::zeros(shape, (Kind::Float, Device::Cpu));
    let names = output_names(&model.forward(&example));
    let mut closure = |inputs: &[Tensor]| flatten(&model.forward(&inputs[0]));
    let module = tch::no_grad(|| {
        CModule::create_by_tracing("GraspNet", "forward", &[example.shallow_clone()], &mut closure)
    })?;
    crate::fsutil::write_via_temp(out, |tmp| module.save(tmp).map_err(TrainError::from))?;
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
    crate::fsutil::write_json(&sidecar_of(out), &info)?;
    Ok(info)
}

pub fn sidecar_of(module: &Path) -> PathBuf {
    PathBuf::from(format!("{}.json", module.display()))
}

/// Runs an exported module (as any libtorch program would) and returns its flat outputs.
pub fn run_module(module: &Path, input: &Tensor) -> Result<Vec<Tensor>> {
    let m = CModule::load(module)?;
    let out = tch::no_grad(|| m.forward_is(&[tch::IValue::Tensor(input.shallow_clone())]))?;
    match out {
        tch::IValue::Tuple(v) | tch::IValue::GenericList(v) => v
            .into_iter()
            .map(|iv| match iv {
                tch::IValue::Tensor(t) => Ok(t),
                other => Err(TrainError::Config(format!(
                    "{}: output is not a tensor: {other:?}",
                    module.display()
                ))),
            })
            .collect(),
        tch::IValue::Tensor(t) => Ok(vec![t]),
        other => Err(TrainError::Config(format!("{}: unexpected output {other:?}", module.display()))),
    }
}
