//! Checkpoints: the weights as safetensors (every var-store variable under its `nn::Path` name),
//! for `last` also the Adam moments, and a JSON sidecar `NAME.json` ([`CheckpointMeta`]) with the
//! full configuration, the code version, the schedule and the names and hashes of the tensor
//! files. A save switches the checkpoint as one unit: tensors under new names
//! (`NAME.gNNNNNN.safetensors`, see [`crate::ckfiles`]), then the atomic rename of the sidecar
//! that names them, then the deletion of the old files; a reader (or `--resume`) always sees a
//! complete checkpoint, the old or the new. The hashes catch files changed or truncated later.
use crate::adam::Adam;
use crate::ckfiles;
use crate::config::TrainConfig;
use crate::error::{Result, TrainError};
use crate::fsutil::{fault_point, write_json, write_via_temp};
use crate::schedule::Plateau;
use grasp_dataset::CropConfig;
use grasp_infer::checkpoint::{checked_file, ModelCheckpoint};
pub use grasp_infer::checkpoint::{code_version, load_weights, sidecar_path, FORMAT_VERSION};
use grasp_infer::files::file_hash;
use grasp_labels::{DecodeConfig, EncodeConfig};
use grasp_net::{GraspModel, NetConfig};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use tch::{nn::VarStore, Device, Tensor};

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CheckpointMeta {
    pub format_version: u32,
    pub code_version: String,
    /// `"best"` or `"last"`.
    pub role: String,
    /// Epochs completed when it was written.
    pub epoch: usize,
    pub config: TrainConfig,
    /// The network, label and crop settings actually used (derived from `config`; stored so that
    /// readers do not depend on how a later version derives them).
    pub net: NetConfig,
    pub encode: EncodeConfig,
    pub decode: DecodeConfig,
    pub crop: CropConfig,
    pub val_loss: Option<f64>,
    pub val_success: Option<f64>,
    pub best_val_loss: Option<f64>,
    pub best_epoch: Option<usize>,
    pub schedule: Plateau,
    pub adam_step: i64,
    pub weights_file: String,
    pub weights_hash: String,
    pub optimizer_file: Option<String>,
    pub optimizer_hash: Option<String>,
    pub created_unix_s: u64,
}

fn named_cpu(vs: &VarStore) -> Vec<(String, Tensor)> {
    let mut v: Vec<(String, Tensor)> = vs
        .variables()
        .into_iter()
        .map(|(k, t)| (k, t.detach().to_device(Device::Cpu).contiguous()))
        .collect();
    v.sort_by(|a, b| a.0.cmp(&b.0));
    v
}

fn write_tensors(path: &Path, tensors: &[(String, Tensor)]) -> Result<String> {
    write_via_temp(path, |tmp| Tensor::write_safetensors(tensors, tmp).map_err(TrainError::from))?;
    Ok(file_hash(path)?)
}

/// Saves checkpoint `name` into `dir` as one unit (see the module doc): the tensors of a new
/// generation (+ the optimizer file when `adam` is given), then the sidecar `dir/NAME.json` with
/// their names and hashes, then the removal of the files it no longer names. Returns the sidecar.
pub fn save(
    dir: &Path,
    name: &str,
    vs: &VarStore,
    adam: Option<&Adam>,
    mut meta: CheckpointMeta,
) -> Result<PathBuf> {
    std::fs::create_dir_all(dir).map_err(|e| TrainError::io(dir, e))?;
    let generation = ckfiles::next_generation(dir, name)?;
    meta.weights_file = ckfiles::generation_file(name, generation, false);
    meta.weights_hash = write_tensors(&dir.join(&meta.weights_file), &named_cpu(vs))?;
    (meta.optimizer_file, meta.optimizer_hash) = match adam {
        Some(a) => {
            let file = ckfiles::generation_file(name, generation, true);
            let state: Vec<(String, Tensor)> =
                a.state().into_iter().map(|(k, t)| (k, t.to_device(Device::Cpu).contiguous())).collect();
            let hash = write_tensors(&dir.join(&file), &state)?;
            (Some(file), Some(hash))
        }
        None => (None, None),
    };
    meta.created_unix_s =
        std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_secs());
    fault_point(&format!("save {name}: tensors written"));
    let sidecar = dir.join(format!("{name}.json"));
    write_json(&sidecar, &meta)?;
    fault_point(&format!("save {name}: switched"));
    ckfiles::remove_unnamed(dir, name)?;
    fault_point(&format!("save {name}: old files removed"));
    Ok(sidecar)
}

/// A checkpoint's sidecar and the paths of its files, checked against their hashes; `model` is
/// what inference reads of it (`grasp_infer`).
#[derive(Clone, Debug)]
pub struct Checkpoint {
    pub meta: CheckpointMeta,
    pub model: ModelCheckpoint,
    pub sidecar: PathBuf,
    pub weights: PathBuf,
    pub optimizer: Option<PathBuf>,
}

impl Checkpoint {
    /// Reads the sidecar of `path` (see [`sidecar_path`]) as inference does
    /// ([`ModelCheckpoint::open`]: settings and weights checked), then its training parts, and
    /// checks the optimizer file it names.
    pub fn open(path: &Path) -> Result<Self> {
        let (model, meta): (ModelCheckpoint, CheckpointMeta) = ModelCheckpoint::open_with(path)?;
        let optimizer = match (&meta.optimizer_file, &meta.optimizer_hash) {
            (Some(f), Some(h)) => Some(checked_file(&model.sidecar, f, h, "optimizer state")?),
            _ => None,
        };
        let (sidecar, weights) = (model.sidecar.clone(), model.weights.clone());
        Ok(Self { meta, model, sidecar, weights, optimizer })
    }

    /// Builds the network the checkpoint was trained with and loads its weights.
    pub fn load_model(&self, device: Device) -> Result<(VarStore, Box<dyn GraspModel>)> {
        Ok(self.model.load_model(device)?)
    }
}

/// Restores the Adam moments saved beside a `last` checkpoint.
pub fn load_optimizer(adam: &mut Adam, path: &Path) -> Result<()> {
    let file = Tensor::read_safetensors(path)
        .map_err(|e| TrainError::checkpoint(path, format!("not a readable safetensors file: {e}")))?;
    adam.load_state(file).map_err(|m| TrainError::KeyMismatch {
        path: path.to_path_buf(),
        missing: m.missing,
        unexpected: m.unexpected,
        shapes: m.shapes,
    })
}
