use crate::cornell::CornellDataset;
use crate::jacquard::JacquardDataset;
use crate::{Dataset, DatasetError, DatasetFormat};
use std::collections::BTreeSet;
use std::path::Path;

/// Counts of a data set folder, from its label files (images are not decoded).
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize)]
pub struct DatasetStats {
    pub format: DatasetFormat,
    pub path: String,
    pub images: usize,
    /// Valid positive rectangles kept (NaN rectangles excluded).
    pub positive_grasps: usize,
    pub negative_grasps: usize,
    /// Rectangles dropped because a corner or value was NaN.
    pub dropped_nan_grasps: usize,
    /// Distinct object ids (Cornell without an object map: one per image).
    pub objects: usize,
    pub object_ids_known: bool,
    /// Positive grasps counted once across jaw sizes (Jacquard lists one grasp with several `h`).
    pub distinct_positive_grasps: usize,
    /// Label files that had NaN rectangles.
    pub files_with_nan: Vec<String>,
    /// Cornell images whose depth must be built from the point cloud (no `d.tiff`).
    pub images_without_depth_tiff: usize,
}

pub fn stats(format: DatasetFormat, path: &Path) -> Result<DatasetStats, DatasetError> {
    let mut s = DatasetStats {
        format,
        path: path.display().to_string(),
        images: 0,
        positive_grasps: 0,
        negative_grasps: 0,
        dropped_nan_grasps: 0,
        objects: 0,
        object_ids_known: true,
        distinct_positive_grasps: 0,
        files_with_nan: Vec::new(),
        images_without_depth_tiff: 0,
    };
    let mut objects = BTreeSet::new();
    let add_positives = |s: &mut DatasetStats, rects: &[grasp_core::GraspRect]| {
        let distinct: BTreeSet<[u64; 4]> = rects
            .iter()
            .map(|r| [r.x.to_bits(), r.y.to_bits(), r.theta.to_bits(), r.length_px.to_bits()])
            .collect();
        s.positive_grasps += rects.len();
        s.distinct_positive_grasps += distinct.len();
    };
    match format {
        DatasetFormat::Cornell => {
            let ds = CornellDataset::open(path, &Default::default())?;
            s.object_ids_known = ds.object_ids_known();
            for i in 0..ds.len() {
                let (pos, neg) = ds.labels(i)?;
                add_positives(&mut s, &pos.rects);
                s.negative_grasps += neg.rects.len();
                s.dropped_nan_grasps += pos.dropped_nan + neg.dropped_nan;
                for (p, parsed) in [(ds.positives_path(i), &pos), (ds.negatives_path(i), &neg)] {
                    if parsed.dropped_nan > 0 {
                        s.files_with_nan.push(p.display().to_string());
                    }
                }
                if !ds.depth_path(i).is_file() {
                    s.images_without_depth_tiff += 1;
                }
                objects.insert(ds.object_id(i).to_string());
            }
            s.images = ds.len();
        }
        DatasetFormat::Jacquard => {
            let ds = JacquardDataset::open(path, &Default::default())?;
            for i in 0..ds.len() {
                let g = ds.labels(i)?;
                add_positives(&mut s, &g.rects);
                s.dropped_nan_grasps += g.dropped_nan;
                if g.dropped_nan > 0 {
                    s.files_with_nan.push(ds.grasps_path(i).display().to_string());
                }
                objects.insert(ds.object_id(i).to_string());
            }
            s.images = ds.len();
        }
    }
    s.objects = objects.len();
    Ok(s)
}
