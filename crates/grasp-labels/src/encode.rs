//! Rectangles to quality, angle-class and width maps at every output scale (`SPEC.md`,
//! "Gaussian-guided training labels").
//!
//! For scale `s` (factor `f = 2^s`) each rectangle is mapped to that scale's pixels with
//! `x_low = (x + 0.5) / f - 0.5` (likewise `y`), `length / f`, `jaw / f`, so pixel centres line
//! up as in area downsampling, and rendered there; nothing is downsampled. Rectangles whose
//! region covers no pixel centre at a scale are absent from that scale.
//!
//! Inside a rectangle's region (see [`crate::region`]):
//! - quality: `ggt` `exp(-a^2 / (2 sigma_q^2))`, `sigma_q = (region_ratio * length / 2) /
//!   sqrt(2 ln 2)` (`length / 6 / sqrt(2 ln 2)` by default, so 0.5 at the region's edge);
//!   `binary` 1; `gauss2d` `exp(-a^2 / (2 sa^2) - b^2 / (2 sb^2))`, `sa = region_ratio * length /
//!   6`, `sb = jaw / 6`;
//! - angle channel `i`: `Theta_i` of eq. 9 for the rectangle's class (independent of `a`, `b`);
//! - width: `length / width_max` clipped to `[0, 1]`, computed at full scale, so it is the same
//!   number at every scale.
//!
//! Outside every region all channels are 0. Overlaps: quality and every angle channel take the
//! maximum over rectangles; width comes from the rectangle with the greatest quality at that
//! pixel, and on equal quality (binary labels) the greatest width. So the maps do not depend on
//! the order of the rectangles.
use crate::angle_class::{angle_class, angle_vector, bin_distance};
use crate::config::{EncodeConfig, LabelMode};
use crate::region::{PixelBox, Region};
use grasp_core::GraspRect;
use ndarray::{s, Array2, Array3};

/// The maps of one scale.
#[derive(Clone, Debug, PartialEq)]
pub struct ScaleMaps {
    /// Grasp quality, `H x W`.
    pub quality: Array2<f32>,
    /// Angle-class qualities `Theta`, `K x H x W`.
    pub angle: Array3<f32>,
    /// Normalised opening width, `H x W`.
    pub width: Array2<f32>,
}

impl ScaleMaps {
    pub fn zeros(side: usize, bins: usize) -> Self {
        Self {
            quality: Array2::zeros((side, side)),
            angle: Array3::zeros((bins, side, side)),
            width: Array2::zeros((side, side)),
        }
    }
}

/// Pixels written by the last [`encode_into`] (per scale), so the next one clears only those.
#[derive(Clone, Debug, PartialEq)]
struct Written {
    boxes: PixelBox,
    class: usize,
}

/// The maps of every scale; index 0 = S, 1 = S/2, 2 = S/4.
///
/// [`encode_into`] clears only the pixels it wrote last time: treat the maps as read-only
/// between calls (clone them to modify), or start again from [`GraspMaps::zeros`].
#[derive(Clone, Debug, PartialEq)]
pub struct GraspMaps {
    pub scales: Vec<ScaleMaps>,
    written: Vec<Vec<Written>>,
}

impl GraspMaps {
    /// All-zero maps of the shapes `cfg` asks for.
    pub fn zeros(cfg: &EncodeConfig) -> Self {
        let scales = (0..cfg.scales).map(|s| ScaleMaps::zeros(cfg.scale_size(s), cfg.angle_bins)).collect();
        Self { scales, written: vec![Vec::new(); cfg.scales] }
    }

    fn fits(&self, cfg: &EncodeConfig) -> bool {
        self.scales.len() == cfg.scales
            && self.written.len() == cfg.scales
            && self.scales.iter().enumerate().all(|(s, m)| {
                let n = cfg.scale_size(s);
                m.quality.dim() == (n, n)
                    && m.width.dim() == (n, n)
                    && m.angle.dim() == (cfg.angle_bins, n, n)
            })
    }
}

/// Renders `rects` (full-scale pixels) into fresh maps.
pub fn encode(rects: &[GraspRect], cfg: &EncodeConfig) -> GraspMaps {
    let mut out = GraspMaps::zeros(cfg);
    encode_into(rects, cfg, &mut out);
    out
}

/// Renders `rects` into `out`, reusing its buffers (reallocated only when the shapes differ).
pub fn encode_into(rects: &[GraspRect], cfg: &EncodeConfig, out: &mut GraspMaps) {
    if !out.fits(cfg) {
        *out = GraspMaps::zeros(cfg);
    }
    let bins = cfg.angle_bins;
    for (maps, written) in out.scales.iter_mut().zip(&mut out.written) {
        for w in written.drain(..) {
            clear(maps, &w, bins, cfg.angle_cutoff_bins);
        }
    }
    if bins == 0 {
        return;
    }
    for rect in rects {
        let class = angle_class(rect.theta, bins);
        let theta = angle_vector(class, bins, cfg.sigma_a, cfg.angle_cutoff_bins);
        let active: Vec<(usize, f32)> = theta.iter().copied().enumerate().filter(|&(_, v)| v > 0.0).collect();
        let width_value = (rect.length_px / cfg.width_max_px).clamp(0.0, 1.0) as f32;
        for (s, (maps, written)) in out.scales.iter_mut().zip(&mut out.written).enumerate() {
            let scaled = to_scale(rect, s);
            let Some(region) = Region::new(&scaled, cfg.region_ratio) else { continue };
            let side = maps.quality.nrows();
            let Some(bb) = region.bounding_box(side, side) else { continue };
            written.push(Written { boxes: bb, class });
            let quality = QualityFn::new(cfg.mode, &region);
            render(maps, &region, &quality, &active, width_value);
        }
    }
}

/// The rectangle in the pixels of scale `s` (factor `2^s`): `x_low = (x + 0.5) / f - 0.5`.
pub fn to_scale(rect: &GraspRect, s: usize) -> GraspRect {
    let f = (1u64 << s) as f64;
    GraspRect {
        x: (rect.x + 0.5) / f - 0.5,
        y: (rect.y + 0.5) / f - 0.5,
        length_px: rect.length_px / f,
        jaw_px: rect.jaw_px / f,
        ..*rect
    }
}

/// Quality inside a region as a function of the offsets `(a, b)`.
#[derive(Clone, Copy, Debug)]
pub(crate) enum QualityFn {
    /// `exp(-a^2 * inv)`.
    Ggt {
        inv: f64,
    },
    Binary,
    /// `exp(-a^2 * inv_a - b^2 * inv_b)`.
    Gauss2d {
        inv_a: f64,
        inv_b: f64,
    },
}

impl QualityFn {
    pub(crate) fn new(mode: LabelMode, region: &Region) -> Self {
        match mode {
            LabelMode::Ggt => {
                // sigma_q = half_a / sqrt(2 ln 2): q = 0.5 at |a| = half_a.
                let sigma_sq = region.half_a * region.half_a / (2.0 * std::f64::consts::LN_2);
                QualityFn::Ggt { inv: 1.0 / (2.0 * sigma_sq) }
            }
            LabelMode::Binary => QualityFn::Binary,
            LabelMode::Gauss2d => {
                // sigma = (region side) / 6 along each axis.
                let sa = 2.0 * region.half_a / 6.0;
                let sb = 2.0 * region.half_b / 6.0;
                QualityFn::Gauss2d { inv_a: 1.0 / (2.0 * sa * sa), inv_b: 1.0 / (2.0 * sb * sb) }
            }
        }
    }

    #[inline]
    pub(crate) fn eval(&self, a: f64, b: f64) -> f32 {
        match *self {
            QualityFn::Ggt { inv } => (-a * a * inv).exp() as f32,
            QualityFn::Binary => 1.0,
            QualityFn::Gauss2d { inv_a, inv_b } => (-a * a * inv_a - b * b * inv_b).exp() as f32,
        }
    }
}

fn render(
    maps: &mut ScaleMaps,
    region: &Region,
    quality: &QualityFn,
    active: &[(usize, f32)],
    width_value: f32,
) {
    let side = maps.quality.nrows();
    let q_map = maps.quality.as_slice_mut().expect("maps are standard-layout");
    let w_map = maps.width.as_slice_mut().expect("maps are standard-layout");
    let a_map = maps.angle.as_slice_mut().expect("maps are standard-layout");
    let plane = side * side;
    region.for_each_row_span(side, side, |row, first, last| {
        let y = row as f64;
        let base = row * side;
        for col in first..=last {
            let (a, b) = region.offsets(col as f64, y);
            let q = quality.eval(a, b);
            let idx = base + col;
            let (old_q, old_w) = (q_map[idx], w_map[idx]);
            if q > old_q || (q == old_q && width_value > old_w) {
                q_map[idx] = q;
                w_map[idx] = width_value;
            }
        }
        // Channel by channel over the contiguous span: sequential writes.
        for &(c, v) in active {
            let start = c * plane + base;
            for cell in &mut a_map[start + first..=start + last] {
                *cell = cell.max(v);
            }
        }
    });
}

fn clear(maps: &mut ScaleMaps, w: &Written, bins: usize, cutoff: usize) {
    let b = &w.boxes;
    let (rows, cols) = (b.row0..b.row1 + 1, b.col0..b.col1 + 1);
    maps.quality.slice_mut(s![rows.clone(), cols.clone()]).fill(0.0);
    maps.width.slice_mut(s![rows.clone(), cols.clone()]).fill(0.0);
    for c in (0..bins).filter(|&c| bin_distance(c, w.class, bins) <= cutoff) {
        maps.angle.slice_mut(s![c, rows.clone(), cols.clone()]).fill(0.0);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn scaling_lines_up_pixel_centres() {
        let r = GraspRect::new(1.5, 3.5, 0.3, 8.0, 4.0);
        let h = to_scale(&r, 1);
        assert_relative_eq!(h.x, 0.5);
        assert_relative_eq!(h.y, 1.5);
        assert_relative_eq!(h.length_px, 4.0);
        let q = to_scale(&r, 2);
        assert_relative_eq!(q.x, 0.0);
        assert_relative_eq!(q.jaw_px, 1.0);
        assert_eq!(to_scale(&r, 0), r);
    }

    #[test]
    fn reuse_clears_what_the_last_call_wrote() {
        let cfg = EncodeConfig::new(64, LabelMode::Ggt);
        let a = [GraspRect::new(20.0, 20.0, 0.4, 30.0, 12.0), GraspRect::new(40.0, 44.0, -1.2, 24.0, 10.0)];
        let b = [GraspRect::new(33.0, 10.0, 1.0, 18.0, 9.0)];
        let mut maps = encode(&a, &cfg);
        encode_into(&b, &cfg, &mut maps);
        assert_eq!(maps.scales, encode(&b, &cfg).scales);
        encode_into(&[], &cfg, &mut maps);
        assert_eq!(maps.scales, GraspMaps::zeros(&cfg).scales);
        // Other shapes reallocate.
        let big = EncodeConfig::new(80, LabelMode::Binary);
        encode_into(&a, &big, &mut maps);
        assert_eq!(maps.scales, encode(&a, &big).scales);
    }

    #[test]
    fn order_of_rectangles_does_not_matter() {
        let cfg = EncodeConfig::new(128, LabelMode::Binary);
        let a = GraspRect::new(30.0, 30.0, 0.2, 40.0, 20.0);
        let b = GraspRect::new(32.0, 28.0, 1.3, 50.0, 16.0);
        assert_eq!(encode(&[a, b], &cfg).scales, encode(&[b, a], &cfg).scales);
        let m = encode(&[a, b], &cfg);
        // Where both cover a pixel with quality 1, the greater width wins.
        assert_relative_eq!(m.scales[0].width[[30, 31]], (50.0 / 64.0f64) as f32);
    }
}
