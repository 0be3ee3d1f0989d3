//! Maps to ranked grasps (`SPEC.md`, "From maps to grasps").
//!
//! The quality map is blurred ([`crate::blur`]), its peaks found ([`crate::peaks`]); at each
//! peak the angle comes from the angle-class vector (arg-max bin, first on ties, refined by a
//! parabola through it and its two circular neighbours, the offset clamped to half a bin) or
//! from `atan2(sin2, cos2) / 2`; the length is `width * width_max`; the jaw `length * jaw_ratio`
//! unless fixed. Coordinates are those of the maps (pixel column `i`, row `j` = point `(i, j)`).
use crate::angle_class::bin_angle;
use crate::blur::gaussian_blur_into;
use crate::config::DecodeConfig;
use crate::peaks::{find_peaks_in, Peak, PeakConfig};
use grasp_core::{Grasp, GraspRect};
use ndarray::{ArrayView2, ArrayView3};
use std::cell::RefCell;

#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum DecodeError {
    #[error("map shapes differ: quality {quality:?}, {name} {other:?} (expected the same H x W)")]
    ShapeMismatch { quality: (usize, usize), name: &'static str, other: (usize, usize) },
    #[error("the angle map has no classes")]
    NoAngleBins,
}

/// Grasps from quality, angle-class (`K x H x W`) and width maps, best first.
///
/// # Panics
/// When the maps' `H x W` differ or `K = 0`; use [`try_decode`] for a `Result`.
pub fn decode(
    quality: ArrayView2<f32>,
    angle: ArrayView3<f32>,
    width: ArrayView2<f32>,
    cfg: &DecodeConfig,
) -> Vec<Grasp> {
    try_decode(quality, angle, width, cfg).unwrap_or_else(|e| panic!("decode: {e}"))
}

pub fn try_decode(
    quality: ArrayView2<f32>,
    angle: ArrayView3<f32>,
    width: ArrayView2<f32>,
    cfg: &DecodeConfig,
) -> Result<Vec<Grasp>, DecodeError> {
    let (bins, ah, aw) = angle.dim();
    check_shape(quality, "angle", (ah, aw))?;
    check_shape(quality, "width", width.dim())?;
    if bins == 0 {
        return Err(DecodeError::NoAngleBins);
    }
    let mut grasps = Vec::new();
    let mut vector = vec![0f32; bins];
    for peak in peaks(quality, cfg) {
        for (c, v) in vector.iter_mut().enumerate() {
            *v = angle[[c, peak.row, peak.col]];
        }
        let length = length_px(width[[peak.row, peak.col]], cfg);
        for (theta, score) in angles_from_classes(&vector, cfg) {
            grasps.push(make_grasp(&peak, theta, length, peak.value as f64 * score, cfg));
        }
    }
    grasps.sort_by(|a, b| b.quality.total_cmp(&a.quality));
    grasps.truncate(cfg.top_n);
    Ok(grasps)
}

/// Grasps from quality, `cos 2 theta`, `sin 2 theta` and width maps (GR-ConvNet heads), best
/// first. `angles_per_peak` does not apply.
///
/// # Panics
/// When the maps' shapes differ; use [`try_decode_cos_sin`] for a `Result`.
pub fn decode_cos_sin(
    quality: ArrayView2<f32>,
    cos2: ArrayView2<f32>,
    sin2: ArrayView2<f32>,
    width: ArrayView2<f32>,
    cfg: &DecodeConfig,
) -> Vec<Grasp> {
    try_decode_cos_sin(quality, cos2, sin2, width, cfg).unwrap_or_else(|e| panic!("decode_cos_sin: {e}"))
}

pub fn try_decode_cos_sin(
    quality: ArrayView2<f32>,
    cos2: ArrayView2<f32>,
    sin2: ArrayView2<f32>,
    width: ArrayView2<f32>,
    cfg: &DecodeConfig,
) -> Result<Vec<Grasp>, DecodeError> {
    check_shape(quality, "cos2", cos2.dim())?;
    check_shape(quality, "sin2", sin2.dim())?;
    check_shape(quality, "width", width.dim())?;
    let grasps = peaks(quality, cfg)
        .iter()
        .map(|p| {
            let (c, s) = (cos2[[p.row, p.col]] as f64, sin2[[p.row, p.col]] as f64);
            let theta = s.atan2(c) / 2.0;
            let length = length_px(width[[p.row, p.col]], cfg);
            make_grasp(p, theta, length, p.value as f64, cfg)
        })
        .take(cfg.top_n)
        .collect();
    Ok(grasps)
}

fn check_shape(
    quality: ArrayView2<f32>,
    name: &'static str,
    other: (usize, usize),
) -> Result<(), DecodeError> {
    if quality.dim() == other {
        Ok(())
    } else {
        Err(DecodeError::ShapeMismatch { quality: quality.dim(), name, other })
    }
}

/// Buffers reused across calls on one thread: fresh 200 KB buffers cost page faults that
/// doubled the time of a decode at 224 px.
#[derive(Default)]
struct Scratch {
    rows: Vec<f32>,
    blurred: Vec<f32>,
    claimed: Vec<bool>,
}

thread_local! {
    static SCRATCH: RefCell<Scratch> = RefCell::new(Scratch::default());
}

fn peaks(quality: ArrayView2<f32>, cfg: &DecodeConfig) -> Vec<Peak> {
    let pc = PeakConfig {
        threshold: cfg.threshold,
        min_distance: cfg.min_distance_px,
        exclude_border: cfg.exclude_border_px,
        plateau_tolerance: cfg.plateau_tolerance,
        max_peaks: cfg.top_n,
    };
    let (h, w) = quality.dim();
    SCRATCH.with_borrow_mut(|s| {
        gaussian_blur_into(quality, cfg.blur_sigma_px, &mut s.rows, &mut s.blurred);
        find_peaks_in(&s.blurred, h, w, &pc, &mut s.claimed)
    })
}

/// The opening length of a width-map value: the value clamped to [0, 1] (an untrained head
/// gives negative widths: "length -8.2 px"), times `width_max_px`, at least one pixel.
fn length_px(width: f32, cfg: &DecodeConfig) -> f64 {
    let w = if width.is_finite() { f64::from(width).clamp(0.0, 1.0) } else { 0.0 };
    (w * cfg.width_max_px).max(1.0_f64.min(cfg.width_max_px))
}

fn make_grasp(peak: &Peak, theta: f64, length: f64, quality: f64, cfg: &DecodeConfig) -> Grasp {
    let jaw = cfg.fixed_jaw_px.unwrap_or(length * cfg.jaw_ratio);
    Grasp { rect: GraspRect::new(peak.x, peak.y, theta, length, jaw), quality }
}

/// Angles (radians) and their scores relative to the best class (1 for the best): the arg-max
/// bin first, then up to `angles_per_peak - 1` further circular local maxima scoring at least
/// `secondary_angle_ratio`, best first.
pub fn angles_from_classes(vector: &[f32], cfg: &DecodeConfig) -> Vec<(f64, f64)> {
    let k = vector.len();
    let best = (0..k).fold(0, |b, i| if vector[i] > vector[b] { i } else { b });
    let top = vector[best];
    let mut out = vec![(refined_angle(vector, best), 1.0)];
    if cfg.angles_per_peak <= 1 || top <= 0.0 || k < 3 {
        return out;
    }
    let mut others: Vec<usize> = (0..k)
        .filter(|&i| {
            let (l, r) = (vector[(i + k - 1) % k], vector[(i + 1) % k]);
            i != best && vector[i] > l && vector[i] >= r && vector[i] >= top * cfg.secondary_angle_ratio
        })
        .collect();
    others.sort_by(|&a, &b| vector[b].total_cmp(&vector[a]));
    out.extend(
        others
            .into_iter()
            .take(cfg.angles_per_peak - 1)
            .map(|i| (refined_angle(vector, i), (vector[i] / top) as f64)),
    );
    out
}

/// Bin `i` refined by the vertex of the parabola through it and its circular neighbours.
fn refined_angle(vector: &[f32], i: usize) -> f64 {
    let k = vector.len();
    let (l, c, r) = (vector[(i + k - 1) % k] as f64, vector[i] as f64, vector[(i + 1) % k] as f64);
    let curvature = l - 2.0 * c + r;
    let offset = if curvature < 0.0 { (0.5 * (l - r) / curvature).clamp(-0.5, 0.5) } else { 0.0 };
    bin_angle(i as f64 + offset, k)
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use std::f64::consts::PI;

    /// Issue 14, case 11: negative (or too large, or NaN) widths gave negative lengths and jaws.
    #[test]
    fn lengths_are_positive_and_at_most_width_max() {
        let cfg = DecodeConfig::new(224);
        for (w, want) in
            [(-0.3f32, 1.0), (f32::NAN, 1.0), (0.5, 0.5 * cfg.width_max_px), (7.0, cfg.width_max_px)]
        {
            assert_relative_eq!(length_px(w, &cfg), want);
        }
    }

    #[test]
    fn parabola_refines_between_bins_and_wraps() {
        // Samples of a parabola with its vertex at bin 4.3.
        let v: Vec<f32> = (0..18).map(|i| (1.0 - 0.1 * (i as f64 - 4.3).powi(2)).max(0.0) as f32).collect();
        assert_relative_eq!(refined_angle(&v, 4), 4.3 * PI / 18.0, epsilon = 1e-6);
        // Vertex at -0.25 bins: wraps to just below pi, i.e. just below 0 canonically.
        let w: Vec<f32> = (0..18)
            .map(|i| (1.0 - 0.1 * ((i as f64 + 0.25 + 9.0).rem_euclid(18.0) - 9.0).powi(2)) as f32)
            .collect();
        assert_relative_eq!(refined_angle(&w, 0), -0.25 * PI / 18.0, epsilon = 1e-6);
    }

    #[test]
    fn secondary_angles_only_when_asked() {
        let mut v = vec![0f32; 18];
        v[2] = 1.0;
        v[11] = 0.8;
        v[12] = 0.3;
        let one = angles_from_classes(&v, &DecodeConfig::new(224));
        assert_eq!(one.len(), 1);
        let cfg = DecodeConfig { angles_per_peak: 3, ..DecodeConfig::new(224) };
        let two = angles_from_classes(&v, &cfg);
        assert_eq!(two.len(), 2);
        assert_relative_eq!(two[1].1, 0.8, epsilon = 1e-6);
    }

    #[test]
    fn non_finite_maps_do_not_panic() {
        let mut q = ndarray::Array2::<f32>::zeros((40, 40));
        q[[20, 20]] = 1.0;
        q[[5, 5]] = f32::NAN;
        q[[30, 8]] = f32::INFINITY;
        let a = ndarray::Array3::<f32>::from_elem((18, 40, 40), f32::NAN);
        let w = ndarray::Array2::<f32>::from_elem((40, 40), f32::NAN);
        let cfg = DecodeConfig { top_n: 5, min_distance_px: 3, ..DecodeConfig::new(40) };
        let _ = decode(q.view(), a.view(), w.view(), &cfg);
        let _ = decode_cos_sin(q.view(), w.view(), w.view(), w.view(), &cfg);
    }

    #[test]
    fn mismatched_shapes_are_an_error() {
        let q = ndarray::Array2::<f32>::zeros((8, 8));
        let a = ndarray::Array3::<f32>::zeros((18, 8, 9));
        let e = try_decode(q.view(), a.view(), q.view(), &DecodeConfig::new(8)).unwrap_err();
        assert!(e.to_string().contains("angle"));
    }
}
