//! Errors of the network crate.
use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum NetError {
    /// A tensor or configuration with the wrong shape (message says which and what was expected).
    #[error("shape error: {0}")]
    Shape(String),
    /// A configuration value out of range.
    #[error("invalid network configuration: {0}")]
    Config(String),
    /// A name that is not one of the accepted values (model, precision, layout).
    #[error("unknown {what} {got:?}: expected one of {expected}")]
    UnknownName { what: &'static str, got: String, expected: &'static str },
    /// A CUDA device that libtorch does not see (`name` as `--device` spells it).
    #[error("device {name}: libtorch sees {available} CUDA device(s)")]
    DeviceMissing { name: String, available: i64 },
    /// Reading a fixture or checkpoint file failed.
    #[error("{}: {source}", path.display())]
    Io { path: PathBuf, source: std::io::Error },
    /// A fixture file is not what its format promises.
    #[error("{}: {message}", path.display())]
    Fixture { path: PathBuf, message: String },
    /// libtorch reported an error.
    #[error("libtorch: {0}")]
    Torch(#[from] tch::TchError),
}
