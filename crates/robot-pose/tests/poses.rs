//! `poses_for_grasps`: what `grasp predict` calls for a list of detected grasps.
mod common;

use nalgebra::{Isometry3, Translation3, UnitQuaternion};
use robot_pose::{
    grasp_pose, poses_for_grasps, try_poses_for_grasps, CameraIntrinsics, DepthImage, ImageGrasp, PoseConfig,
    PoseError,
};

fn setup() -> (CameraIntrinsics, Isometry3<f64>, DepthImage) {
    let cam = CameraIntrinsics::pinhole(600.0, 600.0, 32.0, 24.0, 64, 48);
    let t = Isometry3::from_parts(
        Translation3::new(0.5, 0.0, 0.8),
        UnitQuaternion::from_euler_angles(3.0, 0.0, 0.2),
    );
    let mut depth = vec![0.75f32; 64 * 48];
    // A hole around (50, 10).
    for row in 5..16 {
        for col in 45..56 {
            depth[row * 64 + col] = 0.0;
        }
    }
    (cam, t, DepthImage::from_metres(64, 48, depth).unwrap())
}

#[test]
fn depth_comes_from_the_grasp_or_the_image() {
    let (cam, t, depth) = setup();
    let cfg = PoseConfig::default();
    let grasps = [
        ImageGrasp { u: 20.0, v: 20.0, theta: 0.4, width_px: 10.0, depth_m: None },
        ImageGrasp { u: 30.0, v: 25.0, theta: -0.4, width_px: 12.0, depth_m: Some(0.6) },
    ];
    let poses = poses_for_grasps(&grasps, Some(&depth), &cam, &t, &cfg).unwrap();
    assert_eq!(poses.len(), 2);
    assert!((poses[0].center_in_camera[2] - 0.75).abs() < 1e-6);
    assert_eq!(poses[1].center_in_camera[2], 0.6);
    let direct = grasp_pose(&grasps[1], &cam, &t, &cfg).unwrap();
    assert_eq!(poses[1], direct);
    // Width scales with depth for a pinhole: 10 px at 0.75 m with f = 600 px.
    assert!((poses[0].width_m - 10.0 * 0.75 / 600.0).abs() < 1e-6);
}

#[test]
fn a_hole_fails_that_grasp_only() {
    let (cam, t, depth) = setup();
    let cfg = PoseConfig::default();
    let grasps = [
        ImageGrasp { u: 20.0, v: 20.0, theta: 0.0, width_px: 10.0, depth_m: None },
        ImageGrasp { u: 50.0, v: 10.0, theta: 0.0, width_px: 10.0, depth_m: None },
    ];
    let results = try_poses_for_grasps(&grasps, Some(&depth), &cam, &t, &cfg).unwrap();
    assert!(results[0].is_ok());
    let e = results[1].as_ref().unwrap_err();
    assert!(matches!(e, PoseError::Grasp { index: 1, .. }), "{e:?}");
    assert!(e.to_string().contains("no valid depth"), "{e}");
    let e = poses_for_grasps(&grasps, Some(&depth), &cam, &t, &cfg).unwrap_err();
    assert!(e.to_string().starts_with("grasp 1: "), "{e}");
}

#[test]
fn missing_depth_and_size_mismatch_are_errors() {
    let (cam, t, _) = setup();
    let cfg = PoseConfig::default();
    let g = ImageGrasp { u: 20.0, v: 20.0, theta: 0.0, width_px: 10.0, depth_m: None };
    let e = poses_for_grasps(&[g], None, &cam, &t, &cfg).unwrap_err();
    assert!(e.to_string().contains("no depth_m"), "{e}");
    let small = DepthImage::from_metres(32, 24, vec![0.5; 32 * 24]).unwrap();
    let e = poses_for_grasps(&[g], Some(&small), &cam, &t, &cfg).unwrap_err();
    assert!(e.to_string().contains("32x24") && e.to_string().contains("64x48"), "{e}");
}

#[test]
fn invalid_grasps_are_errors() {
    let (cam, t, _) = setup();
    let cfg = PoseConfig::default();
    let ok = ImageGrasp { u: 20.0, v: 20.0, theta: 0.0, width_px: 10.0, depth_m: Some(0.5) };
    for bad in [
        ImageGrasp { width_px: 0.0, ..ok },
        ImageGrasp { width_px: -3.0, ..ok },
        ImageGrasp { depth_m: Some(0.0), ..ok },
        ImageGrasp { depth_m: Some(f64::NAN), ..ok },
        ImageGrasp { u: f64::INFINITY, ..ok },
        ImageGrasp { depth_m: None, ..ok },
    ] {
        assert!(matches!(grasp_pose(&bad, &cam, &t, &cfg), Err(PoseError::InvalidGrasp(_))), "{bad:?}");
    }
}

#[test]
fn image_grasp_json_keys() {
    let g: Vec<ImageGrasp> =
        serde_json::from_str(r#"[{"u": 1, "v": 2, "theta": 0.5, "width_px": 30, "depth_m": 0.4}, {"u": 1, "v": 2, "theta": 0, "width_px": 3}]"#)
            .unwrap();
    assert_eq!(g[0].depth_m, Some(0.4));
    assert_eq!(g[1].depth_m, None);
    let (cam, t, _) = setup();
    let pose = grasp_pose(&g[0], &cam, &t, &PoseConfig::default()).unwrap();
    let v = serde_json::to_value(pose).unwrap();
    for key in [
        "center_in_camera",
        "center_in_robot",
        "jaw_a_in_camera",
        "jaw_b_in_camera",
        "jaw_a_in_robot",
        "jaw_b_in_robot",
        "width_m",
        "closing_axis_in_robot",
        "orientation_in_robot",
        "rotation_in_robot",
        "pre_grasp_in_robot",
    ] {
        assert!(v.get(key).is_some(), "missing key {key}");
    }
    assert_eq!(v["orientation_in_robot"].as_array().unwrap().len(), 4);
    let rect = grasp_core::GraspRect::new(5.0, 6.0, 0.2, 40.0, 20.0);
    let from_rect = ImageGrasp::from_rect(&rect);
    assert_eq!((from_rect.u, from_rect.v, from_rect.theta, from_rect.width_px), (5.0, 6.0, rect.theta, 40.0));
}

/// Issue 14, case 8: `u = 1e9` gave a robot x of 1,333,333 m; a depth outside the camera's
/// range (when set) is refused too, each error naming the grasp's index.
#[test]
fn grasps_outside_the_image_or_the_depth_range_are_errors_naming_the_grasp() {
    let (cam, t, _) = setup();
    let mut cfg = PoseConfig::default();
    let ok = ImageGrasp { u: 20.0, v: 20.0, theta: 0.0, width_px: 10.0, depth_m: Some(0.7) };
    for (u, v) in [(1e9, 20.0), (20.0, -3.0), (64.0, 20.0), (20.0, 47.6)] {
        let grasps = [ok, ImageGrasp { u, v, ..ok }];
        let e = poses_for_grasps(&grasps, None, &cam, &t, &cfg).unwrap_err();
        assert!(e.to_string().starts_with("grasp 1: "), "{e}");
        let PoseError::Grasp { source, .. } = &e else { panic!("{e:?}") };
        assert!(matches!(**source, PoseError::OutsideImage { .. }), "{e:?}");
    }
    // The last pixel centre is inside.
    assert!(grasp_pose(&ImageGrasp { u: 63.0, v: 47.0, ..ok }, &cam, &t, &cfg).is_ok());
    cfg.depth_range_m = Some([0.2, 0.65]);
    let e = poses_for_grasps(&[ok], None, &cam, &t, &cfg).unwrap_err().to_string();
    assert!(e.starts_with("grasp 0: ") && e.contains("outside the camera's range"), "{e}");
    assert!(grasp_pose(&ImageGrasp { depth_m: Some(0.6), ..ok }, &cam, &t, &cfg).is_ok());
}

/// Issue 14, case 9: `--pre-grasp-distance-m nan` gave a pre-grasp of [null, null, null].
#[test]
fn a_non_finite_or_negative_pre_grasp_distance_is_an_error() {
    let (cam, t, _) = setup();
    let g = ImageGrasp { u: 20.0, v: 20.0, theta: 0.0, width_px: 10.0, depth_m: Some(0.7) };
    for d in [f64::NAN, f64::INFINITY, -0.1] {
        let cfg = PoseConfig { pre_grasp_distance_m: d, ..PoseConfig::default() };
        let e = grasp_pose(&g, &cam, &t, &cfg).unwrap_err().to_string();
        assert!(e.contains("pre-grasp distance"), "{e}");
    }
}
