//! The synthetic scenes as a data set: written to disk in the Cornell layout ([`generate`]), or
//! rendered on demand ([`SynthDataset`]).
use super::{folder, render_scene, sample_id, ObjectKind, SynthConfig, SynthScene};
use crate::labels::format_cornell_rects;
use crate::{io, Dataset, DatasetError, Sample};
use rayon::prelude::*;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct SynthSummary {
    pub path: String,
    pub images: usize,
    pub positive_grasps: usize,
    pub negative_grasps: usize,
    pub objects: usize,
    pub objects_by_kind: BTreeMap<String, usize>,
    pub images_without_grasps: usize,
}

/// The file `generate` writes last (the configuration and the summary): a set whose folder holds
/// it is complete.
pub const SUMMARY_FILE: &str = "synth.json";

/// Writes `cfg.count` scenes under `out` (created if needed) in the Cornell layout, in parallel,
/// every file atomically, plus `synth.json` (the configuration and this summary).
pub fn generate(out: &Path, cfg: &SynthConfig) -> Result<SynthSummary, DatasetError> {
    cfg.validate()?;
    std::fs::create_dir_all(out).map_err(|e| DatasetError::io(out, e))?;
    let per_image: Vec<(usize, usize, Vec<ObjectKind>)> = (0..cfg.count)
        .into_par_iter()
        .map(|i| {
            let s = render_scene(cfg, i)?;
            write_scene(out, i, &s, cfg)?;
            Ok((s.positives.len(), s.negatives.len(), s.kinds))
        })
        .collect::<Result<_, DatasetError>>()?;
    let mut summary = SynthSummary {
        path: out.display().to_string(),
        images: cfg.count,
        positive_grasps: per_image.iter().map(|p| p.0).sum(),
        negative_grasps: per_image.iter().map(|p| p.1).sum(),
        objects: per_image.iter().map(|p| p.2.len()).sum(),
        objects_by_kind: BTreeMap::new(),
        images_without_grasps: per_image.iter().filter(|p| p.0 == 0).count(),
    };
    for k in per_image.iter().flat_map(|p| p.2.iter()) {
        *summary.objects_by_kind.entry(format!("{k:?}")).or_default() += 1;
    }
    let doc = serde_json::json!({ "config": cfg, "summary": &summary });
    io::write_text(&out.join(SUMMARY_FILE), &serde_json::to_string_pretty(&doc).unwrap_or_default())?;
    Ok(summary)
}

/// The generator settings a `generate`d folder was made with (its [`SUMMARY_FILE`]); `None` for
/// a folder without one (a real data set).
pub fn read_config(dir: &Path) -> Result<Option<SynthConfig>, DatasetError> {
    let path = dir.join(SUMMARY_FILE);
    let text = match std::fs::read_to_string(&path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(DatasetError::io(&path, e)),
    };
    #[derive(serde::Deserialize)]
    struct Doc {
        config: SynthConfig,
    }
    let doc: Doc = serde_json::from_str(&text).map_err(|e| DatasetError::MalformedLine {
        path: path.clone(),
        line: e.line(),
        text: e.to_string(),
        expected: "the settings `grasp synth` writes (a JSON object with \"config\")",
    })?;
    Ok(Some(doc.config))
}

fn write_scene(out: &Path, index: usize, s: &SynthScene, cfg: &SynthConfig) -> Result<(), DatasetError> {
    let dir = out.join(folder(index));
    std::fs::create_dir_all(&dir).map_err(|e| DatasetError::io(&dir, e))?;
    let p = |suffix: &str| -> PathBuf { dir.join(format!("{}{suffix}", s.id)) };
    io::write_rgb_png(&p("r.png"), &s.rgb)?;
    if cfg.write_depth_tiff {
        io::write_depth_tiff(&p("d.tiff"), &s.depth_raw)?;
    }
    if cfg.write_pcd {
        io::write_text(&p(".txt"), &s.point_cloud())?;
    }
    if cfg.write_mask {
        io::write_mask_png(&p("mask.png"), &s.mask)?;
    }
    io::write_text(&p("cpos.txt"), &format_cornell_rects(&s.positives))?;
    io::write_text(&p("cneg.txt"), &format_cornell_rects(&s.negatives))?;
    Ok(())
}

/// Synthetic scenes rendered on demand (nothing on disk): image `i` is [`render_scene`]`(cfg, i)`.
#[derive(Debug, Clone)]
pub struct SynthDataset {
    cfg: SynthConfig,
    ids: Vec<String>,
}

impl SynthDataset {
    pub fn new(cfg: SynthConfig) -> Result<Self, DatasetError> {
        cfg.validate()?;
        let ids = (0..cfg.count).map(sample_id).collect();
        Ok(Self { cfg, ids })
    }
}

impl Dataset for SynthDataset {
    fn len(&self) -> usize {
        self.cfg.count
    }

    fn get(&self, index: usize) -> Result<Sample, DatasetError> {
        if index >= self.cfg.count {
            return Err(DatasetError::IndexOutOfRange { index, len: self.cfg.count });
        }
        Ok(render_scene(&self.cfg, index)?.to_sample())
    }

    fn sample_id(&self, index: usize) -> &str {
        &self.ids[index]
    }

    fn object_id(&self, index: usize) -> &str {
        &self.ids[index]
    }

    fn object_ids_known(&self) -> bool {
        // Every scene is its own set of objects.
        true
    }
}
