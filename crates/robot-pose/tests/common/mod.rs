//! Shared by the integration tests: the shared folder, the fixture, temp files.
#![allow(dead_code)]
use std::path::PathBuf;

use robot_pose::{CameraIntrinsics, Distortion};
use serde::Deserialize;

pub fn shared_dir() -> PathBuf {
    let dir = std::env::var("GRASP_SHARED")
        .map(PathBuf::from)
        .unwrap_or_else(|_| PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared")));
    assert!(
        dir.is_dir(),
        "shared folder {} is missing: set GRASP_SHARED to the folder with fixtures/",
        dir.display()
    );
    dir
}

#[derive(Debug, Deserialize)]
pub struct Case {
    pub u: f64,
    pub v: f64,
    pub theta: f64,
    pub width_px: f64,
    pub depth_m: f64,
    pub center_in_camera: [f64; 3],
    pub jaw_a_in_camera: [f64; 3],
    pub jaw_b_in_camera: [f64; 3],
    pub width_m: f64,
    pub center_in_robot: [f64; 3],
    pub closing_axis_in_robot: [f64; 3],
}

#[derive(Debug, Deserialize)]
pub struct Fixture {
    pub camera_info: serde_json::Value,
    pub robot_from_camera: [[f64; 4]; 4],
    pub cases: Vec<Case>,
}

pub fn fixture() -> Fixture {
    let path = shared_dir().join("fixtures/pose.json");
    let text =
        std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// The fixture's camera_info as the YAML a ROS calibration file would hold.
pub fn fixture_camera_yaml(f: &Fixture) -> String {
    serde_yaml_ng::to_string(&f.camera_info).expect("camera_info serialises to YAML")
}

/// A fresh folder under cargo's per-target temp dir.
pub fn temp_dir(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("robot-pose-tests").join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("create temp dir");
    dir
}

pub fn write(dir: &std::path::Path, name: &str, text: &str) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, text).expect("write temp file");
    path
}

/// Strong barrel distortion of a wide-angle lens, to stress the undistortion.
pub fn rational_camera() -> CameraIntrinsics {
    CameraIntrinsics::pinhole(600.0, 610.0, 322.0, 236.0, 640, 480).with_distortion(
        Distortion::RationalPolynomial {
            k1: 0.9,
            k2: -0.3,
            p1: 0.001,
            p2: -0.002,
            k3: 0.05,
            k4: 1.2,
            k5: 0.1,
            k6: 0.01,
        },
    )
}
