//! The fixture of OpenCV `undistortPoints` + numpy (`shared/fixtures/pose.json`). The reference
//! values were made by `../shared/fixtures/make_pose_fixtures.py`.
mod common;

use approx::assert_abs_diff_eq;
use common::{fixture, fixture_camera_yaml, temp_dir, write};
use nalgebra::{Matrix3, Matrix4, Vector3};
use robot_pose::{
    grasp_pose, isometry_from_matrix, load_robot_from_camera, CameraIntrinsics, Distortion, GripperPose,
    ImageGrasp, PoseConfig,
};

const TOL_M: f64 = 1e-6;

fn assert_vec(name: &str, i: usize, got: [f64; 3], want: [f64; 3]) {
    for k in 0..3 {
        assert!((got[k] - want[k]).abs() < TOL_M, "case {i} {name}: got {got:?}, want {want:?}");
    }
}

fn fixture_setup() -> (common::Fixture, CameraIntrinsics, nalgebra::Isometry3<f64>) {
    let f = fixture();
    let cam =
        CameraIntrinsics::from_camera_info_str(&fixture_camera_yaml(&f), "fixture camera_info").unwrap();
    let m = Matrix4::from_fn(|i, j| f.robot_from_camera[i][j]);
    let robot_from_camera = isometry_from_matrix(&m, "fixture robot_from_camera").unwrap();
    (f, cam, robot_from_camera)
}

#[test]
fn camera_info_of_the_fixture_is_read() {
    let (f, cam, _) = fixture_setup();
    let k = f.camera_info["camera_matrix"]["data"].as_array().unwrap();
    assert_eq!(cam.fx, k[0].as_f64().unwrap());
    assert_eq!(cam.cy, k[5].as_f64().unwrap());
    assert_eq!((cam.width_px, cam.height_px), (640, 480));
    assert!(matches!(cam.distortion, Distortion::PlumbBob { k1, .. } if k1 < 0.0));
}

#[test]
fn every_fixture_case_matches_within_a_micrometre() {
    let (f, cam, robot_from_camera) = fixture_setup();
    assert!(f.cases.len() >= 10, "fixture has only {} cases", f.cases.len());
    let cfg = PoseConfig::default();
    let mut worst = 0.0f64;
    for (i, c) in f.cases.iter().enumerate() {
        let g = ImageGrasp { u: c.u, v: c.v, theta: c.theta, width_px: c.width_px, depth_m: Some(c.depth_m) };
        let p = grasp_pose(&g, &cam, &robot_from_camera, &cfg).unwrap();
        assert_vec("center_in_camera", i, p.center_in_camera, c.center_in_camera);
        assert_vec("jaw_a_in_camera", i, p.jaw_a_in_camera, c.jaw_a_in_camera);
        assert_vec("jaw_b_in_camera", i, p.jaw_b_in_camera, c.jaw_b_in_camera);
        assert_vec("center_in_robot", i, p.center_in_robot, c.center_in_robot);
        assert_vec("closing_axis_in_robot", i, p.closing_axis_in_robot, c.closing_axis_in_robot);
        assert!(
            (p.width_m - c.width_m).abs() < TOL_M,
            "case {i} width_m: got {}, want {}",
            p.width_m,
            c.width_m
        );
        for k in 0..3 {
            worst = worst.max((p.jaw_a_in_camera[k] - c.jaw_a_in_camera[k]).abs());
            worst = worst.max((p.jaw_b_in_camera[k] - c.jaw_b_in_camera[k]).abs());
        }
        check_orientation(i, &p, &robot_from_camera, cfg.pre_grasp_distance_m);
    }
    eprintln!("worst jaw deviation from the fixture: {worst:.3e} m");
}

/// The fixture fixes the depth semantics: z along the optical axis (not the ray length).
#[test]
fn fixture_depth_is_z_depth() {
    let (f, cam, _) = fixture_setup();
    for c in &f.cases {
        assert_eq!(c.center_in_camera[2], c.depth_m);
        let p = cam.deproject(c.u, c.v, c.depth_m);
        let range = p.coords.norm();
        if (range - c.depth_m).abs() > 1e-4 {
            return; // one off-axis case is enough to tell z-depth from range apart
        }
    }
    panic!("no fixture case is far enough off-axis to tell z-depth from range");
}

#[test]
fn fixture_transform_loads_from_json_and_yaml_files() {
    let (f, _, from_matrix) = fixture_setup();
    let dir = temp_dir("fixture_transform");
    let json = serde_json::json!({ "matrix": f.robot_from_camera }).to_string();
    let a = load_robot_from_camera(&write(&dir, "T.json", &json)).unwrap();
    let yaml = serde_yaml_ng::to_string(&serde_json::json!({ "matrix": f.robot_from_camera })).unwrap();
    let b = load_robot_from_camera(&write(&dir, "T.yaml", &yaml)).unwrap();
    for t in [a, b] {
        assert_abs_diff_eq!(t.to_homogeneous(), from_matrix.to_homogeneous(), epsilon = 1e-12);
    }
    let m = Matrix4::from_fn(|i, j| f.robot_from_camera[i][j]);
    assert_abs_diff_eq!(from_matrix.to_homogeneous(), m, epsilon = 1e-12);
    let cam_path = write(&dir, "camera_info.yaml", &fixture_camera_yaml(&f));
    let cam = CameraIntrinsics::from_camera_info_yaml(&cam_path).unwrap();
    assert_eq!(cam.width_px, 640);
}

fn check_orientation(i: usize, p: &GripperPose, robot_from_camera: &nalgebra::Isometry3<f64>, pre_m: f64) {
    let r = Matrix3::from_fn(|a, b| p.rotation_in_robot[a][b]);
    assert_abs_diff_eq!(r.transpose() * r, Matrix3::identity(), epsilon = 1e-12);
    assert_abs_diff_eq!(r.determinant(), 1.0, epsilon = 1e-12);
    let (x, y, z) = (r.column(0).into_owned(), r.column(1).into_owned(), r.column(2).into_owned());
    // z: along the ray from the camera's centre through the grasp centre.
    let camera_origin_in_robot = robot_from_camera.translation.vector;
    let ray = (Vector3::from(p.center_in_robot) - camera_origin_in_robot).normalize();
    assert_abs_diff_eq!(z, ray, epsilon = 1e-9);
    // x: the closing axis made perpendicular to z, still pointing from jaw a to jaw b.
    let closing = Vector3::from(p.closing_axis_in_robot);
    assert!(closing.dot(&x) > 0.9, "case {i}: x is far from the closing axis");
    assert_abs_diff_eq!(x, (closing - z * closing.dot(&z)).normalize(), epsilon = 1e-9);
    assert_abs_diff_eq!(y, z.cross(&x), epsilon = 1e-12);
    let [qx, qy, qz, qw] = p.orientation_in_robot;
    let q = nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(qw, qx, qy, qz));
    assert!(qw >= 0.0);
    assert_abs_diff_eq!(q.to_rotation_matrix().into_inner(), r, epsilon = 1e-12);
    let pre = Vector3::from(p.pre_grasp_in_robot);
    assert_abs_diff_eq!(pre, Vector3::from(p.center_in_robot) - z * pre_m, epsilon = 1e-12);
    let h = p.robot_from_grasp_isometry().to_homogeneous();
    for a in 0..4 {
        for b in 0..4 {
            assert_abs_diff_eq!(h[(a, b)], p.robot_from_grasp[a][b], epsilon = 1e-12);
        }
    }
}
