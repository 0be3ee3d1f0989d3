use std::path::PathBuf;

/// What can go wrong in this crate: reading a fixture file, a bad configuration or a depth image
/// without a usable table. Messages name the file (or origin) and, where known, the line.
#[derive(Debug, thiserror::Error)]
pub enum MetricsError {
    /// The I/O error is in the message, not chained, so it is printed once.
    #[error("{}: {error}", path.display())]
    Io { path: PathBuf, error: std::io::Error },
    /// Malformed JSON or a document of the wrong shape; `line` and `column` are 1-based and
    /// present when the parser knew them (the message repeats them).
    #[error("{origin}: {message}")]
    Parse { origin: String, line: Option<usize>, column: Option<usize>, message: String },
    #[error("invalid sweep configuration: {0}")]
    Config(String),
    #[error("depth image: {0}")]
    Depth(String),
}

impl MetricsError {
    pub(crate) fn from_json(origin: &str, e: &serde_json::Error) -> Self {
        // serde_json reports line 0 for errors not tied to a position.
        let line = (e.line() > 0).then_some(e.line());
        MetricsError::Parse {
            origin: origin.to_string(),
            line,
            column: line.map(|_| e.column()),
            message: format!("expected {{\"cases\": [{{\"a\": [[x, y] x 4], \"b\": [[x, y] x 4], \"iou\": f, \"angle_diff_deg\": f}}]}}: {e}"),
        }
    }
}
