use nalgebra::{Point3, Unit, Vector3};
use serde::{Deserialize, Serialize};

/// Lens distortion, with OpenCV's (and ROS's) coefficient names and meaning. Coefficients act
/// on normalised image coordinates `(x, y) = (X / Z, Y / Z)`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub enum Distortion {
    /// An ideal pinhole (or an already rectified image).
    #[default]
    None,
    /// ROS `plumb_bob`, OpenCV's 5-coefficient Brown-Conrady model `k1 k2 p1 p2 k3`.
    PlumbBob { k1: f64, k2: f64, p1: f64, p2: f64, k3: f64 },
    /// ROS `rational_polynomial`, OpenCV's 8-coefficient model `k1 k2 p1 p2 k3 k4 k5 k6`.
    RationalPolynomial { k1: f64, k2: f64, p1: f64, p2: f64, k3: f64, k4: f64, k5: f64, k6: f64 },
}

/// Coefficients in OpenCV's order, zeros where the model has none.
#[derive(Debug, Clone, Copy)]
struct Coeffs {
    k: [f64; 6],
    p1: f64,
    p2: f64,
}

impl Distortion {
    fn coeffs(&self) -> Coeffs {
        match *self {
            Distortion::None => Coeffs { k: [0.0; 6], p1: 0.0, p2: 0.0 },
            Distortion::PlumbBob { k1, k2, p1, p2, k3 } => Coeffs { k: [k1, k2, k3, 0.0, 0.0, 0.0], p1, p2 },
            Distortion::RationalPolynomial { k1, k2, p1, p2, k3, k4, k5, k6 } => {
                Coeffs { k: [k1, k2, k3, k4, k5, k6], p1, p2 }
            }
        }
    }

    fn is_none(&self) -> bool {
        let c = self.coeffs();
        c.k.iter().all(|&k| k == 0.0) && c.p1 == 0.0 && c.p2 == 0.0
    }

    /// Ideal normalised coordinates -> distorted normalised coordinates (OpenCV `projectPoints`).
    pub fn distort(&self, x: f64, y: f64) -> (f64, f64) {
        let c = self.coeffs();
        let r2 = x * x + y * y;
        let radial = radial_factor(&c, r2);
        let xd = x * radial + 2.0 * c.p1 * x * y + c.p2 * (r2 + 2.0 * x * x);
        let yd = y * radial + c.p1 * (r2 + 2.0 * y * y) + 2.0 * c.p2 * x * y;
        (xd, yd)
    }

    /// Distorted normalised coordinates -> ideal ones. First OpenCV's fixed-point iteration (as in
    /// `cv::undistortPoints`), then Newton steps on `distort(x, y) = (xd, yd)`: OpenCV stops after
    /// 5 iterations by default, which leaves errors that `project(deproject(p)) = p` would show
    /// for strong distortion; Newton takes the residual to rounding level.
    pub fn undistort(&self, xd: f64, yd: f64) -> (f64, f64) {
        if self.is_none() {
            return (xd, yd);
        }
        let c = self.coeffs();
        let (mut x, mut y) = (xd, yd);
        for _ in 0..FIXED_POINT_ITERATIONS {
            let r2 = x * x + y * y;
            let radial = radial_factor(&c, r2);
            if radial <= 0.0 || !radial.is_finite() {
                // Same guard as OpenCV (regression 14583): far outside the model's valid range.
                return (xd, yd);
            }
            let dx = 2.0 * c.p1 * x * y + c.p2 * (r2 + 2.0 * x * x);
            let dy = c.p1 * (r2 + 2.0 * y * y) + 2.0 * c.p2 * x * y;
            let (nx, ny) = ((xd - dx) / radial, (yd - dy) / radial);
            let step = (nx - x).abs() + (ny - y).abs();
            (x, y) = (nx, ny);
            if step < 1e-15 {
                break;
            }
        }
        self.newton_polish(&c, xd, yd, x, y)
    }

    fn newton_polish(&self, c: &Coeffs, xd: f64, yd: f64, mut x: f64, mut y: f64) -> (f64, f64) {
        let residual = |x: f64, y: f64| {
            let (px, py) = self.distort(x, y);
            (px - xd, py - yd)
        };
        let (mut fx, mut fy) = residual(x, y);
        for _ in 0..NEWTON_ITERATIONS {
            let err = fx.hypot(fy);
            if err < 1e-16 {
                break;
            }
            let [[a, b], [cc, d]] = distortion_jacobian(c, x, y);
            let det = a * d - b * cc;
            if det.abs() < 1e-300 || !det.is_finite() {
                break;
            }
            let sx = -(d * fx - b * fy) / det;
            let sy = -(-cc * fx + a * fy) / det;
            let (nfx, nfy) = residual(x + sx, y + sy);
            let new_err = nfx.hypot(nfy);
            if new_err.is_nan() || new_err >= err {
                break;
            }
            x += sx;
            y += sy;
            (fx, fy) = (nfx, nfy);
        }
        (x, y)
    }
}

const FIXED_POINT_ITERATIONS: usize = 20;
const NEWTON_ITERATIONS: usize = 10;

fn radial_factor(c: &Coeffs, r2: f64) -> f64 {
    let [k1, k2, k3, k4, k5, k6] = c.k;
    (1.0 + r2 * (k1 + r2 * (k2 + r2 * k3))) / (1.0 + r2 * (k4 + r2 * (k5 + r2 * k6)))
}

/// d(xd, yd) / d(x, y) of `Distortion::distort`.
fn distortion_jacobian(c: &Coeffs, x: f64, y: f64) -> [[f64; 2]; 2] {
    let [k1, k2, k3, k4, k5, k6] = c.k;
    let r2 = x * x + y * y;
    let num = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3));
    let den = 1.0 + r2 * (k4 + r2 * (k5 + r2 * k6));
    let dnum = k1 + r2 * (2.0 * k2 + 3.0 * k3 * r2);
    let dden = k4 + r2 * (2.0 * k5 + 3.0 * k6 * r2);
    let radial = num / den;
    let dradial = (dnum * den - num * dden) / (den * den);
    let (p1, p2) = (c.p1, c.p2);
    let dxdx = radial + 2.0 * x * x * dradial + 2.0 * p1 * y + 6.0 * p2 * x;
    let dxdy = 2.0 * x * y * dradial + 2.0 * p1 * x + 2.0 * p2 * y;
    let dydx = 2.0 * x * y * dradial + 2.0 * p1 * x + 2.0 * p2 * y;
    let dydy = radial + 2.0 * y * y * dradial + 6.0 * p1 * y + 2.0 * p2 * x;
    [[dxdx, dxdy], [dydx, dydy]]
}

/// A pinhole camera with lens distortion: the camera frame has x right, y down, z along the
/// optical axis (metres); pixel `(u, v)` is (column, row) with integers at pixel centres.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CameraIntrinsics {
    pub fx: f64,
    pub fy: f64,
    pub cx: f64,
    pub cy: f64,
    pub width_px: u32,
    pub height_px: u32,
    pub distortion: Distortion,
}

impl CameraIntrinsics {
    /// An undistorted camera from its focal lengths and principal point, in pixels.
    pub fn pinhole(fx: f64, fy: f64, cx: f64, cy: f64, width_px: u32, height_px: u32) -> Self {
        CameraIntrinsics { fx, fy, cx, cy, width_px, height_px, distortion: Distortion::None }
    }

    pub fn with_distortion(self, distortion: Distortion) -> Self {
        CameraIntrinsics { distortion, ..self }
    }

    /// Ideal normalised coordinates `(X / Z, Y / Z)` of the ray seen at pixel `(u, v)`.
    pub fn undistort_pixel(&self, u: f64, v: f64) -> (f64, f64) {
        self.distortion.undistort((u - self.cx) / self.fx, (v - self.cy) / self.fy)
    }

    /// The point seen at pixel `(u, v)` whose z (distance along the optical axis, what
    /// RealSense and most depth cameras store) is `depth_m`.
    pub fn deproject(&self, u: f64, v: f64, depth_m: f64) -> Point3<f64> {
        let (x, y) = self.undistort_pixel(u, v);
        Point3::new(x * depth_m, y * depth_m, depth_m)
    }

    /// The point seen at pixel `(u, v)` at Euclidean distance `range_m` from the optical centre
    /// (depth stored as ray length, like Cornell's point-cloud-derived `d.tiff`).
    pub fn deproject_range(&self, u: f64, v: f64, range_m: f64) -> Point3<f64> {
        Point3::from(self.ray_through_pixel(u, v).into_inner() * range_m)
    }

    /// Unit direction, in the camera frame, of the ray through pixel `(u, v)`.
    pub fn ray_through_pixel(&self, u: f64, v: f64) -> Unit<Vector3<f64>> {
        let (x, y) = self.undistort_pixel(u, v);
        Unit::new_normalize(Vector3::new(x, y, 1.0))
    }

    /// Pixel of a camera-frame point, with distortion (OpenCV `projectPoints`). Points with
    /// `z <= 0` give non-finite or meaningless pixels; see [`Self::project_checked`].
    pub fn project(&self, p_in_camera: &Point3<f64>) -> (f64, f64) {
        let (xd, yd) = self.distortion.distort(p_in_camera.x / p_in_camera.z, p_in_camera.y / p_in_camera.z);
        (self.fx * xd + self.cx, self.fy * yd + self.cy)
    }

    /// [`Self::project`], or `None` for points on or behind the camera plane.
    pub fn project_checked(&self, p_in_camera: &Point3<f64>) -> Option<(f64, f64)> {
        (p_in_camera.z > 0.0).then(|| self.project(p_in_camera))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const STRONG: Distortion = Distortion::RationalPolynomial {
        k1: -0.45,
        k2: 0.2,
        p1: 0.003,
        p2: -0.004,
        k3: -0.05,
        k4: 0.1,
        k5: 0.0,
        k6: 0.0,
    };

    #[test]
    fn jacobian_matches_finite_differences() {
        let c = STRONG.coeffs();
        let h = 1e-6;
        for &(x, y) in &[(0.3, -0.2), (-0.5, 0.4), (0.0, 0.0), (0.7, 0.1)] {
            let j = distortion_jacobian(&c, x, y);
            let (ax, ay) = STRONG.distort(x + h, y);
            let (bx, by) = STRONG.distort(x - h, y);
            let (cx, cy) = STRONG.distort(x, y + h);
            let (dx, dy) = STRONG.distort(x, y - h);
            let num = [
                [(ax - bx) / (2.0 * h), (cx - dx) / (2.0 * h)],
                [(ay - by) / (2.0 * h), (cy - dy) / (2.0 * h)],
            ];
            for r in 0..2 {
                for k in 0..2 {
                    assert!(
                        (j[r][k] - num[r][k]).abs() < 1e-7,
                        "({x}, {y}) [{r}][{k}]: {} vs {}",
                        j[r][k],
                        num[r][k]
                    );
                }
            }
        }
    }

    /// Strong barrel distortion near the corners: the fixed-point iteration alone converges
    /// slowly there; the Newton polish still inverts `distort` to rounding level.
    #[test]
    fn undistort_inverts_strong_distortion() {
        for &(x, y) in &[(0.6, 0.45), (-0.6, 0.45), (0.55, -0.5), (0.01, 0.02)] {
            let (xd, yd) = STRONG.distort(x, y);
            let (ux, uy) = STRONG.undistort(xd, yd);
            assert!((ux - x).abs() < 1e-12 && (uy - y).abs() < 1e-12, "({x}, {y}) -> ({ux}, {uy})");
        }
    }
}
