//! ROS camera_info files: the formats users have, and the errors they get for broken ones.
mod common;

use robot_pose::{CameraIntrinsics, Distortion, PoseError};

const CALIBRATION_FILE: &str = "\
image_width: 640
image_height: 480
camera_name: realsense_color
camera_matrix:
  rows: 3
  cols: 3
  data: [615.1, 0, 321.5, 0, 615.9, 240.25, 0, 0, 1]
distortion_model: plumb_bob
distortion_coefficients:
  rows: 1
  cols: 5
  data: [0.1, -0.2, 0.001, 0.002, 0.03]
rectification_matrix:
  rows: 3
  cols: 3
  data: [1, 0, 0, 0, 1, 0, 0, 0, 1]
projection_matrix:
  rows: 3
  cols: 4
  data: [615.1, 0, 321.5, 0, 0, 615.9, 240.25, 0, 0, 0, 1, 0]
";

/// `rostopic echo -n 1 /camera/color/camera_info` output, header and trailing `---` included.
const ROS1_ECHO: &str = "\
header:
  seq: 42
  stamp:
    secs: 1700000000
    nsecs: 5
  frame_id: \"camera_color_optical_frame\"
height: 720
width: 1280
distortion_model: \"rational_polynomial\"
D: [0.5, -0.1, 0.0002, -0.0003, 0.01, 0.8, -0.05, 0.02]
K: [910.0, 0.0, 640.5, 0.0, 908.0, 360.5, 0.0, 0.0, 1.0]
R: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
P: [910.0, 0.0, 640.5, 0.0, 0.0, 908.0, 360.5, 0.0, 0.0, 0.0, 1.0, 0.0]
binning_x: 0
binning_y: 0
roi:
  x_offset: 0
  y_offset: 0
  height: 0
  width: 0
  do_rectify: False
---
";

/// `ros2 topic echo --once` prints lower-case field names; realsense-ros often sends zeros.
const ROS2_ECHO: &str = "\
header:
  stamp:
    sec: 1
    nanosec: 2
  frame_id: camera_color_optical_frame
height: 480
width: 848
distortion_model: plumb_bob
d:
- 0.0
- 0.0
- 0.0
- 0.0
- 0.0
k:
- 421.0
- 0.0
- 424.0
- 0.0
- 420.5
- 240.0
- 0.0
- 0.0
- 1.0
---
";

#[test]
fn calibration_file_format() {
    let cam = CameraIntrinsics::from_camera_info_str(CALIBRATION_FILE, "cal.yaml").unwrap();
    assert_eq!((cam.fx, cam.fy, cam.cx, cam.cy), (615.1, 615.9, 321.5, 240.25));
    assert_eq!((cam.width_px, cam.height_px), (640, 480));
    assert_eq!(cam.distortion, Distortion::PlumbBob { k1: 0.1, k2: -0.2, p1: 0.001, p2: 0.002, k3: 0.03 });
}

#[test]
fn ros1_message_echo_with_rational_polynomial() {
    let cam = CameraIntrinsics::from_camera_info_str(ROS1_ECHO, "echo.yaml").unwrap();
    assert_eq!((cam.fx, cam.fy, cam.cx, cam.cy), (910.0, 908.0, 640.5, 360.5));
    assert_eq!((cam.width_px, cam.height_px), (1280, 720));
    match cam.distortion {
        Distortion::RationalPolynomial { k1, k4, k6, p2, .. } => {
            assert_eq!((k1, k4, k6, p2), (0.5, 0.8, 0.02, -0.0003))
        }
        d => panic!("expected rational_polynomial, got {d:?}"),
    }
}

#[test]
fn ros2_message_echo_lower_case() {
    let cam = CameraIntrinsics::from_camera_info_str(ROS2_ECHO, "echo2.yaml").unwrap();
    assert_eq!((cam.fx, cam.cx, cam.width_px, cam.height_px), (421.0, 424.0, 848, 480));
    // Zero coefficients: undistortion is the identity.
    let (x, y) = cam.undistort_pixel(700.0, 30.0);
    assert_eq!((x, y), ((700.0 - 424.0) / 421.0, (30.0 - 240.0) / 420.5));
}

#[test]
fn from_file_and_missing_file() {
    let dir = common::temp_dir("camera_info_file");
    let path = common::write(&dir, "cam.yaml", CALIBRATION_FILE);
    assert_eq!(CameraIntrinsics::from_camera_info_yaml(&path).unwrap().fx, 615.1);
    let missing = dir.join("nope.yaml");
    let e = CameraIntrinsics::from_camera_info_yaml(&missing).unwrap_err();
    assert!(matches!(e, PoseError::Io { .. }));
    assert!(e.to_string().contains("nope.yaml"), "{e}");
}

#[test]
fn malformed_yaml_reports_file_and_line() {
    let broken = CALIBRATION_FILE.replace("  cols: 3\n  data: [615.1", "  cols: 3\n  data: [615.1, [");
    let e = CameraIntrinsics::from_camera_info_str(&broken, "cam.yaml").unwrap_err();
    let PoseError::Parse { ref origin, line, .. } = e else { panic!("expected a parse error, got {e:?}") };
    assert_eq!(origin, "cam.yaml");
    let line = line.expect("the YAML parser gives a line");
    assert!((7..=11).contains(&line), "line {line}: {e}");
    assert!(e.to_string().starts_with("cam.yaml: "), "{e}");

    let wrong_type = CALIBRATION_FILE.replace("image_width: 640", "image_width: wide");
    let e = CameraIntrinsics::from_camera_info_str(&wrong_type, "cam.yaml").unwrap_err();
    assert!(matches!(e, PoseError::Parse { line: Some(1), .. }), "{e:?}");
    assert!(e.to_string().contains("image_width"), "{e}");
}

#[test]
fn wrong_values_are_named() {
    let cases = [
        (CALIBRATION_FILE.replace("camera_matrix:", "camera_matrx:"), "missing the camera matrix"),
        (
            CALIBRATION_FILE.replace("615.9, 240.25, 0, 0, 1]", "615.9, 240.25, 0, 0]"),
            "camera_matrix (line 4)",
        ),
        (CALIBRATION_FILE.replace("[615.1, 0, 321.5,", "[0, 0, 321.5,"), "focal lengths must be positive"),
        (CALIBRATION_FILE.replace("[615.1, 0, 321.5,", "[615.1, 2, 321.5,"), "skew"),
        (
            CALIBRATION_FILE.replace("0.002, 0.03]", "0.002]"),
            "distortion_coefficients (line 9): expected a 1x5",
        ),
        (
            CALIBRATION_FILE.replace("0.002, 0.03]", "0.002]").replace("cols: 5", "cols: 4"),
            "plumb_bob needs 5 coefficients",
        ),
        (CALIBRATION_FILE.replace("model: plumb_bob", "model: equidistant"), "unsupported distortion_model"),
        (CALIBRATION_FILE.replace("image_width: 640", "image_width: 0"), "image size"),
        (String::new(), "empty"),
    ];
    for (text, want) in cases {
        let e = CameraIntrinsics::from_camera_info_str(&text, "cam.yaml").unwrap_err();
        let msg = e.to_string();
        assert!(msg.contains(want) && msg.contains("cam.yaml"), "want {want:?} in {msg:?}");
    }
}
