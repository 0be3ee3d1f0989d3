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
use crate::fsutil::{fault_point, file_hash, read_json, write_json, write_via_temp};
use crate::schedule::Plateau;
use grasp_dataset::CropConfig;
use grasp_labels::{DecodeConfig, EncodeConfig};
use grasp_net::{GraspModel, NetConfig};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use tch::{nn::VarStore, Device, Tensor};

/// Version of the sidecar layout.
pub const FORMAT_VERSION: u32 = 1;

/// The code that wrote a checkpoint: the crate version, plus `git describe` when the build had
/// `GRASP_GIT_DESCRIBE` set (xtask sets it).
pub fn code_version() -> String {
    match option_env!("GRASP_GIT_DESCRIBE") {
        Some(g) if !g.is_empty() => format!("{} ({g})", env!("CARGO_PKG_VERSION")),
        _ => env!("CARGO_PKG_VERSION").to_string(),
    }
}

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

/// The sidecar of a checkpoint given as its `.safetensors`, its `.json`, a `checkpoints` folder
/// or a run folder (the last two mean `best`).
pub fn sidecar_path(path: &Path) -> PathBuf {
    if path.is_dir() {
        let inner = path.join("checkpoints");
        let dir = if inner.is_dir() { inner } else { path.to_path_buf() };
        return dir.join("best.json");
    }
    // `last.g000003.optim.safetensors`, `best.safetensors` and `best.json` all mean `best.json`.
    let file = path.file_name().map(|f| f.to_string_lossy().into_owned()).unwrap_or_default();
    match ckfiles::checkpoint_name(&file) {
        Some(name) => path.with_file_name(format!("{name}.json")),
        None => path.with_extension("json"),
    }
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
    file_hash(path)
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

/// A checkpoint's sidecar and the paths of its files, checked against their hashes.
#[derive(Clone, Debug)]
pub struct Checkpoint {
    pub meta: CheckpointMeta,
    pub sidecar: PathBuf,
    pub weights: PathBuf,
    pub optimizer: Option<PathBuf>,
}

impl Checkpoint {
    /// Reads the sidecar of `path` (see [`sidecar_path`]) and checks that the tensor files exist
    /// and are the ones it was written with.
    pub fn open(path: &Path) -> Result<Self> {
        let sidecar = sidecar_path(path);
        if !sidecar.is_file() {
            return Err(TrainError::checkpoint(
                &sidecar,
                format!(
                    "missing checkpoint sidecar (expected the JSON written beside {} by `grasp train`)",
                    path.display()
                ),
            ));
        }
        let meta: CheckpointMeta = read_json(&sidecar, "checkpoint sidecar")?;
        if meta.format_version != FORMAT_VERSION {
            return Err(TrainError::checkpoint(
                &sidecar,
                format!(
                    "format_version {} is not supported (expected {FORMAT_VERSION})",
                    meta.format_version
                ),
            ));
        }
        // Checked before any tensor is touched: an edited sidecar must not reach libtorch.
        crate::predictor::check_settings(&meta.net, &meta.crop, meta.config.input, &meta.decode).map_err(
            |e| TrainError::checkpoint(&sidecar, format!("the sidecar's settings do not fit together: {e}")),
        )?;
        let dir = sidecar.parent().unwrap_or(Path::new(".")).to_path_buf();
        let check = |file: &str, hash: &str, what: &str| -> Result<PathBuf> {
            let p = dir.join(file);
            if !p.is_file() {
                return Err(TrainError::checkpoint(
                    &p,
                    format!("missing {what} file named by {}", sidecar.display()),
                ));
            }
            let got = file_hash(&p)?;
            if got != hash {
                return Err(TrainError::checkpoint(
                    &p,
                    format!(
                        "{what} file does not match its sidecar {} (hash {got}, expected {hash}): it was \
                         changed, truncated or written by an interrupted save",
                        sidecar.display()
                    ),
                ));
            }
            Ok(p)
        };
        let weights = check(&meta.weights_file, &meta.weights_hash, "weights")?;
        let optimizer = match (&meta.optimizer_file, &meta.optimizer_hash) {
            (Some(f), Some(h)) => Some(check(f, h, "optimizer state")?),
            _ => None,
        };
        Ok(Self { meta, sidecar, weights, optimizer })
    }

    /// Builds the network the checkpoint was trained with and loads its weights.
    pub fn load_model(&self, device: Device) -> Result<(VarStore, Box<dyn GraspModel>)> {
        let mut vs = VarStore::new(device);
        let net = grasp_net::try_build(&vs.root(), &self.meta.net)?;
        load_weights(&mut vs, &self.weights)?;
        Ok((vs, net))
    }
}

/// Reads a safetensors file into `vs`: every variable of `vs` must be in the file with its shape,
/// and the file must hold nothing else; otherwise the error lists the missing, unexpected and
/// wrong-shape keys.
pub fn load_weights(vs: &mut VarStore, path: &Path) -> Result<()> {
    let file = Tensor::read_safetensors(path)
        .map_err(|e| TrainError::checkpoint(path, format!("not a readable safetensors file: {e}")))?;
    let mut theirs: BTreeMap<String, Tensor> = file.into_iter().collect();
    let ours = vs.variables();
    let mut names: Vec<&String> = ours.keys().collect();
    names.sort();
    let (mut missing, mut shapes, mut pairs) = (Vec::new(), Vec::new(), Vec::new());
    for name in names {
        let mine = &ours[name];
        match theirs.remove(name) {
            None => missing.push(name.clone()),
            Some(t) if t.size() != mine.size() => {
                shapes.push(format!("{name} (file {:?}, network {:?})", t.size(), mine.size()))
            }
            Some(t) => pairs.push((mine.shallow_clone(), t)),
        }
    }
    let unexpected: Vec<String> = theirs.into_keys().collect();
    if !missing.is_empty() || !unexpected.is_empty() || !shapes.is_empty() {
        return Err(TrainError::KeyMismatch { path: path.to_path_buf(), missing, unexpected, shapes });
    }
    tch::no_grad(|| {
        for (mut mine, t) in pairs {
            mine.copy_(&t);
        }
    });
    Ok(())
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
