use grasp_core::{GraspRect, Point};

/// A 2-D affine map of pixel coordinates: `(x, y) -> (m0 x + m1 y + m2, m3 x + m4 y + m5)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Affine {
    pub m: [f64; 6],
}

impl Affine {
    pub const IDENTITY: Self = Self { m: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0] };

    pub fn translation(dx: f64, dy: f64) -> Self {
        Self { m: [1.0, 0.0, dx, 0.0, 1.0, dy] }
    }

    pub fn scale(sx: f64, sy: f64) -> Self {
        Self { m: [sx, 0.0, 0.0, 0.0, sy, 0.0] }
    }

    /// The map that turns image content by `angle` counter-clockwise as seen in the image (y
    /// down), about the origin; the same motion as [`GraspRect::rotated`].
    pub fn rotation(angle: f64) -> Self {
        let (s, c) = angle.sin_cos();
        Self { m: [c, s, 0.0, -s, c, 0.0] }
    }

    /// `self` after `other`: `(self * other)(p) = self(other(p))`.
    pub fn then_after(&self, other: &Self) -> Self {
        let a = &self.m;
        let b = &other.m;
        Self {
            m: [
                a[0] * b[0] + a[1] * b[3],
                a[0] * b[1] + a[1] * b[4],
                a[0] * b[2] + a[1] * b[5] + a[2],
                a[3] * b[0] + a[4] * b[3],
                a[3] * b[1] + a[4] * b[4],
                a[3] * b[2] + a[4] * b[5] + a[5],
            ],
        }
    }

    pub fn inverse(&self) -> Self {
        let m = &self.m;
        let det = m[0] * m[4] - m[1] * m[3];
        let (a, b, c, d) = (m[4] / det, -m[1] / det, -m[3] / det, m[0] / det);
        Self { m: [a, b, -(a * m[2] + b * m[5]), c, d, -(c * m[2] + d * m[5])] }
    }

    pub fn apply(&self, p: Point) -> Point {
        let m = &self.m;
        Point::new(m[0] * p.x + m[1] * p.y + m[2], m[3] * p.x + m[4] * p.y + m[5])
    }

    fn apply_linear(&self, v: Point) -> Point {
        let m = &self.m;
        Point::new(m[0] * v.x + m[1] * v.y, m[3] * v.x + m[4] * v.y)
    }

    /// The rectangle carried by the map: centre mapped, opening axis and jaw directions mapped by
    /// the linear part (exact for the similarity maps and flips that crops use).
    pub fn apply_rect(&self, r: &GraspRect) -> GraspRect {
        let c = self.apply(r.center());
        let u = self.apply_linear(r.opening_dir());
        let v = self.apply_linear(r.jaw_dir());
        GraspRect::new(c.x, c.y, (-u.y).atan2(u.x), r.length_px * u.x.hypot(u.y), r.jaw_px * v.x.hypot(v.y))
    }

    /// Pixel length scale (the square root of the absolute determinant).
    pub fn scale_factor(&self) -> f64 {
        (self.m[0] * self.m[4] - self.m[1] * self.m[3]).abs().sqrt()
    }
}
