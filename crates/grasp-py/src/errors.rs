//! Rust errors as Python exceptions: files that cannot be read are `OSError` (`FileNotFoundError`
//! when missing), malformed contents and bad arguments `ValueError`. The message is the Rust
//! error's, which names the file and, where known, the line.
use grasp_dataset::DatasetError;
use grasp_metrics::MetricsError;
use pyo3::exceptions::{PyFileNotFoundError, PyOSError, PyValueError};
use pyo3::PyErr;
use robot_pose::PoseError;

pub fn dataset(e: DatasetError) -> PyErr {
    let msg = e.to_string();
    match e {
        DatasetError::MissingFile { .. } => PyFileNotFoundError::new_err(msg),
        DatasetError::Io { .. } => PyOSError::new_err(msg),
        _ => PyValueError::new_err(msg),
    }
}

pub fn pose(e: PoseError) -> PyErr {
    let msg = e.to_string();
    let mut inner = &e;
    while let PoseError::Grasp { source, .. } = inner {
        inner = source;
    }
    match inner {
        PoseError::Io { source, .. } if source.kind() == std::io::ErrorKind::NotFound => {
            PyFileNotFoundError::new_err(msg)
        }
        PoseError::Io { .. } => PyOSError::new_err(msg),
        _ => PyValueError::new_err(msg),
    }
}

pub fn metrics(e: MetricsError) -> PyErr {
    let msg = e.to_string();
    match e {
        MetricsError::Io { .. } => PyOSError::new_err(msg),
        _ => PyValueError::new_err(msg),
    }
}

pub fn value(msg: impl Into<String>) -> PyErr {
    PyValueError::new_err(msg.into())
}
