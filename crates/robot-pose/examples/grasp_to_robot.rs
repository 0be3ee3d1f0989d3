//! Turns an image grasp into a gripper pose in the robot's frame.
//!
//! `cargo run -p robot-pose --example grasp_to_robot [-- CAMERA_INFO.yaml ROBOT_FROM_CAMERA.json]`;
//! without files: a 640 x 480 pinhole camera 0.8 m above the robot's origin, looking down.
use robot_pose::{grasp_pose, load_robot_from_camera, CameraIntrinsics, ImageGrasp, PoseConfig};
use std::path::Path;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let (camera, robot_from_camera) = match args.as_slice() {
        [cam, tf] => {
            (CameraIntrinsics::from_camera_info_yaml(Path::new(cam))?, load_robot_from_camera(Path::new(tf))?)
        }
        [] => (
            CameraIntrinsics::pinhole(615.0, 615.0, 320.0, 240.0, 640, 480),
            robot_pose::robot_from_camera_from_str(
                r#"{"matrix": [[1, 0, 0, 0.40], [0, -1, 0, 0], [0, 0, -1, 0.80], [0, 0, 0, 1]]}"#,
                "built-in example",
                true,
            )?,
        ),
        _ => return Err("usage: grasp_to_robot [CAMERA_INFO.yaml ROBOT_FROM_CAMERA.json]".into()),
    };
    // What `grasp predict` gives: centre (u, v) in pixels, angle, opening width; depth in metres.
    let grasp =
        ImageGrasp { u: 350.0, v: 260.0, theta: 30f64.to_radians(), width_px: 70.0, depth_m: Some(0.74) };
    let pose = grasp_pose(&grasp, &camera, &robot_from_camera, &PoseConfig::default())?;
    println!("grasp {grasp:?}");
    println!("centre in robot frame  {:?} m", pose.center_in_robot);
    println!("jaws in robot frame    {:?} / {:?}", pose.jaw_a_in_robot, pose.jaw_b_in_robot);
    println!("opening width          {:.4} m", pose.width_m);
    println!("orientation (x y z w)  {:?}", pose.orientation_in_robot);
    println!("pre-grasp              {:?}", pose.pre_grasp_in_robot);
    Ok(())
}
