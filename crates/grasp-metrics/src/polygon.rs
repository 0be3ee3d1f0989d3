//! Exact intersection of convex polygons by Sutherland-Hodgman clipping, in f64.
//!
//! Every polygon here is small (a rectangle clipped by at most four half-planes), so it lives in
//! a fixed array on the stack: no allocation per pair.

use grasp_core::Point;

/// Capacity of a clipped polygon. Clipping an n-gon by one half-plane emits every vertex on the
/// inside plus one point per strict sign change. Even when rounding makes the sign sequence of a
/// nearly degenerate polygon non-convex, each run of outside vertices is bounded by two changes
/// and is separated from the next run by an inside vertex, so the output has at most
/// `n + n / 2` vertices: 4 -> 6 -> 9 -> 13 -> 19 after four clips. 20 can never overflow.
pub(crate) const CAPACITY: usize = 20;

#[derive(Clone, Copy, Debug)]
pub(crate) struct Poly {
    pub pts: [Point; CAPACITY],
    pub n: usize,
}

impl Poly {
    pub const EMPTY: Poly = Poly { pts: [Point::new(0.0, 0.0); CAPACITY], n: 0 };

    pub fn from_slice(pts: &[Point]) -> Self {
        let mut p = Self::EMPTY;
        for &q in pts.iter().take(CAPACITY) {
            p.push(q);
        }
        p
    }

    #[inline]
    fn push(&mut self, p: Point) {
        // Unreachable by the bound on CAPACITY; the guard keeps a logic error from panicking.
        if self.n < CAPACITY {
            self.pts[self.n] = p;
            self.n += 1;
        }
    }

    pub fn as_slice(&self) -> &[Point] {
        &self.pts[..self.n]
    }
}

/// The half-plane `nx * x + ny * y <= c`.
#[derive(Clone, Copy, Debug)]
pub(crate) struct HalfPlane {
    pub nx: f64,
    pub ny: f64,
    pub c: f64,
}

impl HalfPlane {
    /// The closed left side of the directed edge `p -> q` (the inside of a polygon whose
    /// shoelace area is positive).
    pub fn left_of(p: Point, q: Point) -> Self {
        let (dx, dy) = (q.x - p.x, q.y - p.y);
        Self { nx: dy, ny: -dx, c: dy * p.x - dx * p.y }
    }

    /// Positive inside, negative outside.
    #[inline]
    fn slack(&self, p: Point) -> f64 {
        self.c - (self.nx * p.x + self.ny * p.y)
    }
}

/// `input` clipped to the closed half-plane `h`, written to `out`.
///
/// A point is emitted only where the signs are strictly opposite, so vertices lying exactly on
/// the line are kept once and never duplicated. The crossing parameter `s0 / (s0 - s1)` has a
/// denominator at least as large as its numerator in magnitude, so it stays within `[0, 1]` and
/// parallel or coincident edges cannot produce far-away points.
#[inline]
pub(crate) fn clip(input: &Poly, h: HalfPlane, out: &mut Poly) {
    out.n = 0;
    let n = input.n;
    if n == 0 {
        return;
    }
    let mut prev = input.pts[n - 1];
    let mut s_prev = h.slack(prev);
    for &cur in &input.pts[..n] {
        let s_cur = h.slack(cur);
        if (s_prev > 0.0 && s_cur < 0.0) || (s_prev < 0.0 && s_cur > 0.0) {
            let t = s_prev / (s_prev - s_cur);
            out.push(Point::new(prev.x + (cur.x - prev.x) * t, prev.y + (cur.y - prev.y) * t));
        }
        if s_cur >= 0.0 {
            out.push(cur);
        }
        prev = cur;
        s_prev = s_cur;
    }
}

/// Area of `subject` clipped by every half-plane in turn (signed like `subject`).
///
/// Two buffers are used in turn, so no polygon is copied between clips.
#[inline]
pub(crate) fn clipped_area(subject: &[Point], planes: &[HalfPlane]) -> f64 {
    let mut a = Poly::from_slice(subject);
    let mut b = Poly::EMPTY;
    for (i, &h) in planes.iter().enumerate() {
        let n = if i % 2 == 0 {
            clip(&a, h, &mut b);
            b.n
        } else {
            clip(&b, h, &mut a);
            a.n
        };
        if n < 3 {
            return 0.0;
        }
    }
    let out = if planes.len() % 2 == 1 { &b } else { &a };
    signed_area(out.as_slice())
}

/// Signed shoelace area (positive for counter-clockwise in a y-up frame), taken about the first
/// vertex so that far-from-origin coordinates do not cancel.
#[inline]
pub(crate) fn signed_area(pts: &[Point]) -> f64 {
    if pts.len() < 3 {
        return 0.0;
    }
    let o = pts[0];
    let mut twice = 0.0;
    for w in pts[1..].windows(2) {
        let (ax, ay) = (w[0].x - o.x, w[0].y - o.y);
        let (bx, by) = (w[1].x - o.x, w[1].y - o.y);
        twice += ax * by - ay * bx;
    }
    0.5 * twice
}

/// IoU from the two areas and the (possibly slightly over-estimated) intersection area.
///
/// Rounding can put the clipped area a few ulps above the smaller polygon (containment,
/// identical rectangles); clamping to the smaller area keeps the result in `[0, 1]`. A zero
/// union (both polygons degenerate) gives 0, and so does any non-finite input: a degenerate
/// or broken rectangle never matches.
#[inline]
pub(crate) fn iou_from_areas(area_a: f64, area_b: f64, inter: f64) -> f64 {
    if !(area_a > 0.0 && area_b > 0.0) {
        return 0.0;
    }
    let inter = inter.abs().min(area_a).min(area_b);
    let union = area_a + area_b - inter;
    let iou = inter / union;
    if iou.is_finite() {
        iou.clamp(0.0, 1.0)
    } else {
        0.0
    }
}

fn cross(o: Point, a: Point, b: Point) -> f64 {
    (a.x - o.x) * (b.y - o.y) - (a.y - o.y) * (b.x - o.x)
}

/// True when the cyclic order `p` turns the same way at every vertex (zero turns allowed).
fn is_convex_order(p: &[Point; 4]) -> bool {
    let mut pos = false;
    let mut neg = false;
    for i in 0..4 {
        let c = cross(p[i], p[(i + 1) % 4], p[(i + 2) % 4]);
        pos |= c > 0.0;
        neg |= c < 0.0;
    }
    !(pos && neg)
}

/// The convex hull of four corners given in any order, as a positively oriented polygon.
///
/// A rectangle given in any of its 24 corner orders comes out the same. For a set that is not
/// in convex position (one point inside the triangle of the others) the inner point is dropped.
pub(crate) fn convex_hull4(c: &[Point; 4]) -> Poly {
    let orders = [[0, 1, 2, 3], [0, 1, 3, 2], [0, 2, 1, 3]];
    for ord in orders {
        let p = [c[ord[0]], c[ord[1]], c[ord[2]], c[ord[3]]];
        if is_convex_order(&p) {
            return oriented(&p);
        }
    }
    // Not in convex position: the hull is a triangle. The order with the largest area is simple
    // and has the inner point as its only reflex vertex.
    let mut best = [c[0], c[1], c[2], c[3]];
    let mut best_area = -1.0;
    for ord in orders {
        let p = [c[ord[0]], c[ord[1]], c[ord[2]], c[ord[3]]];
        let a = signed_area(&p).abs();
        if a > best_area {
            best_area = a;
            best = p;
        }
    }
    let sign = signed_area(&best).signum();
    let mut tri = Poly::EMPTY;
    for i in 0..4 {
        let turn = cross(best[(i + 3) % 4], best[i], best[(i + 1) % 4]);
        if turn * sign >= 0.0 {
            tri.push(best[i]);
        }
    }
    orient(tri)
}

fn oriented(p: &[Point; 4]) -> Poly {
    orient(Poly::from_slice(p))
}

fn orient(mut poly: Poly) -> Poly {
    if signed_area(poly.as_slice()) < 0.0 {
        poly.pts[..poly.n].reverse();
    }
    poly
}

/// IoU of two convex polygons (positively oriented, at most four edges in `b`).
pub(crate) fn convex_iou(a: &Poly, b: &Poly) -> f64 {
    let area_a = signed_area(a.as_slice());
    let area_b = signed_area(b.as_slice());
    if !(area_a > 0.0 && area_b > 0.0) {
        return 0.0;
    }
    // Work about b's first vertex: the clip arithmetic then sees pixel-sized numbers.
    let o = b.pts[0];
    let shift = |p: &Poly| {
        let mut q = *p;
        for v in &mut q.pts[..q.n] {
            *v = Point::new(v.x - o.x, v.y - o.y);
        }
        q
    };
    let (a_local, b_local) = (shift(a), shift(b));
    let mut planes = [HalfPlane { nx: 0.0, ny: 0.0, c: 0.0 }; 4];
    let m = b_local.n.min(4);
    for i in 0..m {
        planes[i] = HalfPlane::left_of(b_local.pts[i], b_local.pts[(i + 1) % m]);
    }
    iou_from_areas(area_a, area_b, clipped_area(a_local.as_slice(), &planes[..m]))
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    fn square(x0: f64, y0: f64, s: f64) -> [Point; 4] {
        [Point::new(x0, y0), Point::new(x0 + s, y0), Point::new(x0 + s, y0 + s), Point::new(x0, y0 + s)]
    }

    #[test]
    fn hull_of_any_corner_order_has_the_rectangle_area() {
        let c = square(1.0, 2.0, 3.0);
        let perms: [[usize; 4]; 6] =
            [[0, 1, 2, 3], [0, 2, 1, 3], [3, 1, 0, 2], [2, 0, 3, 1], [1, 3, 2, 0], [3, 2, 1, 0]];
        for p in perms {
            let h = convex_hull4(&[c[p[0]], c[p[1]], c[p[2]], c[p[3]]]);
            assert_eq!(h.n, 4);
            assert_relative_eq!(signed_area(h.as_slice()), 9.0, epsilon = 1e-12);
        }
    }

    #[test]
    fn hull_drops_an_inner_point() {
        let c = [Point::new(0.0, 0.0), Point::new(4.0, 0.0), Point::new(1.0, 1.0), Point::new(0.0, 4.0)];
        let h = convex_hull4(&c);
        assert_eq!(h.n, 3);
        assert_relative_eq!(signed_area(h.as_slice()), 8.0, epsilon = 1e-12);
    }

    #[test]
    fn clipping_on_the_line_adds_no_duplicates() {
        let a = oriented(&square(0.0, 0.0, 2.0));
        // x <= 2: the right edge lies on the line.
        let mut out = Poly::EMPTY;
        clip(&a, HalfPlane { nx: 1.0, ny: 0.0, c: 2.0 }, &mut out);
        assert_eq!(out.n, 4);
        // x <= 1 cuts the square in half.
        clip(&a, HalfPlane { nx: 1.0, ny: 0.0, c: 1.0 }, &mut out);
        assert_eq!(out.n, 4);
        assert_relative_eq!(signed_area(out.as_slice()), 2.0, epsilon = 1e-12);
    }

    #[test]
    fn shared_edge_and_touching_squares() {
        let a = oriented(&square(0.0, 0.0, 2.0));
        let touching = oriented(&square(2.0, 0.0, 2.0));
        assert_eq!(convex_iou(&a, &touching), 0.0);
        let half = oriented(&[
            Point::new(0.0, 0.0),
            Point::new(1.0, 0.0),
            Point::new(1.0, 2.0),
            Point::new(0.0, 2.0),
        ]);
        assert_relative_eq!(convex_iou(&a, &half), 0.5, epsilon = 1e-15);
        assert_relative_eq!(convex_iou(&half, &a), 0.5, epsilon = 1e-15);
    }

    #[test]
    fn degenerate_polygons_give_zero() {
        let a = oriented(&square(0.0, 0.0, 2.0));
        let line = oriented(&[
            Point::new(0.0, 0.0),
            Point::new(1.0, 1.0),
            Point::new(2.0, 2.0),
            Point::new(1.0, 1.0),
        ]);
        assert_eq!(convex_iou(&a, &line), 0.0);
        assert_eq!(convex_iou(&line, &line), 0.0);
        let nan = oriented(&[
            Point::new(f64::NAN, 0.0),
            Point::new(1.0, 0.0),
            Point::new(1.0, 1.0),
            Point::new(0.0, 1.0),
        ]);
        assert_eq!(convex_iou(&a, &nan), 0.0);
    }
}
