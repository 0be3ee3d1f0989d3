//! `grasp import-grconvnet`: a GR-ConvNet3 model saved by the official PyTorch code (a pickled
//! `GenerativeResnet` from `torch.save(net)`, or a state dict) turned into one of our checkpoints.
//!
//! # Why Python reads the file
//! PyTorch files are pickles inside a zip (or, before 1.6, a bare pickle stream), and a pickle is
//! a program: loading one may run any code it names. A Rust reader would have to re-implement
//! both container formats, the pickle machine and PyTorch's storage rebuilding, and still stand
//! in for the official classes of a whole pickled model. Instead we run the PyTorch that `cargo
//! xtask` provisions (`python3`, the provisioned `torch` on `PYTHONPATH`, no other package) on
//! [`READER_SCRIPT`], which tries PyTorch's safe `weights_only` loader first and reads a whole
//! model with an unpickler that resolves only the classes such a file needs (torch.nn layers,
//! tensors, `OrderedDict`) and empty stand-ins for `inference.models.*`; anything else is refused
//! by name. It writes the tensors as safetensors, which Rust reads and checks key by key.
//!
//! # Decoding
//! The official evaluation multiplies the width output by 150 px, while its training divided the
//! label widths by S/2 (112 px at S = 224). Our checkpoint decodes with the training scale
//! (`width_max_px` = S/2), so our grasps are 112/150 of the width the official `post_process`
//! reports for the same network output.
use crate::checkpoint::{self, code_version, CheckpointMeta, FORMAT_VERSION};
use crate::config::{DatasetKind, TrainConfig};
use crate::error::{Result, TrainError};
use grasp_dataset::InputMode;
use grasp_net::ModelKind;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;
use tch::{nn::VarStore, Device, Tensor};

/// The Python program that reads a PyTorch file and writes its tensors as safetensors.
pub const READER_SCRIPT: &str = include_str!("../python/read_torch_weights.py");

#[derive(Clone, Debug)]
pub struct ImportRequest {
    /// The official file: pickled model or state dict (`.pt`, `.pth` or no extension).
    pub weights: PathBuf,
    /// Folder that receives `best.safetensors` and `best.json`.
    pub out: PathBuf,
    /// The input the model was trained on; `None` infers it from `conv1.weight` (4 = RGB-D,
    /// 1 = depth, 3 = RGB).
    pub input: Option<InputMode>,
}

#[derive(Clone, Debug, serde::Serialize)]
pub struct ImportOutcome {
    /// The sidecar of the written checkpoint.
    pub checkpoint: PathBuf,
    /// What the reader found (`state dict` or `pickled model (...)`).
    pub read: String,
    pub tensors: usize,
    pub channel_size: i64,
    pub input: InputMode,
    pub parameters: i64,
}

/// The folder holding the `torch` package of the provisioned PyTorch: `$LIBTORCH/..` when
/// `LIBTORCH` names a pip-installed `torch` folder, else the parent of the libtorch this binary
/// was built against (xtask builds against the pip install). `None`: use python3's own torch.
pub fn torch_python_path() -> Option<PathBuf> {
    let at_run = std::env::var_os("LIBTORCH").map(PathBuf::from);
    let at_build =
        option_env!("GRASP_LIBTORCH_LIB").and_then(|l| Path::new(l).parent().map(Path::to_path_buf));
    [at_run, at_build]
        .into_iter()
        .flatten()
        .find(|torch| torch.join("__init__.py").is_file())
        .and_then(|torch| torch.parent().map(Path::to_path_buf))
}

/// `python3` (or `$GRASP_PYTHON`) with the provisioned torch on `PYTHONPATH`.
pub fn python_command() -> Command {
    let python = std::env::var("GRASP_PYTHON").unwrap_or_else(|_| "python3".into());
    let mut cmd = Command::new(python);
    if let Some(dir) = torch_python_path() {
        cmd.env("PYTHONPATH", dir);
    }
    cmd
}

/// Every tensor of a PyTorch file (state dict or pickled model), as float32 on the CPU, with the
/// reader's description of what it found.
pub fn read_torch_file(path: &Path, scratch_dir: &Path) -> Result<(BTreeMap<String, Tensor>, String)> {
    if !path.is_file() {
        return Err(TrainError::checkpoint(path, "no such file"));
    }
    std::fs::create_dir_all(scratch_dir).map_err(|e| TrainError::io(scratch_dir, e))?;
    static CALLS: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
    let n = CALLS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let tmp = scratch_dir.join(format!(".torch-import-{}-{n}.safetensors", std::process::id()));
    let mut cmd = python_command();
    cmd.arg("-c").arg(READER_SCRIPT).arg(path).arg(&tmp);
    let out = cmd.output().map_err(|e| {
        TrainError::checkpoint(
            path,
            format!(
                "cannot run {:?} to read the PyTorch file ({e}): install Python 3, or set GRASP_PYTHON",
                cmd.get_program()
            ),
        )
    })?;
    let result = parse_reader_output(path, &out, &tmp);
    let _ = std::fs::remove_file(&tmp);
    result
}

fn parse_reader_output(
    path: &Path,
    out: &std::process::Output,
    tmp: &Path,
) -> Result<(BTreeMap<String, Tensor>, String)> {
    let stderr = String::from_utf8_lossy(&out.stderr);
    if !out.status.success() {
        let msg = stderr.lines().rev().find(|l| !l.trim().is_empty()).unwrap_or("").trim();
        let hint = if stderr.contains("No module named 'torch'") {
            format!(
                "; python found no torch (PYTHONPATH={}): run `cargo xtask libtorch`, or set LIBTORCH to the \
                 pip-installed torch folder",
                torch_python_path().map_or("unset".into(), |p| p.display().to_string())
            )
        } else {
            String::new()
        };
        return Err(TrainError::checkpoint(path, format!("the PyTorch reader failed: {msg}{hint}")));
    }
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).map_err(|e| {
        TrainError::checkpoint(path, format!("the PyTorch reader printed no report ({e}); stderr: {stderr}"))
    })?;
    let read = report["read"].as_str().unwrap_or("?").to_string();
    let tensors = Tensor::read_safetensors(tmp)
        .map_err(|e| TrainError::checkpoint(path, format!("reading the converted tensors: {e}")))?;
    Ok((tensors.into_iter().collect(), read))
}

/// `(channel_size, input_channels)` from `conv1.weight`, `[channel_size, input_channels, 9, 9]`.
fn infer_sizes(path: &Path, tensors: &BTreeMap<String, Tensor>) -> Result<(i64, i64)> {
    let w = tensors.get("conv1.weight").ok_or_else(|| {
        let first = tensors.keys().next().map_or("none".to_string(), |k| format!("the first is {k}"));
        TrainError::checkpoint(
            path,
            format!("key conv1.weight is missing ({first}): not a GR-ConvNet3 model"),
        )
    })?;
    match w.size()[..] {
        [c, input, 9, 9] => Ok((c, input)),
        ref s => Err(TrainError::checkpoint(
            path,
            format!(
                "key conv1.weight has shape {s:?}; GR-ConvNet3's is [channel_size, input_channels, 9, 9]"
            ),
        )),
    }
}

/// Checks that `tensors` are exactly the variables of `vs` with their shapes; the error names
/// the first mismatching key (in sorted order) and how many others there are.
fn check_keys(path: &Path, vs: &VarStore, tensors: &BTreeMap<String, Tensor>, what: &str) -> Result<()> {
    let ours: BTreeMap<String, Tensor> = vs.variables().into_iter().collect();
    let mut problems: Vec<String> = Vec::new();
    for (name, mine) in &ours {
        match tensors.get(name) {
            None => {
                problems.push(format!("key {name} is missing (expected shape {:?} for {what})", mine.size()))
            }
            Some(t) if t.size() != mine.size() => problems.push(format!(
                "key {name} has shape {:?}; {what} expects {:?}",
                t.size(),
                mine.size()
            )),
            Some(_) => {}
        }
    }
    problems.extend(
        tensors
            .keys()
            .filter(|k| !ours.contains_key(*k))
            .map(|k| format!("key {k} is not a variable of {what}")),
    );
    match problems.split_first() {
        None => Ok(()),
        Some((first, [])) => Err(TrainError::checkpoint(path, first)),
        Some((first, rest)) => {
            Err(TrainError::checkpoint(path, format!("{first} (and {} more mismatches)", rest.len())))
        }
    }
}

fn input_for_channels(path: &Path, channels: i64) -> Result<InputMode> {
    [InputMode::Rgbd, InputMode::Depth, InputMode::Rgb]
        .into_iter()
        .find(|m| m.channels() as i64 == channels)
        .ok_or_else(|| {
            TrainError::checkpoint(
                path,
                format!(
                    "conv1.weight takes {channels} input channels: expected 4 (RGB-D), 1 (depth) or 3 (RGB)"
                ),
            )
        })
}

/// The training configuration an imported model is described by: the paper's schedule at
/// S = 224 (the official input), GR-ConvNet with binary labels (its training targets).
pub fn imported_config(out: &Path, channel_size: i64, input: InputMode) -> TrainConfig {
    let mut cfg = TrainConfig::paper(DatasetKind::Cornell);
    cfg.runtime.out = out.to_path_buf();
    cfg.experiment.set_input(input);
    cfg.experiment.set_model_and_labels(ModelKind::GrConvNet);
    cfg.experiment.net.base_channels = channel_size;
    cfg
}

/// Reads, checks and converts `req.weights`; writes `req.out/best.safetensors` and its sidecar.
pub fn import_grconvnet(req: &ImportRequest) -> Result<ImportOutcome> {
    if checkpoint::sidecar_path(&req.out).is_file() {
        return Err(TrainError::checkpoint(
            &req.out,
            "already holds a checkpoint (best.json): choose another --out or remove it",
        ));
    }
    let (tensors, read) = read_torch_file(&req.weights, &req.out)?;
    let path = req.weights.as_path();
    let (channel_size, channels) = infer_sizes(path, &tensors)?;
    let input = input_for_channels(path, channels)?;
    if let Some(want) = req.input {
        if want != input {
            return Err(TrainError::checkpoint(
                path,
                format!(
                    "--input {want} takes {} channels but conv1.weight takes {channels}",
                    want.channels()
                ),
            ));
        }
    }
    let cfg = imported_config(&req.out, channel_size, input);
    let vs = VarStore::new(Device::Cpu);
    let _net = grasp_net::try_build(&vs.root(), &cfg.experiment.net)?;
    let what = format!("GR-ConvNet3 with channel_size {channel_size} and {channels} input channels");
    check_keys(path, &vs, &tensors, &what)?;
    tch::no_grad(|| {
        for (name, mut mine) in vs.variables() {
            mine.copy_(&tensors[&name]);
        }
    });
    let sidecar = checkpoint::save(&req.out, "best", &vs, None, imported_meta(&cfg))?;
    Ok(ImportOutcome {
        checkpoint: sidecar,
        read,
        tensors: tensors.len(),
        channel_size,
        input,
        parameters: grasp_net::param_count(&vs),
    })
}

fn imported_meta(cfg: &TrainConfig) -> CheckpointMeta {
    CheckpointMeta {
        format_version: FORMAT_VERSION,
        code_version: code_version(),
        role: "best".into(),
        epoch: 0,
        config: cfg.clone(),
        net: cfg.experiment.net.clone(),
        encode: cfg.experiment.encode_config(),
        decode: cfg.experiment.decode_config(),
        crop: cfg.experiment.crop,
        val_loss: None,
        val_success: None,
        best_val_loss: None,
        best_epoch: None,
        schedule: cfg.experiment.schedule.plateau(),
        adam_step: 0,
        weights_file: String::new(),
        weights_hash: String::new(),
        optimizer_file: None,
        optimizer_hash: None,
        created_unix_s: 0,
    }
}
