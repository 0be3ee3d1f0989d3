//! "On the object" for scenes without an object mask (Cornell, synthetic): depth above the table.

use crate::MetricsError;
use ndarray::{Array2, ArrayView2};

/// Pixels standing at least `min_height_m` closer to the camera than the table plane.
///
/// The table is fitted as `depth = a * col + b * row + c` (least squares over valid pixels, on
/// a grid of every `STRIDE`-th pixel), then refitted a few times on the pixels within a robust
/// band of the plane (3 x 1.4826 x median absolute residual, at least `min_height_m`), which
/// drops the objects that pull the first fit towards the camera. An affine depth is exact for a
/// fronto-parallel table and a close approximation for the modest tilts of table-top data sets.
/// Invalid depth (zero, negative, non-finite: the holes of stereo and Kinect depth) is never on
/// the object. Errors when fewer than 100 valid pixels are sampled.
pub fn object_mask_from_depth(
    depth_m: ArrayView2<f32>,
    min_height_m: f64,
) -> Result<Array2<bool>, MetricsError> {
    const STRIDE: usize = 4;
    const ROUNDS: usize = 5;
    if !(min_height_m.is_finite() && min_height_m >= 0.0) {
        return Err(MetricsError::Depth(format!("min_height_m must be finite and >= 0, got {min_height_m}")));
    }
    let valid = |d: f32| d.is_finite() && d > 0.0;
    let samples: Vec<(f64, f64, f64)> = depth_m
        .indexed_iter()
        .filter(|((r, c), &d)| r % STRIDE == 0 && c % STRIDE == 0 && valid(d))
        .map(|((r, c), &d)| (c as f64, r as f64, f64::from(d)))
        .collect();
    if samples.len() < 100 {
        let (rows, cols) = depth_m.dim();
        return Err(MetricsError::Depth(format!(
            "{} valid depth samples in a {rows}x{cols} image; need at least 100 to fit the table plane",
            samples.len()
        )));
    }
    let mut plane = fit_plane(samples.iter().copied())
        .ok_or_else(|| MetricsError::Depth("valid depth pixels are collinear; no table plane".into()))?;
    for _ in 0..ROUNDS {
        let mut abs_res: Vec<f64> = samples.iter().map(|&(x, y, d)| (d - plane.at(x, y)).abs()).collect();
        let mid = abs_res.len() / 2;
        let median = *abs_res.select_nth_unstable_by(mid, f64::total_cmp).1;
        let band = (3.0 * 1.4826 * median).max(min_height_m);
        let inliers = samples.iter().copied().filter(|&(x, y, d)| (d - plane.at(x, y)).abs() <= band);
        match fit_plane(inliers) {
            Some(p) => plane = p,
            None => break,
        }
    }
    Ok(Array2::from_shape_fn(depth_m.dim(), |(r, c)| {
        let d = depth_m[[r, c]];
        valid(d) && f64::from(d) < plane.at(c as f64, r as f64) - min_height_m
    }))
}

#[derive(Debug, Clone, Copy)]
struct Plane {
    a: f64,
    b: f64,
    c: f64,
}

impl Plane {
    fn at(&self, x: f64, y: f64) -> f64 {
        self.a * x + self.b * y + self.c
    }
}

/// Least squares `d = a x + b y + c`, centred for conditioning; `None` when under-determined.
fn fit_plane(points: impl Iterator<Item = (f64, f64, f64)> + Clone) -> Option<Plane> {
    let (mut n, mut sx, mut sy, mut sd) = (0.0, 0.0, 0.0, 0.0);
    for (x, y, d) in points.clone() {
        n += 1.0;
        sx += x;
        sy += y;
        sd += d;
    }
    if n < 3.0 {
        return None;
    }
    let (mx, my, md) = (sx / n, sy / n, sd / n);
    let (mut xx, mut xy, mut yy, mut xd, mut yd) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for (x, y, d) in points {
        let (x, y, d) = (x - mx, y - my, d - md);
        xx += x * x;
        xy += x * y;
        yy += y * y;
        xd += x * d;
        yd += y * d;
    }
    let det = xx * yy - xy * xy;
    if det.is_nan() || det.abs() <= 1e-12 * (xx * yy).max(1.0) {
        return None;
    }
    let a = (xd * yy - yd * xy) / det;
    let b = (yd * xx - xd * xy) / det;
    Some(Plane { a, b, c: md - a * mx - b * my })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn box_on_a_tilted_table() {
        let (rows, cols) = (120, 160);
        let table = |r: usize, c: usize| 0.8 + 0.0005 * c as f64 + 0.001 * r as f64;
        let on_box = |r: usize, c: usize| (40..80).contains(&r) && (50..110).contains(&c);
        let depth = Array2::from_shape_fn((rows, cols), |(r, c)| {
            if r == 5 && c < 20 {
                0.0 // holes
            } else if on_box(r, c) {
                (table(r, c) - 0.05) as f32
            } else {
                table(r, c) as f32
            }
        });
        let mask = object_mask_from_depth(depth.view(), 0.01).unwrap();
        for ((r, c), &m) in mask.indexed_iter() {
            assert_eq!(m, on_box(r, c), "pixel ({r}, {c})");
        }
    }

    #[test]
    fn empty_depth_is_an_error() {
        let depth = Array2::<f32>::zeros((50, 50));
        let e = object_mask_from_depth(depth.view(), 0.01).unwrap_err();
        assert!(e.to_string().contains("valid depth samples"), "{e}");
    }
}
