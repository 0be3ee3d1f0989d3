//! The anchors' rasterised IoU, reproduced for comparison only (never used for scoring).
//!
//! GR-ConvNet's `utils/dataset_processing/grasp.py` loads Cornell corners as
//! `int(round(float(v)))` (Python rounds half to even), fills each polygon with
//! `skimage.draw.polygon`, adds both into a canvas and counts the cells hit twice over the cells
//! hit at all. `skimage.draw.polygon` scans rows from `int(max(0, min))` to `ceil(max)` (and the
//! same for columns) and keeps every pixel centre that its `point_in_polygon` calls inside, on
//! an edge or on a vertex. Parts of a rectangle at negative coordinates are therefore never
//! drawn: that, and the pixel quantisation, is where the method errs.
//!
//! Here the canvas covers only the bounding box of the two scans (the anchors allocate one from
//! the image origin to the largest row and column); the pixel sets and so the result are the
//! same, and it only makes this comparison faster than the anchors are.

use grasp_core::{GraspRect, Point};

/// How the corners reach the rasteriser.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Corners {
    /// Rounded to integers, half to even, as GR-ConvNet loads ground-truth files.
    Rounded,
    /// As given (GR-ConvNet's predicted rectangles keep float corners).
    AsGiven,
}

/// The anchors' IoU of two rectangles, both with integer corners.
pub fn iou(a: &GraspRect, b: &GraspRect) -> f64 {
    iou_corners(&a.corners(), &b.corners(), Corners::Rounded, Corners::Rounded)
}

/// The anchors' IoU of two quadrilaterals given in cyclic corner order (`x` = column).
pub fn iou_corners(a: &[Point; 4], b: &[Point; 4], round_a: Corners, round_b: Corners) -> f64 {
    let pa = Polygon::new(a, round_a);
    let pb = Polygon::new(b, round_b);
    let (Some(sa), Some(sb)) = (pa.scan(), pb.scan()) else {
        return 0.0;
    };
    let r0 = sa.r0.min(sb.r0);
    let c0 = sa.c0.min(sb.c0);
    let rows = (sa.r1.max(sb.r1) - r0 + 1) as usize;
    let cols = (sa.c1.max(sb.c1) - c0 + 1) as usize;
    let mut canvas = vec![0u8; rows * cols];
    let mut drawn = [0usize; 2];
    for (bit, (poly, scan)) in [(&pa, &sa), (&pb, &sb)].into_iter().enumerate() {
        for r in scan.r0..=scan.r1 {
            for c in scan.c0..=scan.c1 {
                if poly.contains(c as f64, r as f64) {
                    canvas[(r - r0) as usize * cols + (c - c0) as usize] |= 1 << bit;
                    drawn[bit] += 1;
                }
            }
        }
    }
    // The anchors return 0 as soon as either polygon has no pixel (their `max()` of an empty
    // array raises and is caught).
    if drawn[0] == 0 || drawn[1] == 0 {
        return 0.0;
    }
    let mut union = 0usize;
    let mut inter = 0usize;
    for &v in &canvas {
        union += usize::from(v != 0);
        inter += usize::from(v == 3);
    }
    if union == 0 {
        0.0
    } else {
        inter as f64 / union as f64
    }
}

struct Polygon {
    xs: [f64; 4],
    ys: [f64; 4],
}

struct Scan {
    r0: i64,
    r1: i64,
    c0: i64,
    c1: i64,
}

impl Polygon {
    fn new(c: &[Point; 4], mode: Corners) -> Self {
        let f = |v: f64| match mode {
            Corners::Rounded => v.round_ties_even(),
            Corners::AsGiven => v,
        };
        Self {
            xs: [f(c[0].x), f(c[1].x), f(c[2].x), f(c[3].x)],
            ys: [f(c[0].y), f(c[1].y), f(c[2].y), f(c[3].y)],
        }
    }

    /// skimage's scan ranges: start at `int(max(0, min))` (truncation), end at `ceil(max)`.
    fn scan(&self) -> Option<Scan> {
        let fold = |v: &[f64; 4]| {
            v.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &x| (lo.min(x), hi.max(x)))
        };
        let (ylo, yhi) = fold(&self.ys);
        let (xlo, xhi) = fold(&self.xs);
        if !(ylo.is_finite() && yhi.is_finite() && xlo.is_finite() && xhi.is_finite()) {
            return None;
        }
        let s = Scan {
            r0: ylo.max(0.0) as i64,
            r1: yhi.ceil() as i64,
            c0: xlo.max(0.0) as i64,
            c1: xhi.ceil() as i64,
        };
        (s.r1 >= s.r0 && s.c1 >= s.c0).then_some(s)
    }

    /// skimage's `point_in_polygon` (O'Rourke's crossing test, ch. 7): true for inside, on an
    /// edge or within 1e-12 of a vertex.
    fn contains(&self, x: f64, y: f64) -> bool {
        const EPS: f64 = 1e-12;
        let mut x1 = self.xs[3] - x;
        let mut y1 = self.ys[3] - y;
        let (mut r_cross, mut l_cross) = (0u32, 0u32);
        for i in 0..4 {
            let x0 = self.xs[i] - x;
            let y0 = self.ys[i] - y;
            if -EPS < x0 && x0 < EPS && -EPS < y0 && y0 < EPS {
                return true;
            }
            if (y0 > 0.0) != (y1 > 0.0) && (x0 * y1 - x1 * y0) / (y1 - y0) > 0.0 {
                r_cross += 1;
            }
            if (y0 < 0.0) != (y1 < 0.0) && (x0 * y1 - x1 * y0) / (y1 - y0) < 0.0 {
                l_cross += 1;
            }
            x1 = x0;
            y1 = y0;
        }
        (r_cross & 1) != (l_cross & 1) || (r_cross & 1) == 1
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn poly(c: &[(f64, f64); 4]) -> [Point; 4] {
        [
            Point::new(c[0].0, c[0].1),
            Point::new(c[1].0, c[1].1),
            Point::new(c[2].0, c[2].1),
            Point::new(c[3].0, c[3].1),
        ]
    }

    #[test]
    fn skimage_docstring_example() {
        // The triangle of skimage.draw.polygon's docstring: x = [1, 7, 4, 1], y = [1, 2, 8, 1].
        let tri = Polygon { xs: [1.0, 7.0, 4.0, 1.0], ys: [1.0, 2.0, 8.0, 1.0] };
        for (r, c) in [(2, 2), (2, 6), (3, 3), (4, 4), (5, 5), (7, 4)] {
            assert!(tri.contains(c as f64, r as f64), "({r}, {c}) should be inside");
        }
        for (r, c) in [(0, 0), (2, 8), (8, 0), (4, 1), (9, 9)] {
            assert!(!tri.contains(c as f64, r as f64), "({r}, {c}) should be outside");
        }
        // Vertices and edge points are included.
        assert!(tri.contains(7.0, 2.0));
        assert!(tri.contains(4.0, 8.0));
    }

    #[test]
    fn boundary_pixels_count() {
        // A 2 x 2 square with integer corners covers 3 x 3 pixel centres; shifted by one column
        // the two share 2 x 3: 6 / 12.
        let a = poly(&[(0.0, 0.0), (2.0, 0.0), (2.0, 2.0), (0.0, 2.0)]);
        let b = poly(&[(1.0, 0.0), (3.0, 0.0), (3.0, 2.0), (1.0, 2.0)]);
        let v = iou_corners(&a, &b, Corners::Rounded, Corners::Rounded);
        assert!((v - 0.5).abs() < 1e-15, "{v}");
    }

    #[test]
    fn negative_coordinates_are_clipped() {
        // Identical rectangles, half of each at negative columns: the drawn halves still agree.
        let a = poly(&[(-10.0, 0.0), (10.0, 0.0), (10.0, 4.0), (-10.0, 4.0)]);
        assert_eq!(iou_corners(&a, &a, Corners::Rounded, Corners::Rounded), 1.0);
        // Shifted copies: the exact IoU is 14 / 26, but only 5 x 5 of the 11 x 5 drawn pixels agree.
        let b = poly(&[(-16.0, 0.0), (4.0, 0.0), (4.0, 4.0), (-16.0, 4.0)]);
        let v = iou_corners(&a, &b, Corners::Rounded, Corners::Rounded);
        assert!((v - 25.0 / 55.0).abs() < 1e-15, "{v}");
        // Entirely at negative coordinates: nothing drawn, IoU 0.
        let c = poly(&[(-10.0, -10.0), (-2.0, -10.0), (-2.0, -2.0), (-10.0, -2.0)]);
        assert_eq!(iou_corners(&c, &c, Corners::Rounded, Corners::Rounded), 0.0);
    }

    #[test]
    fn rounding_is_half_to_even() {
        let p = Polygon::new(&poly(&[(0.5, 1.5), (2.5, 1.5), (2.5, 3.5), (0.5, 3.5)]), Corners::Rounded);
        assert_eq!(p.xs, [0.0, 2.0, 2.0, 0.0]);
        assert_eq!(p.ys, [2.0, 2.0, 4.0, 4.0]);
    }
}
