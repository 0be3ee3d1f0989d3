//! The Jacquard layout: `ROOT/<objectid>/<view>_<objectid>_{RGB.png, perfect_depth.tiff,
//! stereo_depth.tiff, mask.png, grasps.txt}`, object folders possibly one level deeper
//! (`ROOT/Jacquard_Dataset_N/<objectid>/`, as the download unpacks).
use crate::dataset::{
    check_same_size, file_names, read_bytes, read_optional_mask, sorted_subdirs, NanReporter,
};
use crate::labels::{parse_jacquard_grasps, ParsedRects};
use crate::{inpaint, io, Dataset, DatasetError, Sample};
use std::path::{Path, PathBuf};

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum JacquardDepth {
    /// Rendered depth (no holes); what the anchors train on.
    #[default]
    Perfect,
    /// Simulated stereo depth; holes (-1) are inpainted.
    Stereo,
}

#[derive(Debug, Clone, Default)]
pub struct JacquardOptions {
    pub depth: JacquardDepth,
}

#[derive(Debug, Clone)]
struct Entry {
    id: String,
    object_id: String,
    dir: PathBuf,
}

#[derive(Debug)]
pub struct JacquardDataset {
    entries: Vec<Entry>,
    options: JacquardOptions,
    nan: NanReporter,
}

pub(crate) const LAYOUT: &str = "ROOT/<objectid>/<view>_<objectid>_RGB.png with _grasps.txt";

impl JacquardDataset {
    pub fn open(root: &Path, options: &JacquardOptions) -> Result<Self, DatasetError> {
        if !root.is_dir() {
            return Err(DatasetError::MissingFile { path: root.to_path_buf(), what: "data set folder" });
        }
        let mut entries = Vec::new();
        let mut dirs = vec![root.to_path_buf()];
        for d in sorted_subdirs(root)? {
            dirs.extend(sorted_subdirs(&d)?);
            dirs.push(d);
        }
        for dir in &dirs {
            for name in file_names(dir)? {
                let Some(id) = name.strip_suffix("_RGB.png") else { continue };
                // `<view>_<objectid>`; object ids have no '_', views are short numbers.
                let object_id = match id.split_once('_') {
                    Some((_, obj)) if !obj.is_empty() => obj.to_string(),
                    _ => dir.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default(),
                };
                entries.push(Entry { id: id.to_string(), object_id, dir: dir.clone() });
            }
        }
        if entries.is_empty() {
            return Err(DatasetError::Empty { path: root.to_path_buf(), format: "Jacquard", layout: LAYOUT });
        }
        entries.sort_by(|a, b| (&a.object_id, &a.id, &a.dir).cmp(&(&b.object_id, &b.id, &b.dir)));
        Ok(Self { entries, options: options.clone(), nan: NanReporter::default() })
    }

    fn path(&self, index: usize, suffix: &str) -> PathBuf {
        let e = &self.entries[index];
        e.dir.join(format!("{}_{suffix}", e.id))
    }

    pub fn grasps_path(&self, index: usize) -> PathBuf {
        self.path(index, "grasps.txt")
    }

    pub fn depth_path(&self, index: usize) -> PathBuf {
        match self.options.depth {
            JacquardDepth::Perfect => self.path(index, "perfect_depth.tiff"),
            JacquardDepth::Stereo => self.path(index, "stereo_depth.tiff"),
        }
    }

    pub fn labels(&self, index: usize) -> Result<ParsedRects, DatasetError> {
        if index >= self.entries.len() {
            return Err(DatasetError::IndexOutOfRange { index, len: self.entries.len() });
        }
        let p = self.grasps_path(index);
        let parsed = parse_jacquard_grasps(&read_bytes(&p, "grasps (grasps.txt)")?, &p)?;
        self.nan.report(&p, parsed.dropped_nan);
        self.nan.warn(&p, crate::dataset::labels_warning(parsed.rects.len()));
        Ok(parsed)
    }
}

impl Dataset for JacquardDataset {
    fn len(&self) -> usize {
        self.entries.len()
    }

    fn get(&self, index: usize) -> Result<Sample, DatasetError> {
        let grasps = self.labels(index)?;
        let rgb_path = self.path(index, "RGB.png");
        let rgb = io::read_rgb(&rgb_path)?;
        let depth_path = self.depth_path(index);
        if !depth_path.is_file() {
            return Err(DatasetError::MissingFile { path: depth_path, what: "depth TIFF" });
        }
        let mut depth = io::read_depth_tiff(&depth_path)?;
        self.nan.warn(&depth_path, crate::dataset::depth_warning(&depth));
        check_same_size(&rgb, &rgb_path, depth.dim(), &depth_path)?;
        inpaint::inpaint_depth(&mut depth);
        let mask = read_optional_mask(&self.path(index, "mask.png"), &rgb, &rgb_path)?;
        let e = &self.entries[index];
        Ok(Sample {
            id: e.id.clone(),
            object_id: e.object_id.clone(),
            rgb,
            depth,
            mask,
            positives: grasps.rects,
            negatives: Vec::new(),
        })
    }

    fn sample_id(&self, index: usize) -> &str {
        &self.entries[index].id
    }

    fn object_id(&self, index: usize) -> &str {
        &self.entries[index].object_id
    }
}
