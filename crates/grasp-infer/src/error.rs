//! Errors of inference. Each names the file (and where known the key or line).
use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum InferError {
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
    Pose(#[from] robot_pose::PoseError),
    #[error("invalid configuration: {0}")]
    Config(String),
    /// The weights file does not hold the variables the configured network has.
    #[error("{}: the checkpoint does not fit the network{}", path.display(), describe_mismatch(missing, unexpected, shapes))]
    KeyMismatch { path: PathBuf, missing: Vec<String>, unexpected: Vec<String>, shapes: Vec<String> },
    /// A checkpoint that cannot be read as one (truncated, wrong format, files that disagree).
    #[error("{}: {message}", path.display())]
    Checkpoint { path: PathBuf, message: String },
    /// libtorch refused the forward pass of inference (predict, eval).
    #[error("libtorch failed in the forward pass: {0}")]
    Inference(String),
    #[error("{}: cannot write the image: {message}", path.display())]
    Image { path: PathBuf, message: String },
}

impl InferError {
    pub(crate) fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Self::Io { path: path.into(), source }
    }

    pub(crate) fn checkpoint(path: impl Into<PathBuf>, message: impl ToString) -> Self {
        Self::Checkpoint { path: path.into(), message: message.to_string() }
    }
}

fn list(what: &str, names: &[String]) -> String {
    const SHOWN: usize = 12;
    if names.is_empty() {
        return String::new();
    }
    let mut s = format!(
        "; {} {what} key(s): {}",
        names.len(),
        names.iter().take(SHOWN).cloned().collect::<Vec<_>>().join(", ")
    );
    if names.len() > SHOWN {
        s.push_str(&format!(", ... ({} more)", names.len() - SHOWN));
    }
    s
}

/// The tail of a key-mismatch message: the missing, unexpected and wrong-shape keys (at most 12
/// of each shown). Also the text of `grasp_train::TrainError::KeyMismatch` (the optimizer file).
pub fn describe_mismatch(missing: &[String], unexpected: &[String], shapes: &[String]) -> String {
    format!("{}{}{}", list("missing", missing), list("unexpected", unexpected), list("wrong-shape", shapes))
}

pub type Result<T, E = InferError> = std::result::Result<T, E>;

/// An atomic write's I/O failure is an I/O error of the file it names.
impl From<grasp_core::atomic::AtomicWriteError> for InferError {
    fn from(e: grasp_core::atomic::AtomicWriteError) -> Self {
        Self::io(e.path, e.source)
    }
}
