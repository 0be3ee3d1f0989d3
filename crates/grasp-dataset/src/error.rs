use std::path::PathBuf;

/// Everything that can go wrong reading or writing a data set. Each variant names the file.
#[derive(Debug, thiserror::Error)]
pub enum DatasetError {
    #[error("{path}: {source}")]
    Io { path: PathBuf, source: std::io::Error },
    #[error("{path}, line {line}: expected {expected}, found {text:?}")]
    MalformedLine { path: PathBuf, line: usize, text: String, expected: &'static str },
    #[error("{path}: {lines} corner lines, expected a multiple of 4 (4 corners per rectangle)")]
    OddCornerLines { path: PathBuf, lines: usize },
    #[error("{path}: missing {what}")]
    MissingFile { path: PathBuf, what: &'static str },
    #[error("{path}: cannot read image: {message}")]
    Image { path: PathBuf, message: String },
    #[error(
        "{depth_path} is {depth_rows}x{depth_cols} (rows x cols) but {rgb_path} is {rgb_rows}x{rgb_cols}"
    )]
    SizeMismatch {
        rgb_path: PathBuf,
        depth_path: PathBuf,
        rgb_rows: usize,
        rgb_cols: usize,
        depth_rows: usize,
        depth_cols: usize,
    },
    #[error("{path}: no {format} samples found (expected {layout})")]
    Empty { path: PathBuf, format: &'static str, layout: &'static str },
    #[error("sample index {index} is out of range (the data set has {len} samples)")]
    IndexOutOfRange { index: usize, len: usize },
    #[error("{0}")]
    InvalidArgument(String),
}

impl DatasetError {
    pub(crate) fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Self::Io { path: path.into(), source }
    }

    pub(crate) fn image(path: impl Into<PathBuf>, message: impl ToString) -> Self {
        Self::Image { path: path.into(), message: message.to_string() }
    }
}

/// An atomic write's I/O failure is an I/O error of the file it names.
impl From<grasp_core::atomic::AtomicWriteError> for DatasetError {
    fn from(e: grasp_core::atomic::AtomicWriteError) -> Self {
        Self::Io { path: e.path, source: e.source }
    }
}
