//! The Cornell layout: `ROOT/NN/pcdXXXX{r.png, d.tiff, cpos.txt, cneg.txt}` and, when `d.tiff` is
//! missing, the point cloud `pcdXXXX.txt`. Files may also sit directly in `ROOT`. The synthetic
//! generator adds an optional `pcdXXXXmask.png`, read when present.
use crate::dataset::{
    check_same_size, file_names, read_bytes, read_optional_mask, sorted_subdirs, NanReporter,
};
use crate::labels::{parse_cornell_rects, ParsedRects};
use crate::{inpaint, io, pcd, Dataset, DatasetError, Sample};
use std::collections::HashMap;
use std::path::{Path, PathBuf};

#[derive(Debug, Clone, Default)]
pub struct CornellOptions {
    /// When depth has to be built from the point cloud, write it as `pcdXXXXd.tiff` (atomically)
    /// so later loads read the TIFF.
    pub write_depth_tiff: bool,
    /// Image-to-object map: lines `<image> <object> [anything]`, `<image>` as `pcd0100`, `0100`
    /// or `100`; or JSON, `{"objects": {"pcd0100": "stapler", ...}}` (or the inner map alone).
    /// When `None`, `ROOT/objects.txt`, `ROOT/z.txt` or `ROOT/objects.json` is used if present.
    pub object_map: Option<PathBuf>,
}

#[derive(Debug, Clone)]
struct Entry {
    id: String,
    object_id: String,
    dir: PathBuf,
}

#[derive(Debug)]
pub struct CornellDataset {
    root: PathBuf,
    entries: Vec<Entry>,
    options: CornellOptions,
    objects_known: bool,
    nan: NanReporter,
}

pub(crate) const LAYOUT: &str = "ROOT/NN/pcdXXXXr.png with pcdXXXXcpos.txt";

/// `pcd0100r.png` -> `pcd0100`.
fn stem_of_rgb(name: &str) -> Option<&str> {
    let stem = name.strip_suffix("r.png")?;
    let digits = stem.strip_prefix("pcd")?;
    (!digits.is_empty() && digits.bytes().all(|b| b.is_ascii_digit())).then_some(stem)
}

impl CornellDataset {
    pub fn open(root: &Path, options: &CornellOptions) -> Result<Self, DatasetError> {
        if !root.is_dir() {
            return Err(DatasetError::MissingFile { path: root.to_path_buf(), what: "data set folder" });
        }
        let mut dirs = vec![root.to_path_buf()];
        dirs.extend(sorted_subdirs(root)?);
        let mut entries = Vec::new();
        let mut seen: HashMap<String, PathBuf> = HashMap::new();
        for dir in dirs {
            for name in file_names(&dir)? {
                let Some(stem) = stem_of_rgb(&name) else { continue };
                if let Some(prev) = seen.insert(stem.to_string(), dir.clone()) {
                    return Err(DatasetError::InvalidArgument(format!(
                        "image {stem} is in both {} and {}",
                        prev.display(),
                        dir.display()
                    )));
                }
                entries.push(Entry { id: stem.to_string(), object_id: stem.to_string(), dir: dir.clone() });
            }
        }
        if entries.is_empty() {
            return Err(DatasetError::Empty { path: root.to_path_buf(), format: "Cornell", layout: LAYOUT });
        }
        entries.sort_by(|a, b| a.id.cmp(&b.id));
        let map_path = options.object_map.clone().or_else(|| {
            ["objects.txt", "z.txt", "objects.json"].iter().map(|n| root.join(n)).find(|p| p.is_file())
        });
        let objects_known = match map_path {
            Some(p) => {
                let map = parse_object_map(&read_bytes(&p, "object map")?, &p)?;
                for e in &mut entries {
                    if let Some(o) = map.get(&image_number(&e.id)) {
                        e.object_id = o.clone();
                    }
                }
                true
            }
            None => false,
        };
        Ok(Self {
            root: root.to_path_buf(),
            entries,
            options: options.clone(),
            objects_known,
            nan: NanReporter::default(),
        })
    }

    pub fn root(&self) -> &Path {
        &self.root
    }

    fn path(&self, index: usize, suffix: &str) -> PathBuf {
        let e = &self.entries[index];
        e.dir.join(format!("{}{suffix}", e.id))
    }

    pub fn rgb_path(&self, index: usize) -> PathBuf {
        self.path(index, "r.png")
    }

    pub fn depth_path(&self, index: usize) -> PathBuf {
        self.path(index, "d.tiff")
    }

    pub fn point_cloud_path(&self, index: usize) -> PathBuf {
        self.path(index, ".txt")
    }

    pub fn positives_path(&self, index: usize) -> PathBuf {
        self.path(index, "cpos.txt")
    }

    pub fn negatives_path(&self, index: usize) -> PathBuf {
        self.path(index, "cneg.txt")
    }

    /// Positive and negative rectangles without decoding images (`cneg.txt` may be absent).
    pub fn labels(&self, index: usize) -> Result<(ParsedRects, ParsedRects), DatasetError> {
        self.check(index)?;
        let pos_path = self.positives_path(index);
        let pos = parse_cornell_rects(&read_bytes(&pos_path, "positive rectangles (cpos.txt)")?, &pos_path)?;
        let neg_path = self.negatives_path(index);
        let neg = if neg_path.is_file() {
            parse_cornell_rects(&read_bytes(&neg_path, "negative rectangles (cneg.txt)")?, &neg_path)?
        } else {
            ParsedRects::default()
        };
        self.nan.report(&pos_path, pos.dropped_nan);
        self.nan.report(&neg_path, neg.dropped_nan);
        self.nan.warn(&pos_path, crate::dataset::labels_warning(pos.rects.len()));
        Ok((pos, neg))
    }

    /// Depth in metres with holes inpainted: `d.tiff` if present, else built from the point cloud
    /// (and written as `d.tiff` when the options say so).
    pub fn load_depth(
        &self,
        index: usize,
        rows: usize,
        cols: usize,
    ) -> Result<(Array2f, PathBuf), DatasetError> {
        let tiff = self.depth_path(index);
        if tiff.is_file() {
            let mut d = io::read_depth_tiff(&tiff)?;
            self.nan.warn(&tiff, crate::dataset::depth_warning(&d));
            inpaint::inpaint_depth(&mut d);
            return Ok((d, tiff));
        }
        let cloud = self.point_cloud_path(index);
        if !cloud.is_file() {
            return Err(DatasetError::MissingFile {
                path: tiff,
                what: "depth (neither d.tiff nor the point cloud pcdXXXX.txt exists)",
            });
        }
        let mut d = pcd::parse_pcd_depth(&read_bytes(&cloud, "point cloud")?, &cloud, rows, cols)?;
        self.nan.warn(&cloud, crate::dataset::depth_warning(&d));
        inpaint::inpaint_depth(&mut d);
        if self.options.write_depth_tiff {
            io::write_depth_tiff(&tiff, &d)?;
        }
        Ok((d, cloud))
    }

    fn check(&self, index: usize) -> Result<(), DatasetError> {
        if index >= self.entries.len() {
            return Err(DatasetError::IndexOutOfRange { index, len: self.entries.len() });
        }
        Ok(())
    }
}

type Array2f = ndarray::Array2<f32>;

impl Dataset for CornellDataset {
    fn len(&self) -> usize {
        self.entries.len()
    }

    fn get(&self, index: usize) -> Result<Sample, DatasetError> {
        self.check(index)?;
        let (pos, neg) = self.labels(index)?;
        let rgb_path = self.rgb_path(index);
        let rgb = io::read_rgb(&rgb_path)?;
        let (rows, cols, _) = rgb.dim();
        let (depth, depth_path) = self.load_depth(index, rows, cols)?;
        check_same_size(&rgb, &rgb_path, depth.dim(), &depth_path)?;
        let mask = read_optional_mask(&self.path(index, "mask.png"), &rgb, &rgb_path)?;
        let e = &self.entries[index];
        Ok(Sample {
            id: e.id.clone(),
            object_id: e.object_id.clone(),
            rgb,
            depth,
            mask,
            positives: pos.rects,
            negatives: neg.rects,
        })
    }

    fn sample_id(&self, index: usize) -> &str {
        &self.entries[index].id
    }

    fn object_id(&self, index: usize) -> &str {
        &self.entries[index].object_id
    }

    fn object_ids_known(&self) -> bool {
        self.objects_known
    }
}

/// `pcd0100`, `0100`, `100` -> `100`.
fn image_number(token: &str) -> String {
    let digits = token.strip_prefix("pcd").unwrap_or(token);
    let trimmed = digits.trim_start_matches('0');
    if trimmed.is_empty() {
        "0".to_string()
    } else {
        trimmed.to_string()
    }
}

fn parse_json_object_map(bytes: &[u8], path: &Path) -> Result<HashMap<String, String>, DatasetError> {
    let bad = |line: usize, text: String| DatasetError::MalformedLine {
        path: path.to_path_buf(),
        line,
        text,
        expected: "a JSON object {\"objects\": {\"pcd0100\": \"object name\", ...}}",
    };
    let doc: serde_json::Value = serde_json::from_slice(bytes).map_err(|e| bad(e.line(), e.to_string()))?;
    let inner = doc.get("objects").unwrap_or(&doc);
    let obj = inner.as_object().ok_or_else(|| bad(1, "not a JSON object".into()))?;
    let mut map = HashMap::new();
    for (image, v) in obj {
        let name = v.as_str().ok_or_else(|| bad(1, format!("{image}: {v} is not a string")))?;
        let digits = image.strip_prefix("pcd").unwrap_or(image);
        if digits.is_empty() || !digits.bytes().all(|b| b.is_ascii_digit()) {
            return Err(bad(1, format!("{image:?} is not an image number like pcd0100")));
        }
        map.insert(image_number(image), name.to_string());
    }
    Ok(map)
}

fn parse_object_map(bytes: &[u8], path: &Path) -> Result<HashMap<String, String>, DatasetError> {
    if bytes.iter().find(|b| !b.is_ascii_whitespace()) == Some(&b'{') {
        return parse_json_object_map(bytes, path);
    }
    let mut map = HashMap::new();
    for (i, raw) in bytes.split(|&b| b == b'\n').enumerate() {
        let text = String::from_utf8_lossy(raw);
        let text = text.trim();
        if text.is_empty() || text.starts_with('#') {
            continue;
        }
        let mut toks = text.split_whitespace();
        let image = toks.next().unwrap_or_default();
        let digits = image.strip_prefix("pcd").unwrap_or(image);
        match toks.next() {
            Some(obj) if !digits.is_empty() && digits.bytes().all(|b| b.is_ascii_digit()) => {
                map.insert(image_number(image), obj.to_string());
            }
            _ => {
                return Err(DatasetError::MalformedLine {
                    path: path.to_path_buf(),
                    line: i + 1,
                    text: text.to_string(),
                    expected: "`<image number> <object id> [description]`",
                })
            }
        }
    }
    Ok(map)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_and_object_map() {
        assert_eq!(stem_of_rgb("pcd0100r.png"), Some("pcd0100"));
        assert_eq!(stem_of_rgb("pcd0100d.tiff"), None);
        assert_eq!(stem_of_rgb("pcdr.png"), None);
        let m = parse_object_map(b"0100 7 mug\r\npcd0101 7\n102 8 x\n", Path::new("z.txt")).unwrap();
        assert_eq!(m.get("100").map(String::as_str), Some("7"));
        assert_eq!(m.get(&image_number("pcd0101")).map(String::as_str), Some("7"));
        assert_eq!(m.get("102").map(String::as_str), Some("8"));
        assert!(parse_object_map(b"abc 1\n", Path::new("z.txt")).is_err());
    }
}
