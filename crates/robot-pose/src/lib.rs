//! From an image grasp to a gripper pose in the robot's frame (the paper's eq. 4): camera
//! intrinsics and undistortion, depth at the grasp, hand-eye transforms, and the gripper pose.
//!
//! Frames (SPEC.md): the camera frame has x right, y down, z along the optical axis, metres;
//! `robot_from_camera` maps camera points to robot points. See README.md for a RealSense setup.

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
