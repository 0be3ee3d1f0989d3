//! The reproduction of the paper's claims, `grasp reproduce`'s library: the run matrix (the paper
//! net, each ablation of its fig. 11, its label comparison and GR-ConvNet, on the synthetic
//! benchmark and the real Cornell and Jacquard samples, with several seeds), the runs'
//! fingerprints (a finished run whose configuration is unchanged is reused), the mean and spread
//! over seeds, the verdicts (a difference counts only beyond the spread) and the report
//! `docs/results/README.md` with its plots and `results.json`.
//!
//! Training and evaluation are `grasp-train`'s; this crate decides what to train and what the
//! results say. The CLI parses the arguments into a [`Request`] and prints [`Progress`].
//!
//! ```no_run
//! use grasp_reproduce::{reproduce, Budget, Request};
//! let req = Request::new(Budget::Quick, "../shared/datasets/cornell", "../shared/datasets/jacquard");
//! let readme = reproduce(&req, &mut |p| eprintln!("{p:?}")).unwrap();
//! println!("report: {}", readme.display());
//! ```
mod bank;
mod claims;
pub mod label_study;
mod matrix;
mod paper;
mod plan;
mod report;
mod request;
mod run;
mod stats;
#[cfg(test)]
mod test_support;

pub use bank::Bank;
pub use matrix::{base_config, fingerprint, runs, Budget, CurvePoint, RunResult, RunSpec, Variant, DATASETS};
pub use paper::{PaperFigure, PAPER_FIGURES};
pub use plan::{plan, Planned, Source};
pub use report::{write as write_report, Context};
pub use request::Request;
pub use run::{reproduce, Progress};
pub use stats::{compare, Decoder, Spread, Verdict};

use std::path::{Path, PathBuf};

/// What can stop a reproduction; each names the file or the argument at fault.
#[derive(Debug, thiserror::Error)]
pub enum ReproduceError {
    #[error("unknown budget {0:?}: expected quick or full")]
    UnknownBudget(String),
    #[error("--seeds must be at least 1")]
    NoSeeds,
    #[error("--datasets {0:?} selects no data set")]
    NoDataset(Vec<String>),
    #[error("--variants {0:?} selects no configuration")]
    NoVariant(Vec<String>),
    #[error("--only-seeds names seed {seed}, but --seeds {seeds} trains seeds 0 to {}", seeds - 1)]
    SeedOutOfRange { seed: u64, seeds: u64 },
    #[error("data folder {} is missing (set --cornell / --jacquard or GRASP_SHARED)", .0.display())]
    MissingData(PathBuf),
    #[error("cannot {action} {}: {source}", path.display())]
    Io { action: &'static str, path: PathBuf, source: std::io::Error },
    #[error("cannot serialise {}: {source}", path.display())]
    Json { path: PathBuf, source: serde_json::Error },
    #[error("the bank of finished runs {} is not a JSON list of run results: {source}", path.display())]
    Bank { path: PathBuf, source: serde_json::Error },
    /// Boxed: a training error is large, and this enum is the `Err` of every call.
    #[error("{what} {}: {source}", path.display())]
    Train { what: &'static str, path: PathBuf, source: Box<grasp_train::TrainError> },
    #[error("run {} produced no test evaluation", .0.display())]
    NoTestEvaluation(PathBuf),
    #[error("{}: the best-guess evaluation saw {best} images, the test evaluation {test}", checkpoint.display())]
    ImageCountMismatch { checkpoint: PathBuf, best: usize, test: usize },
}

impl ReproduceError {
    fn io(action: &'static str, path: &Path, source: std::io::Error) -> Self {
        Self::Io { action, path: path.to_path_buf(), source }
    }

    fn train(what: &'static str, path: &Path, source: grasp_train::TrainError) -> Self {
        Self::Train { what, path: path.to_path_buf(), source: Box::new(source) }
    }
}

/// Pretty JSON of `value`, for the file `path`.
fn to_json<T: serde::Serialize + ?Sized>(path: &Path, value: &T) -> Result<Vec<u8>, ReproduceError> {
    serde_json::to_vec_pretty(value)
        .map_err(|source| ReproduceError::Json { path: path.to_path_buf(), source })
}

/// Writes `path` atomically ([`grasp_core::atomic`]), creating its folder first.
fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), ReproduceError> {
    let dir = path.parent().unwrap_or(Path::new("."));
    std::fs::create_dir_all(dir).map_err(|e| ReproduceError::io("create", dir, e))?;
    grasp_core::atomic::write_bytes(path, bytes).map_err(|e| ReproduceError::io("write", path, e.source))
}
