use crate::{cornell, jacquard, DatasetError, Sample};
use std::fmt;
use std::path::Path;
use std::str::FromStr;

/// A data set of RGB-D images with grasp rectangles. `get` decodes from disk on every call; wrap it
/// in [`crate::CachedDataset`] to keep decoded samples in memory.
pub trait Dataset: Send + Sync {
    fn len(&self) -> usize;
    fn get(&self, index: usize) -> Result<Sample, DatasetError>;
    fn sample_id(&self, index: usize) -> &str;
    fn object_id(&self, index: usize) -> &str;

    fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// False when object ids are only placeholders (Cornell without an object map: each image is
    /// its own "object"); the object-wise split then falls back to contiguous blocks (SPEC.md).
    fn object_ids_known(&self) -> bool {
        true
    }

    /// Index of the sample with this id.
    fn find(&self, id: &str) -> Option<usize> {
        (0..self.len()).find(|&i| self.sample_id(i) == id)
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum DatasetFormat {
    Cornell,
    Jacquard,
}

impl DatasetFormat {
    pub fn name(self) -> &'static str {
        match self {
            Self::Cornell => "cornell",
            Self::Jacquard => "jacquard",
        }
    }
}

impl fmt::Display for DatasetFormat {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for DatasetFormat {
    type Err = DatasetError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.to_ascii_lowercase().as_str() {
            "cornell" => Ok(Self::Cornell),
            "jacquard" => Ok(Self::Jacquard),
            _ => Err(DatasetError::InvalidArgument(format!(
                "unknown data set format {s:?}: expected \"cornell\" or \"jacquard\""
            ))),
        }
    }
}

/// Opens a data set folder with default options (Cornell: depth from `d.tiff`, else from the
/// point cloud without writing `d.tiff`; Jacquard: perfect depth).
pub fn open(format: DatasetFormat, path: &Path) -> Result<Box<dyn Dataset>, DatasetError> {
    Ok(match format {
        DatasetFormat::Cornell => Box::new(cornell::CornellDataset::open(path, &Default::default())?),
        DatasetFormat::Jacquard => Box::new(jacquard::JacquardDataset::open(path, &Default::default())?),
    })
}

/// Sorted sub-folders of `dir`.
pub(crate) fn sorted_subdirs(dir: &Path) -> Result<Vec<std::path::PathBuf>, DatasetError> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(dir).map_err(|e| DatasetError::io(dir, e))? {
        let e = e.map_err(|e| DatasetError::io(dir, e))?;
        if e.path().is_dir() {
            out.push(e.path());
        }
    }
    out.sort();
    Ok(out)
}

/// Sorted file names in `dir`.
pub(crate) fn file_names(dir: &Path) -> Result<Vec<String>, DatasetError> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(dir).map_err(|e| DatasetError::io(dir, e))? {
        let e = e.map_err(|e| DatasetError::io(dir, e))?;
        if e.path().is_file() {
            out.push(e.file_name().to_string_lossy().into_owned());
        }
    }
    out.sort();
    Ok(out)
}

pub(crate) fn read_bytes(path: &Path, what: &'static str) -> Result<Vec<u8>, DatasetError> {
    match std::fs::read(path) {
        Ok(b) => Ok(b),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            Err(DatasetError::MissingFile { path: path.to_path_buf(), what })
        }
        Err(e) => Err(DatasetError::io(path, e)),
    }
}

/// Reports dropped NaN rectangles once per file (the real Cornell set has them; they are
/// expected, so this is a note on stderr, never an error).
#[derive(Debug, Default)]
pub(crate) struct NanReporter {
    seen: std::sync::Mutex<std::collections::HashSet<(std::path::PathBuf, &'static str)>>,
}

impl NanReporter {
    pub(crate) fn report(&self, path: &Path, dropped: usize) {
        if dropped == 0 {
            return;
        }
        if self.first_time(path, "nan") {
            eprintln!("note: {}: dropped {dropped} rectangle(s) with NaN corners", path.display());
        }
    }

    /// A sample that is used although it cannot teach or test anything ([`depth_warning`],
    /// [`labels_warning`]): a warning on stderr, once per file.
    pub(crate) fn warn(&self, path: &Path, warning: Option<String>) {
        if let Some(w) = warning {
            if self.first_time(path, "warning") {
                eprintln!("warning: {}: {w}", path.display());
            }
        }
    }

    fn first_time(&self, path: &Path, kind: &'static str) -> bool {
        self.seen.lock().unwrap_or_else(|p| p.into_inner()).insert((path.to_path_buf(), kind))
    }
}

/// What is wrong with a depth image (before inpainting) that has no valid pixel: all NaN, 0 or
/// Jacquard's -1. Inpainting would turn it into a flat fake, so it is worth a word.
pub fn depth_warning(depth: &ndarray::Array2<f32>) -> Option<String> {
    depth.iter().all(|&v| crate::inpaint::is_hole(v)).then(|| {
        "the image has no depth (every pixel is NaN, 0 or -1): it is used with a flat made-up depth".into()
    })
}

/// A sample without a single positive rectangle (an empty `cpos.txt` or `grasps.txt`).
pub fn labels_warning(positives: usize) -> Option<String> {
    (positives == 0).then(|| "the image has no grasp rectangle: it only teaches where not to grasp".into())
}

pub(crate) fn check_same_size(
    rgb: &ndarray::Array3<u8>,
    rgb_path: &Path,
    other: (usize, usize),
    other_path: &Path,
) -> Result<(), DatasetError> {
    let (r, c, _) = rgb.dim();
    if (r, c) != other {
        return Err(DatasetError::SizeMismatch {
            rgb_path: rgb_path.to_path_buf(),
            depth_path: other_path.to_path_buf(),
            rgb_rows: r,
            rgb_cols: c,
            depth_rows: other.0,
            depth_cols: other.1,
        });
    }
    Ok(())
}

/// The optional `mask.png` beside an image, checked against the image's size.
pub(crate) fn read_optional_mask(
    mask_path: &Path,
    rgb: &ndarray::Array3<u8>,
    rgb_path: &Path,
) -> Result<Option<ndarray::Array2<bool>>, DatasetError> {
    if !mask_path.is_file() {
        return Ok(None);
    }
    let m = crate::io::read_mask(mask_path)?;
    check_same_size(rgb, rgb_path, m.dim(), mask_path)?;
    Ok(Some(m))
}
