//! From an image grasp to a gripper pose in the robot's frame (the paper's eq. 4): camera
//! intrinsics and undistortion, depth at the grasp, hand-eye transforms, and the gripper pose.
//!
//! Frames (SPEC.md): the camera frame has x right, y down, z along the optical axis, metres;
//! `robot_from_camera` maps camera points to robot points. See README.md for a RealSense setup.
//!
//! ```
//! use robot_pose::{grasp_pose, CameraIntrinsics, ImageGrasp, PoseConfig};
//!
//! // A 640 x 480 pinhole camera looking straight down from 0.8 m above the robot's origin:
//! // camera x = robot x, camera y = -robot y, camera z = -robot z.
//! let camera = CameraIntrinsics::pinhole(600.0, 600.0, 320.0, 240.0, 640, 480);
//! let robot_from_camera = robot_pose::robot_from_camera_from_str(
//!     r#"{"matrix": [[1, 0, 0, 0], [0, -1, 0, 0], [0, 0, -1, 0.8], [0, 0, 0, 1]]}"#,
//!     "example",
//!     true,
//! )?;
//! // 60 px wide, opening along the image x axis, 60 px right of the centre, at 0.75 m depth.
//! let grasp = ImageGrasp { u: 380.0, v: 240.0, theta: 0.0, width_px: 60.0, depth_m: Some(0.75) };
//! let pose = grasp_pose(&grasp, &camera, &robot_from_camera, &PoseConfig::default())?;
//! let [x, y, z] = pose.center_in_robot;
//! assert!((x - 0.075).abs() < 1e-12 && y.abs() < 1e-12 && (z - 0.05).abs() < 1e-12);
//! assert!((pose.width_m - 0.075).abs() < 1e-12); // 60 px at 0.75 m with f = 600 px
//! # Ok::<(), robot_pose::PoseError>(())
//! ```

mod camera_info;
mod depth;
mod error;
mod grasp;
mod intrinsics;
mod transform;

pub use depth::{depth_at, DepthFile, DepthImage};
pub use error::PoseError;
pub use grasp::{
    grasp_pose, poses_for_grasps, try_poses_for_grasps, DepthKind, GripperPose, ImageGrasp, PoseConfig,
};
pub use intrinsics::{CameraIntrinsics, Distortion};
pub use nalgebra::{Isometry3, Point3};
pub use transform::{
    isometry_from_matrix, isometry_from_translation_quaternion, load_robot_from_camera,
    load_robot_from_camera_eye_in_hand, load_transform, robot_from_camera_eye_in_hand,
    robot_from_camera_from_str, LAST_ROW_TOLERANCE, ORTHONORMAL_TOLERANCE,
};
