use crate::angle::canonical_angle;
use serde::{Deserialize, Serialize};

/// A point in image pixels: `x` = column, `y` = row (`y` down).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Point {
    pub x: f64,
    pub y: f64,
}

impl Point {
    pub const fn new(x: f64, y: f64) -> Self {
        Self { x, y }
    }
}

/// An oriented grasp rectangle in image pixels.
///
/// `length_px` is the opening width along the opening axis (the paper's w), `jaw_px` the size
/// of the jaws across it (the paper's h), both in pixels; their JSON keys stay `length` and
/// `jaw` (the files written before these names, and the Python API, use them). `theta` is kept
/// canonical in `[-pi/2, pi/2)` by every constructor and transform.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct GraspRect {
    pub x: f64,
    pub y: f64,
    pub theta: f64,
    #[serde(rename = "length", alias = "length_px")]
    pub length_px: f64,
    #[serde(rename = "jaw", alias = "jaw_px")]
    pub jaw_px: f64,
}

impl GraspRect {
    pub fn new(x: f64, y: f64, theta: f64, length: f64, jaw: f64) -> Self {
        Self { x, y, theta: canonical_angle(theta), length_px: length, jaw_px: jaw }
    }

    pub fn center(&self) -> Point {
        Point::new(self.x, self.y)
    }

    /// Unit vector of the opening axis, `(cos theta, -sin theta)`.
    pub fn opening_dir(&self) -> Point {
        Point::new(self.theta.cos(), -self.theta.sin())
    }

    /// Unit vector across the opening axis (along the jaws), the opening axis turned by +90
    /// degrees in the image: `(sin theta, cos theta)`.
    pub fn jaw_dir(&self) -> Point {
        Point::new(self.theta.sin(), self.theta.cos())
    }

    /// From four corners in Cornell order: corner0 -> corner1 runs along the opening axis,
    /// corner1 -> corner2 along the jaw. The centre is the mean of the corners.
    pub fn from_corners(c: &[Point; 4]) -> Self {
        let x = (c[0].x + c[1].x + c[2].x + c[3].x) / 4.0;
        let y = (c[0].y + c[1].y + c[2].y + c[3].y) / 4.0;
        let theta = (-(c[1].y - c[0].y)).atan2(c[1].x - c[0].x);
        let length = (c[1].x - c[0].x).hypot(c[1].y - c[0].y);
        let jaw = (c[2].x - c[1].x).hypot(c[2].y - c[1].y);
        Self::new(x, y, theta, length, jaw)
    }

    /// Corners in Cornell order (corner0 -> corner1 along the opening axis).
    pub fn corners(&self) -> [Point; 4] {
        let u = self.opening_dir();
        let v = self.jaw_dir();
        let (hl, hj) = (self.length_px / 2.0, self.jaw_px / 2.0);
        let at = |a: f64, b: f64| Point::new(self.x + a * u.x + b * v.x, self.y + a * u.y + b * v.y);
        [at(-hl, -hj), at(hl, -hj), at(hl, hj), at(-hl, hj)]
    }

    pub fn area(&self) -> f64 {
        self.length_px * self.jaw_px
    }

    /// Scaled about the image origin by `factor` (both axes): positions and sizes scale.
    pub fn scaled(&self, factor: f64) -> Self {
        Self {
            x: self.x * factor,
            y: self.y * factor,
            length_px: self.length_px * factor,
            jaw_px: self.jaw_px * factor,
            ..*self
        }
    }

    /// Scaled about `pivot` by `factor`.
    pub fn scaled_about(&self, factor: f64, pivot: Point) -> Self {
        Self {
            x: pivot.x + (self.x - pivot.x) * factor,
            y: pivot.y + (self.y - pivot.y) * factor,
            length_px: self.length_px * factor,
            jaw_px: self.jaw_px * factor,
            ..*self
        }
    }

    pub fn translated(&self, dx: f64, dy: f64) -> Self {
        Self { x: self.x + dx, y: self.y + dy, ..*self }
    }

    /// Turned by `angle` radians counter-clockwise as seen in the image, about `pivot`. This is
    /// the same motion as rotating the image content by `angle` counter-clockwise.
    pub fn rotated(&self, angle: f64, pivot: Point) -> Self {
        let (s, c) = angle.sin_cos();
        let (dx, dy) = (self.x - pivot.x, self.y - pivot.y);
        Self::new(
            pivot.x + c * dx + s * dy,
            pivot.y - s * dx + c * dy,
            self.theta + angle,
            self.length_px,
            self.jaw_px,
        )
    }

    /// Mirrored left-right in an image `width_px` pixels wide (column `i` -> `width_px - 1 - i`).
    pub fn flipped_horizontally(&self, width_px: usize) -> Self {
        Self::new(width_px as f64 - 1.0 - self.x, self.y, -self.theta, self.length_px, self.jaw_px)
    }

    /// True when every field is finite.
    pub fn is_finite(&self) -> bool {
        [self.x, self.y, self.theta, self.length_px, self.jaw_px].iter().all(|v| v.is_finite())
    }
}

/// A detected grasp: a rectangle and the network's quality for it (higher is better).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Grasp {
    pub rect: GraspRect,
    pub quality: f64,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::angle_diff_mod_pi;
    use approx::assert_relative_eq;
    use proptest::prelude::*;
    use std::f64::consts::{FRAC_PI_2, PI};

    #[test]
    fn json_keys_stay_length_and_jaw_and_the_unit_names_are_read_too() {
        let r = GraspRect::new(10.0, 20.0, 0.5, 30.0, 12.0);
        let text = serde_json::to_string(&r).unwrap();
        assert_eq!(text, r#"{"x":10.0,"y":20.0,"theta":0.5,"length":30.0,"jaw":12.0}"#);
        let by_unit: GraspRect =
            serde_json::from_str(r#"{"x":10.0,"y":20.0,"theta":0.5,"length_px":30.0,"jaw_px":12.0}"#)
                .unwrap();
        assert_eq!(by_unit, r);
    }

    fn close(a: Point, b: Point) -> bool {
        (a.x - b.x).abs() < 1e-9 && (a.y - b.y).abs() < 1e-9
    }

    #[test]
    fn axis_aligned_corners_follow_cornell_order() {
        // theta = 0: opening axis along +x; the jaw runs along +y (down).
        let r = GraspRect::new(10.0, 20.0, 0.0, 8.0, 4.0);
        let c = r.corners();
        assert!(close(c[0], Point::new(6.0, 18.0)));
        assert!(close(c[1], Point::new(14.0, 18.0)));
        assert!(close(c[2], Point::new(14.0, 22.0)));
        assert!(close(c[3], Point::new(6.0, 22.0)));
    }

    #[test]
    fn cornell_angle_convention() {
        // corner1 up and to the right of corner0 in the image: counter-clockwise, positive.
        let c = [Point::new(0.0, 10.0), Point::new(10.0, 0.0), Point::new(12.0, 2.0), Point::new(2.0, 12.0)];
        let r = GraspRect::from_corners(&c);
        assert_relative_eq!(r.theta, PI / 4.0, epsilon = 1e-12);
        assert_relative_eq!(r.length_px, 200f64.sqrt(), epsilon = 1e-12);
        assert_relative_eq!(r.jaw_px, 8f64.sqrt(), epsilon = 1e-12);
    }

    #[test]
    fn rotation_by_quarter_turn() {
        let r = GraspRect::new(10.0, 0.0, 0.0, 4.0, 2.0).rotated(FRAC_PI_2, Point::new(0.0, 0.0));
        // A point to the right of the pivot goes up (negative y) when turned counter-clockwise.
        assert_relative_eq!(r.x, 0.0, epsilon = 1e-12);
        assert_relative_eq!(r.y, -10.0, epsilon = 1e-12);
        assert_relative_eq!(r.theta, -FRAC_PI_2, epsilon = 1e-12);
    }

    fn rect_strategy() -> impl Strategy<Value = GraspRect> {
        (-500.0f64..500.0, -500.0f64..500.0, -4.0f64..4.0, 1.0f64..200.0, 1.0f64..100.0)
            .prop_map(|(x, y, t, l, j)| GraspRect::new(x, y, t, l, j))
    }

    proptest! {
        #[test]
        fn corners_round_trip(r in rect_strategy()) {
            let back = GraspRect::from_corners(&r.corners());
            prop_assert!((back.x - r.x).abs() < 1e-9 && (back.y - r.y).abs() < 1e-9);
            prop_assert!(angle_diff_mod_pi(back.theta, r.theta) < 1e-9);
            prop_assert!((back.length_px - r.length_px).abs() < 1e-9 && (back.jaw_px - r.jaw_px).abs() < 1e-9);
            let again = back.corners();
            let c = r.corners();
            // Same corners, up to the pi symmetry (which swaps corner 0/1 with 2/3).
            let same = (0..4).all(|i| close(again[i], c[i]));
            let swapped = (0..4).all(|i| close(again[i], c[(i + 2) % 4]));
            prop_assert!(same || swapped);
        }

        #[test]
        fn invariant_under_pi(r in rect_strategy()) {
            let t = GraspRect::new(r.x, r.y, r.theta + PI, r.length_px, r.jaw_px);
            prop_assert!((t.theta - r.theta).abs() < 1e-9 || angle_diff_mod_pi(t.theta, r.theta) < 1e-9);
            let mut a: Vec<(i64, i64)> = r.corners().iter().map(|p| ((p.x * 1e6).round() as i64, (p.y * 1e6).round() as i64)).collect();
            let mut b: Vec<(i64, i64)> = t.corners().iter().map(|p| ((p.x * 1e6).round() as i64, (p.y * 1e6).round() as i64)).collect();
            a.sort_unstable();
            b.sort_unstable();
            for (p, q) in a.iter().zip(&b) {
                prop_assert!((p.0 - q.0).abs() <= 2 && (p.1 - q.1).abs() <= 2);
            }
        }

        #[test]
        fn rotation_then_inverse_is_identity(r in rect_strategy(), a in -4.0f64..4.0) {
            let pivot = Point::new(12.0, -7.0);
            let back = r.rotated(a, pivot).rotated(-a, pivot);
            prop_assert!((back.x - r.x).abs() < 1e-9 && (back.y - r.y).abs() < 1e-9);
            prop_assert!(angle_diff_mod_pi(back.theta, r.theta) < 1e-9);
        }

        #[test]
        fn rotation_moves_corners_rigidly(r in rect_strategy(), a in -4.0f64..4.0) {
            let pivot = Point::new(3.0, 5.0);
            let (s, c) = a.sin_cos();
            let turned: Vec<Point> = r.corners().iter().map(|p| {
                let (dx, dy) = (p.x - pivot.x, p.y - pivot.y);
                Point::new(pivot.x + c * dx + s * dy, pivot.y - s * dx + c * dy)
            }).collect();
            let got = r.rotated(a, pivot).corners();
            let same = (0..4).all(|i| close(got[i], turned[i]) || close(got[i], turned[(i + 2) % 4]));
            prop_assert!(same);
        }

        #[test]
        fn flip_twice_is_identity(r in rect_strategy()) {
            let back = r.flipped_horizontally(640).flipped_horizontally(640);
            prop_assert!((back.x - r.x).abs() < 1e-9);
            prop_assert!(angle_diff_mod_pi(back.theta, r.theta) < 1e-9);
        }
    }
}
