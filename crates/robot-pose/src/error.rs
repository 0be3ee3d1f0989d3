use std::path::PathBuf;

/// Everything that can go wrong between a file on disk and a gripper pose. Messages name the
/// file (or the origin given for in-memory text), the line where the parser knows it, and what
/// was expected.
#[derive(Debug, thiserror::Error)]
pub enum PoseError {
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// Malformed YAML or JSON, or a document with the wrong shape. `line` and `column` are 1-based
    /// and present when the parser reported them (the message then repeats them).
    #[error("{origin}: {message}")]
    Parse { origin: String, line: Option<usize>, column: Option<usize>, message: String },
    /// A well-formed camera_info with values we cannot use.
    #[error("{origin}: camera_info: {message}")]
    CameraInfo { origin: String, message: String },
    /// A transform that is not rigid (rotation not orthonormal, last row not 0 0 0 1, ...).
    #[error("{origin}: {message}")]
    Transform { origin: String, message: String },
    /// A depth image we cannot read or interpret.
    #[error("{origin}: depth image: {message}")]
    DepthImage { origin: String, message: String },
    #[error(
        "no valid depth (all zero, NaN or negative) in the {window_px}x{window_px} px window around \
         pixel ({u:.1}, {v:.1})"
    )]
    NoValidDepth { u: f64, v: f64, window_px: usize },
    #[error("pixel ({u:.1}, {v:.1}) is outside the {width_px}x{height_px} depth image")]
    OutsideImage { u: f64, v: f64, width_px: u32, height_px: u32 },
    #[error("invalid grasp: {0}")]
    InvalidGrasp(String),
    /// An error for one grasp of a list, with its 0-based index.
    #[error("grasp {index}: {source}")]
    Grasp {
        index: usize,
        #[source]
        source: Box<PoseError>,
    },
}

impl PoseError {
    /// `what` says what the document should have been ("camera_info", "transform").
    pub(crate) fn from_yaml(origin: &str, what: &str, e: &serde_yaml_ng::Error) -> Self {
        let loc = e.location();
        PoseError::Parse {
            origin: origin.to_string(),
            line: loc.as_ref().map(|l| l.line()),
            column: loc.as_ref().map(|l| l.column()),
            message: format!("{what} (YAML): {e}"),
        }
    }

    pub(crate) fn from_json(origin: &str, what: &str, e: &serde_json::Error) -> Self {
        // serde_json reports line 0 for errors that are not tied to a position.
        let line = (e.line() > 0).then_some(e.line());
        PoseError::Parse {
            origin: origin.to_string(),
            line,
            column: line.map(|_| e.column()),
            message: format!("{what} (JSON): {e}"),
        }
    }

    pub(crate) fn io(path: &std::path::Path, source: std::io::Error) -> Self {
        PoseError::Io { path: path.to_path_buf(), source }
    }
}
