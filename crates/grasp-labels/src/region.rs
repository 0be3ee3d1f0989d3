//! The grasp region of a rectangle and the pixels whose centres fall inside it.
//!
//! A pixel (column `i`, row `j`) samples the point `(x = i, y = j)`. With `u` the opening
//! direction and `v` the jaw direction, a point's offsets from the centre are
//! `a = (x - cx) * u.x + (y - cy) * u.y` (along the opening axis) and
//! `b = (x - cx) * v.x + (y - cy) * v.y` (along the jaw, i.e. along the central axis). The point
//! is inside the region when `|a| <= region_ratio * length / 2` and `|b| <= jaw / 2`, boundaries
//! included, evaluated in f64 with exactly these expressions.
use grasp_core::GraspRect;

/// A rectangle's grasp region, ready for scanning.
#[derive(Clone, Copy, Debug)]
pub struct Region {
    pub cx: f64,
    pub cy: f64,
    /// Opening direction `(cos theta, -sin theta)`.
    pub ux: f64,
    pub uy: f64,
    /// Jaw direction `(sin theta, cos theta)`.
    pub vx: f64,
    pub vy: f64,
    /// Half extent along the opening axis, `region_ratio * length / 2`.
    pub half_a: f64,
    /// Half extent along the jaw, `jaw / 2`.
    pub half_b: f64,
}

/// Inclusive pixel bounds `[row0, row1] x [col0, col1]` within the image.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PixelBox {
    pub row0: usize,
    pub row1: usize,
    pub col0: usize,
    pub col1: usize,
}

impl Region {
    /// `None` for rectangles that are not finite or have no positive length and jaw.
    pub fn new(rect: &GraspRect, region_ratio: f64) -> Option<Self> {
        if !rect.is_finite() || rect.length_px <= 0.0 || rect.jaw_px <= 0.0 || region_ratio.is_nan() {
            return None;
        }
        let (s, c) = rect.theta.sin_cos();
        Some(Self {
            cx: rect.x,
            cy: rect.y,
            ux: c,
            uy: -s,
            vx: s,
            vy: c,
            half_a: region_ratio * rect.length_px / 2.0,
            half_b: rect.jaw_px / 2.0,
        })
    }

    /// Offsets `(a, b)` of the point `(x, y)` along the opening axis and along the jaw.
    #[inline]
    pub fn offsets(&self, x: f64, y: f64) -> (f64, f64) {
        let (dx, dy) = (x - self.cx, y - self.cy);
        (dx * self.ux + dy * self.uy, dx * self.vx + dy * self.vy)
    }

    #[inline]
    pub fn contains_offsets(&self, a: f64, b: f64) -> bool {
        a.abs() <= self.half_a && b.abs() <= self.half_b
    }

    /// The pixels that can be inside, clipped to a `height x width` image; `None` when none can.
    pub fn bounding_box(&self, height: usize, width: usize) -> Option<PixelBox> {
        let ex = self.half_a * self.ux.abs() + self.half_b * self.vx.abs();
        let ey = self.half_a * self.uy.abs() + self.half_b * self.vy.abs();
        let rows = clip_span(self.cy - ey, self.cy + ey, height)?;
        let cols = clip_span(self.cx - ex, self.cx + ex, width)?;
        Some(PixelBox { row0: rows.0, row1: rows.1, col0: cols.0, col1: cols.1 })
    }

    /// Calls `f(col, row, a, b)` for every pixel of a `height x width` image inside the region,
    /// row by row, left to right.
    pub fn for_each_pixel(&self, height: usize, width: usize, mut f: impl FnMut(usize, usize, f64, f64)) {
        self.for_each_row_span(height, width, |row, first, last| {
            for col in first..=last {
                let (a, b) = self.offsets(col as f64, row as f64);
                f(col, row, a, b);
            }
        });
    }

    /// Calls `f(row, first, last)` for every row of a `height x width` image with pixels inside
    /// the region: exactly the columns `first..=last` are inside. Each row tests only a
    /// conservative span (the exact span widened by one pixel each side) from both ends. The
    /// inside columns are contiguous also in floating point: `a` and `b` are monotone in the
    /// column, since rounded subtraction, multiplication and addition are.
    pub fn for_each_row_span(&self, height: usize, width: usize, mut f: impl FnMut(usize, usize, usize)) {
        let Some(bb) = self.bounding_box(height, width) else { return };
        for row in bb.row0..=bb.row1 {
            let y = row as f64;
            let Some((lo, hi)) = self.row_span(y - self.cy) else { continue };
            let Some((c0, c1)) = clip_span(lo, hi, width) else { continue };
            let (c0, c1) = (c0.max(bb.col0), c1.min(bb.col1));
            let inside = |col: usize| {
                let (a, b) = self.offsets(col as f64, y);
                self.contains_offsets(a, b)
            };
            let Some(first) = (c0..=c1).find(|&c| inside(c)) else { continue };
            let last = (first..=c1).rev().find(|&c| inside(c)).expect("first is inside");
            f(row, first, last);
        }
    }

    /// The `x` interval where both constraints hold on the row `dy` below the centre.
    fn row_span(&self, dy: f64) -> Option<(f64, f64)> {
        let (a_lo, a_hi) = axis_span(self.ux, dy * self.uy, self.half_a)?;
        let (b_lo, b_hi) = axis_span(self.vx, dy * self.vy, self.half_b)?;
        let lo = a_lo.max(b_lo) + self.cx;
        let hi = a_hi.min(b_hi) + self.cx;
        (lo <= hi).then_some((lo, hi))
    }
}

/// The `dx` interval where `|dx * slope + offset| <= half`; unbounded when `slope` is ~0.
fn axis_span(slope: f64, offset: f64, half: f64) -> Option<(f64, f64)> {
    if slope.abs() < 1e-9 {
        // Conservative by a hair: the exact per-pixel test decides.
        return (offset.abs() <= half + 1e-6).then_some((f64::NEG_INFINITY, f64::INFINITY));
    }
    let p = (-half - offset) / slope;
    let q = (half - offset) / slope;
    Some((p.min(q), p.max(q)))
}

/// Integer pixels in `[lo, hi]` widened by one each side, clipped to `[0, n - 1]`.
fn clip_span(lo: f64, hi: f64, n: usize) -> Option<(usize, usize)> {
    if n == 0 || lo.is_nan() || hi.is_nan() {
        return None;
    }
    let first = (lo.ceil() - 1.0).max(0.0);
    let last = (hi.floor() + 1.0).min(n as f64 - 1.0);
    (first <= last).then_some((first as usize, last as usize))
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// Every pixel tested exactly, no spans: what `for_each_pixel` must reproduce.
    fn brute_force(r: &Region, h: usize, w: usize) -> Vec<(usize, usize)> {
        let mut out = Vec::new();
        for row in 0..h {
            for col in 0..w {
                let (a, b) = r.offsets(col as f64, row as f64);
                if r.contains_offsets(a, b) {
                    out.push((col, row));
                }
            }
        }
        out
    }

    fn scanned(r: &Region, h: usize, w: usize) -> Vec<(usize, usize)> {
        let mut out = Vec::new();
        r.for_each_pixel(h, w, |c, row, _, _| out.push((c, row)));
        out
    }

    #[test]
    fn axis_aligned_region_includes_its_boundary() {
        // length 12, middle third 4 wide: |a| <= 2 around x = 10; jaw 6: |b| <= 3 around y = 10.
        let r = Region::new(&GraspRect::new(10.0, 10.0, 0.0, 12.0, 6.0), 1.0 / 3.0).unwrap();
        let px = scanned(&r, 32, 32);
        assert_eq!(px.len(), 5 * 7);
        assert!(px.iter().all(|&(c, row)| (8..=12).contains(&c) && (7..=13).contains(&row)));
    }

    #[test]
    fn degenerate_rectangles_have_no_region() {
        assert!(Region::new(&GraspRect::new(1.0, 1.0, 0.0, 0.0, 5.0), 1.0 / 3.0).is_none());
        assert!(Region::new(&GraspRect::new(1.0, f64::NAN, 0.0, 3.0, 5.0), 1.0 / 3.0).is_none());
        assert!(Region::new(&GraspRect::new(1.0, 1.0, 0.0, 3.0, -5.0), 1.0 / 3.0).is_none());
    }

    proptest! {
        #[test]
        fn scan_matches_brute_force(
            x in -20.0f64..60.0, y in -20.0f64..60.0, t in -4.0f64..4.0,
            l in 0.5f64..80.0, j in 0.5f64..40.0,
        ) {
            let r = Region::new(&GraspRect::new(x, y, t, l, j), 1.0 / 3.0).unwrap();
            prop_assert_eq!(scanned(&r, 40, 48), brute_force(&r, 40, 48));
        }

        #[test]
        fn scan_matches_brute_force_on_axis_angles(
            x in 0.0f64..40.0, y in 0.0f64..40.0, q in -2i32..2, l in 1.0f64..60.0, j in 1.0f64..30.0,
        ) {
            let t = q as f64 * std::f64::consts::FRAC_PI_2;
            let r = Region::new(&GraspRect::new(x.round(), y.round(), t, l.round(), j.round()), 1.0 / 3.0)
                .unwrap();
            prop_assert_eq!(scanned(&r, 40, 40), brute_force(&r, 40, 40));
        }
    }
}
