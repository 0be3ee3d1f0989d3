//! The run folder. Everything a run writes lives under `--out DIR`:
//!
//! ```text
//! DIR/config.json                 the resolved TrainConfig
//! DIR/split.json                  sample ids of the train, validation and test parts
//! DIR/log.jsonl                   one EpochRecord per completed epoch
//! DIR/data/                       the generated synthetic set (--dataset synthetic without --path)
//! DIR/data-extra/synth-.../       the extra synthetic scenes of --extra-synthetic N
//! DIR/train.lock                  locked by the training process (one run per folder)
//! DIR/checkpoints/last.json + last.gNNNNNN.{safetensors,optim.safetensors}   after every epoch
//!                                 (the resume point; the sidecar names its generation's files)
//! DIR/checkpoints/best.json + best.gNNNNNN.safetensors        lowest validation loss so far
//! DIR/eval/eval.json              final evaluation of `best` on the test part (EvalReport)
//! DIR/eval/report.md              the report: tables of both sweeps, false-positive checks
//! DIR/eval/jaccard_sweep.png      success vs Jaccard threshold (fig. 9 style)
//! DIR/eval/angle_sweep.png        success vs angle threshold (fig. 10 style)
//! DIR/eval/training_curves.png    losses, validation success and learning rate per epoch
//! DIR/eval/images.jsonl           one grasp_metrics::ImageRecord per test image
//! DIR/outcome.json                the TrainOutcome (paths, epochs, best epoch, test summary)
//! ```
//!
//! `grasp eval` writes the same `eval.json`, `images.jsonl`, `report.md` and plots into
//! `DIR/eval-<dataset>[-<split>]/` (or `--out`). A checkpoint is named by its sidecar or
//! weights file, or by the run folder (meaning `best`).
use std::path::{Path, PathBuf};

#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RunLayout {
    pub root: PathBuf,
}

impl RunLayout {
    pub fn new(root: impl Into<PathBuf>) -> Self {
        Self { root: root.into() }
    }

    /// The run folder of a checkpoint file (`DIR/checkpoints/x.json` -> `DIR`).
    pub fn of_checkpoint(sidecar: &Path) -> Option<Self> {
        let dir = sidecar.parent()?;
        (dir.file_name()? == "checkpoints").then(|| Self::new(dir.parent().unwrap_or(Path::new("."))))
    }

    pub fn config(&self) -> PathBuf {
        self.root.join("config.json")
    }
    pub fn split(&self) -> PathBuf {
        self.root.join("split.json")
    }
    pub fn log(&self) -> PathBuf {
        self.root.join("log.jsonl")
    }
    pub fn data(&self) -> PathBuf {
        self.root.join("data")
    }
    pub fn checkpoints(&self) -> PathBuf {
        self.root.join("checkpoints")
    }
    pub fn last(&self) -> PathBuf {
        self.checkpoints().join("last.json")
    }
    pub fn best(&self) -> PathBuf {
        self.checkpoints().join("best.json")
    }
    pub fn eval_dir(&self) -> PathBuf {
        self.root.join("eval")
    }
}
