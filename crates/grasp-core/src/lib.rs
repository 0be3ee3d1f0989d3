//! Grasp types and the image-frame conventions every crate shares (`../shared/SPEC.md`), and the
//! workspace's one atomic file write ([`atomic`]), running min/max filter ([`van_herk`]) and
//! cache folder rule ([`cache`]), all std only.
//!
//! Pixel coordinates: `x` = column, `y` = row, origin top-left, `y` down; integers are pixel
//! centres. A grasp angle `theta` (radians) is the direction of the gripper's opening axis,
//! counter-clockwise as seen in the image: the opening direction is `(cos theta, -sin theta)`.
//! A grasp and the same grasp turned by pi are equal; the canonical range is `[-pi/2, pi/2)`.
//!
//! ```
//! use grasp_core::{angle_diff_mod_pi, GraspRect, Point};
//! use std::f64::consts::PI;
//!
//! // A 60 x 20 px grasp at (100, 80), opening axis 30 degrees counter-clockwise in the image.
//! let r = GraspRect::new(100.0, 80.0, PI / 6.0, 60.0, 20.0);
//! let c = r.corners(); // Cornell order: c[0] -> c[1] runs along the opening axis
//! assert!(c[1].y < c[0].y, "counter-clockwise in the image goes up (y points down)");
//! let back = GraspRect::from_corners(&c);
//! assert!((back.x - 100.0).abs() < 1e-9 && (back.length_px - 60.0).abs() < 1e-9);
//! // Turned by pi it is the same grasp: the angle stays canonical in [-pi/2, pi/2).
//! let turned = r.rotated(PI, Point::new(100.0, 80.0));
//! assert!(angle_diff_mod_pi(turned.theta, r.theta) < 1e-9);
//! assert!((-PI / 2.0..PI / 2.0).contains(&turned.theta));
//! ```

mod angle;
pub mod atomic;
pub mod cache;
mod rect;
pub mod van_herk;

pub use angle::{angle_diff_mod_pi, canonical_angle};
pub use rect::{Grasp, GraspRect, Point};
