//! Errors of the training crate. Each names the file (and where known the key or line).
use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum TrainError {
    #[error("{}: {source}", path.display())]
    Io { path: PathBuf, source: std::io::Error },
    #[error("{}: {message}", path.display())]
    Json { path: PathBuf, message: String },
    #[error(transparent)]
    Dataset(#[from] grasp_dataset::DatasetError),
    #[error(transparent)]
    Net(#[from] grasp_net::NetError),
    #[error("libtorch: {0}")]
    Torch(#[from] tch::TchError),
    #[error(transparent)]
    Metrics(#[from] grasp_metrics::MetricsError),
    /// An inference error without a training counterpart (a forward pass libtorch refused in
    /// evaluation, robot poses, images).
    #[error(transparent)]
    Infer(grasp_infer::InferError),
    #[error("invalid configuration: {0}")]
    Config(String),
    /// The weights file does not hold the variables the configured network has.
    #[error("{}: the checkpoint does not fit the network{}", path.display(), grasp_infer::describe_mismatch(missing, unexpected, shapes))]
    KeyMismatch { path: PathBuf, missing: Vec<String>, unexpected: Vec<String>, shapes: Vec<String> },
    /// A checkpoint that cannot be read as one (truncated, wrong format, files that disagree).
    #[error("{}: {message}", path.display())]
    Checkpoint { path: PathBuf, message: String },
    #[error(
        "training stopped: the loss became {value} at epoch {epoch}, batch {batch}; {}",
        match kept { Some(p) => format!("the last good checkpoint is kept at {}", p.display()),
                     None => "no checkpoint had been written yet".to_string() }
    )]
    NonFiniteLoss { epoch: usize, batch: usize, value: f64, kept: Option<PathBuf> },
    /// libtorch refused an operation inside a training step (e.g. a diverged network).
    #[error(
        "training stopped: libtorch failed at epoch {epoch}, batch {batch}: {message}; {}",
        match kept { Some(p) => format!("the last good checkpoint is kept at {}", p.display()),
                     None => "no checkpoint had been written yet".to_string() }
    )]
    StepFailed { epoch: usize, batch: usize, message: String, kept: Option<PathBuf> },
    /// Another live process trains into the same run folder (it holds `path`).
    #[error(
        "{}: another `grasp train` is running in this folder ({holder}); wait for it to end or choose another --out",
        path.display()
    )]
    RunBusy { path: PathBuf, holder: String },
    #[error("{}: cannot write the plot: {message}", path.display())]
    Plot { path: PathBuf, message: String },
}

impl TrainError {
    pub(crate) fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Self::Io { path: path.into(), source }
    }

    pub(crate) fn checkpoint(path: impl Into<PathBuf>, message: impl ToString) -> Self {
        Self::Checkpoint { path: path.into(), message: message.to_string() }
    }
}

pub type Result<T, E = TrainError> = std::result::Result<T, E>;

/// An atomic write's I/O failure is an I/O error of the file it names.
impl From<grasp_core::atomic::AtomicWriteError> for TrainError {
    fn from(e: grasp_core::atomic::AtomicWriteError) -> Self {
        Self::io(e.path, e.source)
    }
}

/// Inference errors keep their kind where training has the same one (a checkpoint that does
/// not fit, a bad configuration, a file at fault), so both read the same.
impl From<grasp_infer::InferError> for TrainError {
    fn from(e: grasp_infer::InferError) -> Self {
        use grasp_infer::InferError as I;
        match e {
            I::Io { path, source } => Self::Io { path, source },
            I::Json { path, message } => Self::Json { path, message },
            I::Dataset(e) => Self::Dataset(e),
            I::Net(e) => Self::Net(e),
            I::Torch(e) => Self::Torch(e),
            I::Config(m) => Self::Config(m),
            I::KeyMismatch { path, missing, unexpected, shapes } => {
                Self::KeyMismatch { path, missing, unexpected, shapes }
            }
            I::Checkpoint { path, message } => Self::Checkpoint { path, message },
            other => Self::Infer(other),
        }
    }
}
