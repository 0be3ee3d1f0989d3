//! What a data set's scenes look like and how their grasps are labelled, as distributions: the
//! numbers that a synthetic generator has to match to teach grasps that transfer to real images
//! (issue 13: grasp opening and jaw sizes, grasps per image, where the grasps lie, how much of the
//! image the object covers, the camera's distance and pitch, the table's brightness).
use crate::{Dataset, DatasetError, Sample};
use std::collections::BTreeMap;

/// One distribution: every value, and its summary.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Distribution {
    pub count: usize,
    pub mean: f64,
    /// 5 %, 25 %, 50 %, 75 % and 95 % quantiles.
    pub quantiles: [f64; 5],
    #[serde(skip)]
    pub values: Vec<f64>,
}

impl Distribution {
    pub fn new(mut values: Vec<f64>) -> Self {
        values.retain(|v| v.is_finite());
        values.sort_by(f64::total_cmp);
        let n = values.len();
        let q = |p: f64| if n == 0 { f64::NAN } else { values[((n - 1) as f64 * p).round() as usize] };
        let mean = if n == 0 { f64::NAN } else { values.iter().sum::<f64>() / n as f64 };
        Self { count: n, mean, quantiles: [q(0.05), q(0.25), q(0.5), q(0.75), q(0.95)], values }
    }

    /// Fractions of the values in `bins` equal bins over `[lo, hi]` (values outside go to the
    /// end bins), so that sets of different sizes can be drawn side by side.
    pub fn histogram(&self, lo: f64, hi: f64, bins: usize) -> Vec<f64> {
        let mut h = vec![0.0; bins.max(1)];
        let step = (hi - lo) / h.len() as f64;
        for v in &self.values {
            let i = (((v - lo) / step).floor().max(0.0) as usize).min(h.len() - 1);
            h[i] += 1.0;
        }
        let n = self.values.len().max(1) as f64;
        h.iter().map(|c| c / n).collect()
    }
}

/// The distributions of a data set (positive grasps only; sizes in original image pixels).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct SceneStats {
    pub images: usize,
    /// Named distributions, see [`SceneStats::DESCRIPTIONS`].
    pub distributions: BTreeMap<String, Distribution>,
}

impl SceneStats {
    /// The name, unit and meaning of every distribution.
    pub const DESCRIPTIONS: [(&'static str, &'static str); 9] = [
        ("opening_px", "grasp opening (rectangle length), px"),
        ("jaw_px", "jaw size (rectangle height), px"),
        ("jaw_over_opening", "jaw / opening"),
        ("grasps_per_image", "positive rectangles per image"),
        ("centre_offset_px", "grasp centre's distance from the mean of the image's grasp centres, px"),
        ("object_area_frac", "object mask area / image area (data sets with masks only)"),
        ("depth_centre_m", "median depth in the central 64 px window, m"),
        ("depth_slope_m_per_100px", "depth change per 100 rows down the image (camera pitch), m"),
        ("table_brightness", "median grey level of the image (0-255)"),
    ];
}

/// Measures every image of `ds` (decodes images and depth: about as slow as loading them).
pub fn scene_stats(ds: &dyn Dataset) -> Result<SceneStats, DatasetError> {
    let mut v: BTreeMap<&str, Vec<f64>> = BTreeMap::new();
    for i in 0..ds.len() {
        let s = ds.get(i)?;
        for (k, x) in measure(&s) {
            v.entry(k).or_default().extend(x);
        }
    }
    let distributions = v.into_iter().map(|(k, x)| (k.to_string(), Distribution::new(x))).collect();
    Ok(SceneStats { images: ds.len(), distributions })
}

fn measure(s: &Sample) -> Vec<(&'static str, Vec<f64>)> {
    let (rows, cols) = s.depth.dim();
    // Only a data set's own mask: the depth-based one is not reliable on real Cornell images
    // (issue 15), and statistics must not depend on it.
    let area: Vec<f64> = s
        .mask
        .iter()
        .map(|m| m.iter().filter(|&&v| v).count() as f64 / (rows * cols).max(1) as f64)
        .collect();
    let g = &s.positives;
    let n = g.len().max(1) as f64;
    let centre = (g.iter().map(|r| r.x).sum::<f64>() / n, g.iter().map(|r| r.y).sum::<f64>() / n);
    let median = |mut x: Vec<f64>| {
        x.retain(|v| v.is_finite() && *v > 0.0);
        x.sort_by(f64::total_cmp);
        x.get(x.len() / 2).copied().unwrap_or(f64::NAN)
    };
    let window = |r0: usize, r1: usize, c0: usize, c1: usize| {
        let mut x = Vec::new();
        for r in r0..r1.min(rows) {
            for c in c0..c1.min(cols) {
                x.push(f64::from(s.depth[(r, c)]));
            }
        }
        median(x)
    };
    let (cr, cc) = (rows / 2, cols / 2);
    let band = |r: usize| window(r.saturating_sub(16), r + 16, cc.saturating_sub(32), cc + 32);
    let (top, bottom) = (band(rows / 4), band(3 * rows / 4));
    let slope = (bottom - top) / ((rows / 2) as f64 / 100.0);
    let grey: Vec<f64> = s
        .rgb
        .outer_iter()
        .step_by(4)
        .flat_map(|row| {
            row.outer_iter()
                .step_by(4)
                .map(|p| p.iter().map(|&c| f64::from(c)).sum::<f64>() / 3.0)
                .collect::<Vec<_>>()
        })
        .collect();
    vec![
        ("opening_px", g.iter().map(|r| r.length_px).collect()),
        ("jaw_px", g.iter().map(|r| r.jaw_px).collect()),
        ("jaw_over_opening", g.iter().map(|r| r.jaw_px / r.length_px.max(1e-9)).collect()),
        ("grasps_per_image", vec![g.len() as f64]),
        ("centre_offset_px", g.iter().map(|r| (r.x - centre.0).hypot(r.y - centre.1)).collect()),
        ("object_area_frac", area),
        ("depth_centre_m", vec![window(cr.saturating_sub(32), cr + 32, cc.saturating_sub(32), cc + 32)]),
        ("depth_slope_m_per_100px", vec![slope]),
        ("table_brightness", vec![median(grey)]),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_and_histograms_of_a_known_set() {
        let d = Distribution::new((0..=100).map(f64::from).chain([f64::NAN]).collect());
        assert_eq!(d.count, 101);
        assert_eq!(d.quantiles, [5.0, 25.0, 50.0, 75.0, 95.0]);
        assert!((d.mean - 50.0).abs() < 1e-12);
        let h = d.histogram(0.0, 100.0, 4);
        assert!((h.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        assert!((h[0] - 25.0 / 101.0).abs() < 1e-12 && (h[3] - 26.0 / 101.0).abs() < 1e-12);
    }
}
