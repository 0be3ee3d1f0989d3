//! Grasp types and the image-frame conventions every crate shares (`../shared/SPEC.md`).
//!
//! Pixel coordinates: `x` = column, `y` = row, origin top-left, `y` down; integers are pixel
//! centres. A grasp angle `theta` (radians) is the direction of the gripper's opening axis,
//! counter-clockwise as seen in the image: the opening direction is `(cos theta, -sin theta)`.
//! A grasp and the same grasp turned by pi are equal; the canonical range is `[-pi/2, pi/2)`.

mod angle;
mod rect;

pub use angle::{angle_diff_mod_pi, canonical_angle};
pub use rect::{Grasp, GraspRect, Point};
