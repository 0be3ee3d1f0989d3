//! Errors of the server; each says which upload or file is wrong and what was expected.
use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum ServeError {
    /// The request is wrong (a missing field, an image we cannot read, images that disagree):
    /// answered with HTTP 400.
    #[error("{0}")]
    BadRequest(String),
    #[error(transparent)]
    Infer(#[from] grasp_infer::InferError),
    #[error(transparent)]
    Pose(#[from] robot_pose::PoseError),
    #[error("{}: {source}", path.display())]
    Io { path: PathBuf, source: std::io::Error },
    #[error("cannot listen on {addr}: {source}")]
    Bind { addr: std::net::SocketAddr, source: std::io::Error },
    #[error("the server thread on {addr} panicked")]
    ServerThread { addr: std::net::SocketAddr },
    /// A benchmark request that did not get a 200 answer.
    #[error("bench-serve: {0}")]
    Bench(String),
}

impl ServeError {
    pub(crate) fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Self::Io { path: path.into(), source }
    }

    /// The HTTP status this error is answered with.
    pub fn status(&self) -> u16 {
        match self {
            Self::BadRequest(_) | Self::Pose(_) => 400,
            _ => 500,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::ServeError;

    #[test]
    fn the_client_is_blamed_only_for_its_upload() {
        assert_eq!(ServeError::BadRequest("rgb: expected a PNG".into()).status(), 400);
        let io = ServeError::io("/tmp/x", std::io::Error::other("disk full"));
        assert_eq!(io.status(), 500);
        assert!(io.to_string().contains("/tmp/x"));
    }
}
