//! Property tests: projection inverts deprojection (with distortion), rigid transforms survive
//! their file forms, and poses do not depend on how a grasp is written.
mod common;

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion};
use proptest::prelude::*;
use robot_pose::{
    grasp_pose, isometry_from_matrix, CameraIntrinsics, DepthKind, Distortion, ImageGrasp, PoseConfig,
};

fn plumb_bob_camera() -> CameraIntrinsics {
    // The fixture's calibration.
    CameraIntrinsics::pinhole(
        733.8662185251926,
        1062.8477722444513,
        309.32478838158903,
        253.4594834141173,
        640,
        480,
    )
    .with_distortion(Distortion::PlumbBob {
        k1: -0.07526741919580582,
        k2: -0.007667355102742433,
        p1: 0.0006554051876408835,
        p2: -0.0001816017272616774,
        k3: 0.00099187375346119,
    })
}

fn cameras() -> [CameraIntrinsics; 3] {
    [
        plumb_bob_camera(),
        common::rational_camera(),
        CameraIntrinsics::pinhole(500.0, 500.0, 320.0, 240.0, 640, 480),
    ]
}

fn isometry() -> impl Strategy<Value = Isometry3<f64>> {
    (-2.0f64..2.0, -2.0f64..2.0, -2.0f64..2.0, -3.1f64..3.1, -1.5f64..1.5, -3.1f64..3.1).prop_map(
        |(x, y, z, r, p, yaw)| {
            Isometry3::from_parts(Translation3::new(x, y, z), UnitQuaternion::from_euler_angles(r, p, yaw))
        },
    )
}

proptest! {
    #[test]
    fn project_inverts_deproject(cam_i in 0usize..3, u in 0.0f64..640.0, v in 0.0f64..480.0, depth in 0.1f64..5.0) {
        let cam = cameras()[cam_i];
        let p = cam.deproject(u, v, depth);
        prop_assert!((p.z - depth).abs() < 1e-12);
        let (pu, pv) = cam.project(&p);
        prop_assert!((pu - u).abs() < 1e-6 && (pv - v).abs() < 1e-6, "cam {cam_i}: ({u}, {v}) -> ({pu}, {pv})");
        let r = cam.deproject_range(u, v, depth);
        prop_assert!((r.coords.norm() - depth).abs() < 1e-12);
        let (ru, rv) = cam.project(&r);
        prop_assert!((ru - u).abs() < 1e-6 && (rv - v).abs() < 1e-6);
    }

    #[test]
    fn deproject_inverts_project(cam_i in 0usize..3, x in -0.4f64..0.4, y in -0.3f64..0.3, z in 0.2f64..4.0) {
        let cam = cameras()[cam_i];
        let p = Point3::new(x * z, y * z, z);
        let (u, v) = cam.project(&p);
        let q = cam.deproject(u, v, z);
        prop_assert!((q - p).norm() < 1e-9, "cam {cam_i}: {p} -> ({u}, {v}) -> {q}");
    }

    #[test]
    fn matrix_form_round_trips(t in isometry()) {
        let back = isometry_from_matrix(&t.to_homogeneous(), "prop").unwrap();
        prop_assert!((back.to_homogeneous() - t.to_homogeneous()).abs().max() < 1e-12);
    }

    #[test]
    fn pose_is_the_same_for_theta_plus_pi(
        u in 50.0f64..590.0, v in 50.0f64..430.0, theta in -3.2f64..3.2, w in 5.0f64..80.0, d in 0.2f64..2.0,
        t in isometry(),
    ) {
        let cam = plumb_bob_camera();
        let cfg = PoseConfig::default();
        let a = grasp_pose(&ImageGrasp { u, v, theta, width_px: w, depth_m: Some(d) }, &cam, &t, &cfg).unwrap();
        let b = grasp_pose(&ImageGrasp { u, v, theta: theta + std::f64::consts::PI, width_px: w, depth_m: Some(d) }, &cam, &t, &cfg).unwrap();
        for k in 0..3 {
            prop_assert!((a.center_in_robot[k] - b.center_in_robot[k]).abs() < 1e-12);
            // The jaws swap and the closing axis flips; the approach stays.
            prop_assert!((a.jaw_a_in_robot[k] - b.jaw_b_in_robot[k]).abs() < 1e-9);
            prop_assert!((a.closing_axis_in_robot[k] + b.closing_axis_in_robot[k]).abs() < 1e-9);
            prop_assert!((a.approach_axis_in_robot[k] - b.approach_axis_in_robot[k]).abs() < 1e-12);
        }
        prop_assert!((a.width_m - b.width_m).abs() < 1e-9);
        // The jaws project back onto the pixels they came from.
        let jaw_a = Point3::from(a.jaw_a_in_camera);
        let (ju, jv) = cam.project(&jaw_a);
        prop_assert!((ju - (u - 0.5 * w * theta.cos())).abs() < 1e-6 && (jv - (v + 0.5 * w * theta.sin())).abs() < 1e-6);
    }

    #[test]
    fn range_depth_lands_at_that_distance(u in -0.5f64..639.5, v in -0.5f64..479.5, range in 0.2f64..2.0) {
        let cam = common::rational_camera();
        let cfg = PoseConfig { depth_kind: DepthKind::Range, ..PoseConfig::default() };
        let p = grasp_pose(&ImageGrasp { u, v, theta: 0.3, width_px: 20.0, depth_m: Some(range) }, &cam, &Isometry3::identity(), &cfg).unwrap();
        let c = nalgebra::Vector3::from(p.center_in_camera);
        prop_assert!((c.norm() - range).abs() < 1e-9);
        prop_assert!((p.jaw_a_in_camera[2] - c.z).abs() < 1e-12 && (p.depth_m - c.z).abs() < 1e-12);
    }
}
