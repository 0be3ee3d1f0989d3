//! Reading a checkpoint for inference: its sidecar `NAME.json` without the training-only parts
//! ([`ModelMeta`]: the network, crop, input mode and decoding), the weights file checked against
//! the sidecar's hash, and the weights loaded into the network. `grasp_train::checkpoint` writes
//! these files (and reads the rest of the sidecar, the optimizer state, for `--resume`).
use crate::error::{InferError, Result};
use crate::files::{file_hash, parse_json};
use grasp_dataset::{CropConfig, InputMode};
use grasp_labels::DecodeConfig;
use grasp_net::{GraspModel, NetConfig};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;
use tch::{nn::VarStore, Device, Tensor};

/// Version of the sidecar layout.
pub const FORMAT_VERSION: u32 = 1;

/// `git describe` of the program's build, set once by [`set_git_describe`].
static GIT_DESCRIBE: OnceLock<String> = OnceLock::new();

/// Records the `git describe` that [`code_version`] adds to the crate version. The `grasp` binary
/// calls it at start with the `GRASP_GIT_DESCRIBE` its build had (xtask sets it). The binary, not
/// this crate, reads that variable at compile time: read here, every commit recompiled this crate
/// and all the crates above it (minutes in release) instead of the binary's own crate alone. A
/// second call is ignored: one program, one build.
pub fn set_git_describe(describe: &str) {
    let _ = GIT_DESCRIBE.set(describe.to_string());
}

/// The code that wrote a checkpoint or export: the crate version, plus `git describe` when the
/// program recorded one ([`set_git_describe`]).
pub fn code_version() -> String {
    match GIT_DESCRIBE.get() {
        Some(g) if !g.is_empty() => format!("{} ({g})", env!("CARGO_PKG_VERSION")),
        _ => env!("CARGO_PKG_VERSION").to_string(),
    }
}

/// The part of the training configuration (`config` in the sidecar) that inference needs.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct InputSettings {
    /// The input channels the network was trained on.
    pub input: InputMode,
}

/// What inference reads of a checkpoint's sidecar: the same JSON that training writes
/// (`grasp_train::CheckpointMeta`), whose other fields are ignored.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ModelMeta {
    pub format_version: u32,
    pub code_version: String,
    /// `"best"` or `"last"`.
    pub role: String,
    /// Epochs completed when it was written.
    pub epoch: usize,
    pub config: InputSettings,
    pub net: NetConfig,
    pub decode: DecodeConfig,
    pub crop: CropConfig,
    pub weights_file: String,
    pub weights_hash: String,
}

/// `(name, generation)` of a tensor file named `NAME.gNNNNNN.safetensors` or
/// `NAME.gNNNNNN.optim.safetensors` (a checkpoint generation), else `None`.
pub fn parse_generation_file(file: &str) -> Option<(&str, u64)> {
    let stem = file.strip_suffix(".optim.safetensors").or_else(|| file.strip_suffix(".safetensors"))?;
    let (name, gen) = stem.rsplit_once(".g")?;
    let valid = !name.is_empty() && !gen.is_empty() && gen.bytes().all(|b| b.is_ascii_digit());
    valid.then(|| gen.parse().ok().map(|g| (name, g))).flatten()
}

/// The checkpoint name a tensor file belongs to: `last.g000003.optim.safetensors` -> `last`,
/// `best.safetensors` -> `best` (the layout before generations).
pub fn checkpoint_name(file: &str) -> Option<&str> {
    parse_generation_file(file)
        .map(|(n, _)| n)
        .or_else(|| file.strip_suffix(".optim.safetensors"))
        .or_else(|| file.strip_suffix(".safetensors"))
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
    match checkpoint_name(&file) {
        Some(name) => path.with_file_name(format!("{name}.json")),
        None => path.with_extension("json"),
    }
}

/// The file `file` beside `sidecar`, checked to exist and to have the hash the sidecar gives.
pub fn checked_file(sidecar: &Path, file: &str, hash: &str, what: &str) -> Result<PathBuf> {
    let p = sidecar.parent().unwrap_or(Path::new(".")).join(file);
    if !p.is_file() {
        return Err(InferError::checkpoint(
            &p,
            format!("missing {what} file named by {}", sidecar.display()),
        ));
    }
    let got = file_hash(&p)?;
    if got != hash {
        return Err(InferError::checkpoint(
            &p,
            format!(
                "{what} file does not match its sidecar {} (hash {got}, expected {hash}): it was \
                 changed, truncated or written by an interrupted save",
                sidecar.display()
            ),
        ));
    }
    Ok(p)
}

/// A checkpoint as inference sees it: the sidecar's model settings and the checked weights.
#[derive(Clone, Debug)]
pub struct ModelCheckpoint {
    pub meta: ModelMeta,
    pub sidecar: PathBuf,
    pub weights: PathBuf,
}

impl ModelCheckpoint {
    /// Reads the sidecar of `path` (see [`sidecar_path`]), checks that its settings fit together
    /// and that the weights file exists and is the one it was written with.
    pub fn open(path: &Path) -> Result<Self> {
        Self::open_with::<serde::de::IgnoredAny>(path).map(|(ckpt, _)| ckpt)
    }

    /// [`ModelCheckpoint::open`], and the same sidecar text read as a `T` too (training's whole
    /// sidecar): one read, so both describe the same file even while a run replaces it.
    pub fn open_with<T: serde::de::DeserializeOwned>(path: &Path) -> Result<(Self, T)> {
        let sidecar = sidecar_path(path);
        if !sidecar.is_file() {
            return Err(InferError::checkpoint(
                &sidecar,
                format!(
                    "missing checkpoint sidecar (expected the JSON written beside {} by `grasp train`)",
                    path.display()
                ),
            ));
        }
        let text = std::fs::read_to_string(&sidecar).map_err(|e| InferError::io(&sidecar, e))?;
        let meta: ModelMeta = parse_json(&sidecar, &text, "checkpoint sidecar")?;
        if meta.format_version != FORMAT_VERSION {
            return Err(InferError::checkpoint(
                &sidecar,
                format!(
                    "format_version {} is not supported (expected {FORMAT_VERSION})",
                    meta.format_version
                ),
            ));
        }
        // Checked before any tensor is touched: an edited sidecar must not reach libtorch.
        crate::predictor::check_settings(&meta.net, &meta.crop, meta.config.input, &meta.decode).map_err(
            |e| InferError::checkpoint(&sidecar, format!("the sidecar's settings do not fit together: {e}")),
        )?;
        let weights = checked_file(&sidecar, &meta.weights_file, &meta.weights_hash, "weights")?;
        let whole = parse_json(&sidecar, &text, "checkpoint sidecar")?;
        Ok((Self { meta, sidecar, weights }, whole))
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
        .map_err(|e| InferError::checkpoint(path, format!("not a readable safetensors file: {e}")))?;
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
        return Err(InferError::KeyMismatch { path: path.to_path_buf(), missing, unexpected, shapes });
    }
    tch::no_grad(|| {
        for (mut mine, t) in pairs {
            mine.copy_(&t);
        }
    });
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    /// The crate version alone until the program records its build's `git describe`, then both;
    /// the first record stays (the only test here that sets it).
    #[test]
    fn the_code_version_carries_the_recorded_describe() {
        let crate_version = env!("CARGO_PKG_VERSION");
        assert_eq!(code_version(), crate_version);
        set_git_describe("8456e0d-dirty");
        set_git_describe("later");
        assert_eq!(code_version(), format!("{crate_version} (8456e0d-dirty)"));
    }

    /// A sidecar as `grasp train` writes it: the training parts (the rest of `config`, the
    /// schedule, the optimizer file) are there and ignored; the model parts are read.
    #[test]
    fn a_training_sidecar_reads_without_its_training_parts() {
        let net = NetConfig::paper(4);
        let text = json!({
            "format_version": 1, "code_version": "0.1.0", "role": "last", "epoch": 3,
            "config": { "input": "Rgbd", "epochs": 30, "lr": 0.001, "out": "runs/x", "device": "cpu" },
            "net": net, "encode": { "anything": 1 }, "decode": DecodeConfig::new(32),
            "crop": CropConfig { size_px: 32, ..CropConfig::default() },
            "schedule": { "lr": 0.001 }, "adam_step": 12, "val_loss": null,
            "weights_file": "last.g000001.safetensors", "weights_hash": "00",
            "optimizer_file": "last.g000001.optim.safetensors", "optimizer_hash": "11",
        });
        let meta: ModelMeta = serde_json::from_value(text.clone()).unwrap();
        assert_eq!((meta.epoch, meta.config.input, meta.crop.size_px), (3, InputMode::Rgbd, 32));
        assert_eq!(meta.net, net);
        let mut no_input = text;
        no_input["config"].as_object_mut().unwrap().remove("input");
        let e = serde_json::from_value::<ModelMeta>(no_input).unwrap_err().to_string();
        assert!(e.contains("input"), "{e}");
    }

    #[test]
    fn every_name_of_a_checkpoint_means_its_sidecar() {
        let d = Path::new("/nonexistent/run/checkpoints");
        for f in ["best.safetensors", "best.g000002.safetensors", "best.json"] {
            assert_eq!(sidecar_path(&d.join(f)), d.join("best.json"), "{f}");
        }
        assert_eq!(sidecar_path(&d.join("last.g000003.optim.safetensors")), d.join("last.json"));
    }
}
