//! robot_from_camera files: every accepted form, eye-in-hand, and rejected matrices.
mod common;

use approx::assert_abs_diff_eq;
use common::{temp_dir, write};
use nalgebra::{Isometry3, Matrix4, Point3, Translation3, UnitQuaternion, Vector3};
use robot_pose::{
    load_robot_from_camera, load_robot_from_camera_eye_in_hand, load_transform,
    robot_from_camera_eye_in_hand, robot_from_camera_from_str, PoseError,
};

fn sample() -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(0.4, -0.2, 0.9),
        UnitQuaternion::from_euler_angles(2.9, -0.3, 1.2),
    )
}

fn rows(m: &Matrix4<f64>) -> Vec<Vec<f64>> {
    (0..4).map(|i| (0..4).map(|j| m[(i, j)]).collect()).collect()
}

fn same(a: &Isometry3<f64>, b: &Isometry3<f64>) {
    assert_abs_diff_eq!(a.to_homogeneous(), b.to_homogeneous(), epsilon = 1e-9);
}

#[test]
fn matrix_and_quaternion_forms_agree() {
    let t = sample();
    let q = t.rotation;
    let tr = t.translation.vector;
    let docs = [
        (serde_json::json!({ "matrix": rows(&t.to_homogeneous()) }).to_string(), true),
        (serde_json::json!(rows(&t.to_homogeneous())).to_string(), true),
        (
            serde_json::json!({ "translation": [tr.x, tr.y, tr.z], "rotation_xyzw": [q.i, q.j, q.k, q.w] }).to_string(),
            true,
        ),
        (
            format!(
                "translation: {{x: {}, y: {}, z: {}}}\nrotation: {{x: {}, y: {}, z: {}, w: {}}}\n",
                tr.x, tr.y, tr.z, q.i, q.j, q.k, q.w
            ),
            false,
        ),
        (
            format!(
                "eye_on_hand: false\nrobot_base_frame: base_link\ntracking_base_frame: camera_link\n\
                 transformation:\n  qw: {}\n  qx: {}\n  qy: {}\n  qz: {}\n  x: {}\n  y: {}\n  z: {}\n",
                q.w, q.i, q.j, q.k, tr.x, tr.y, tr.z
            ),
            false,
        ),
        (
            format!(
                "parameters:\n  calibration_type: eye_on_base\ntransform:\n  translation: {{x: {}, y: {}, z: {}}}\n  \
                 rotation: {{x: {}, y: {}, z: {}, w: {}}}\n",
                tr.x, tr.y, tr.z, q.i, q.j, q.k, q.w
            ),
            false,
        ),
    ];
    for (doc, is_json) in docs {
        let got = robot_from_camera_from_str(&doc, "T", is_json).unwrap_or_else(|e| panic!("{doc}\n{e}"));
        same(&got, &t);
    }
}

#[test]
fn eye_in_hand_composes_in_one_file_or_two() {
    let robot_from_gripper = sample();
    let gripper_from_camera = Isometry3::from_parts(
        Translation3::new(0.03, 0.0, 0.05),
        UnitQuaternion::from_euler_angles(0.0, 0.0, 1.5),
    );
    let expected = robot_from_camera_eye_in_hand(&robot_from_gripper, &gripper_from_camera);
    // The composition maps a camera point into the gripper, then the gripper into the robot.
    let p = Point3::new(0.1, 0.2, 0.5);
    assert_abs_diff_eq!(expected * p, robot_from_gripper * (gripper_from_camera * p), epsilon = 1e-12);

    let dir = temp_dir("eye_in_hand");
    let doc = serde_json::json!({
        "robot_from_gripper": { "matrix": rows(&robot_from_gripper.to_homogeneous()) },
        "gripper_from_camera": { "matrix": rows(&gripper_from_camera.to_homogeneous()) },
    });
    same(&load_robot_from_camera(&write(&dir, "both.json", &doc.to_string())).unwrap(), &expected);

    let a = write(
        &dir,
        "robot_from_gripper.json",
        &serde_json::json!(rows(&robot_from_gripper.to_homogeneous())).to_string(),
    );
    // easy_handeye's eye-on-hand output holds gripper_from_camera.
    let q = gripper_from_camera.rotation;
    let t = gripper_from_camera.translation.vector;
    let b = write(
        &dir,
        "hand_eye.yaml",
        &format!(
            "eye_on_hand: true\ntransformation: {{x: {}, y: {}, z: {}, qx: {}, qy: {}, qz: {}, qw: {}}}\n",
            t.x, t.y, t.z, q.i, q.j, q.k, q.w
        ),
    );
    same(&load_robot_from_camera_eye_in_hand(&a, &b).unwrap(), &expected);
    same(&load_transform(&b).unwrap(), &gripper_from_camera);
    // Alone it is not robot_from_camera.
    let e = load_robot_from_camera(&b).unwrap_err();
    assert!(e.to_string().contains("eye-in-hand") && e.to_string().contains("hand_eye.yaml"), "{e}");
}

fn matrix_error(m: Matrix4<f64>) -> String {
    static COUNT: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    let n = COUNT.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let dir = temp_dir(&format!("bad_matrix_{n}"));
    let path = write(&dir, "T.json", &serde_json::json!({ "matrix": rows(&m) }).to_string());
    let e = load_robot_from_camera(&path).unwrap_err();
    assert!(matches!(e, PoseError::Transform { .. }), "{e:?}");
    let msg = e.to_string();
    assert!(msg.contains("T.json"), "error does not name the file: {msg}");
    msg
}

#[test]
fn non_rigid_matrices_are_rejected() {
    let good = sample().to_homogeneous();
    let mut scaled = good;
    scaled.fixed_view_mut::<3, 3>(0, 0).scale_mut(1.01);
    assert!(matrix_error(scaled).contains("not orthonormal"));

    let mut singular = good;
    singular.fixed_view_mut::<1, 3>(1, 0).fill(0.0);
    assert!(matrix_error(singular).contains("not orthonormal"));

    let mut sheared = good;
    sheared[(0, 1)] += 1e-5;
    assert!(matrix_error(sheared).contains("not orthonormal"));

    let mut reflected = good;
    reflected.fixed_view_mut::<3, 1>(0, 2).neg_mut();
    assert!(matrix_error(reflected).contains("reflection"));

    let mut last_row = good;
    last_row[(3, 0)] = 0.1;
    assert!(matrix_error(last_row).contains("last row"));

    let mut projective = good;
    projective[(3, 3)] = 2.0;
    assert!(matrix_error(projective).contains("last row"));

    // Rounding well below the tolerance is accepted and snapped to a rotation.
    let mut rounded = good;
    rounded[(0, 1)] += 1e-8;
    let dir = temp_dir("rounded_matrix");
    let t = load_robot_from_camera(&write(
        &dir,
        "T.json",
        &serde_json::json!({ "matrix": rows(&rounded) }).to_string(),
    ))
    .unwrap();
    let r = t.rotation.to_rotation_matrix().into_inner();
    assert_abs_diff_eq!(r.transpose() * r, nalgebra::Matrix3::identity(), epsilon = 1e-14);
}

#[test]
fn bad_documents_are_rejected_with_the_reason() {
    let cases: [(&str, bool, &str); 7] = [
        ("{\"matrix\": [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0]]}", true, "4 rows of 4"),
        ("{\"translation\": [1, 2], \"rotation_xyzw\": [0, 0, 0, 1]}", true, "array of 3 numbers"),
        ("{\"translation\": [1, 2, 3], \"rotation_xyzw\": [0, 0, 0, 2]}", true, "norm 2"),
        ("{\"translation\": [1, 2, 3], \"rotation_xyzw\": [0, 0, 0, 0]}", true, "norm 0"),
        ("{\"rotation\": 5}", true, "expected {\"matrix\": 4x4}"),
        ("transformation: {x: 1, y: 2, z: 3, qx: 0, qy: 0, qw: 1}", false, "transformation.qz"),
        (
            "{\"robot_from_gripper\": {\"matrix\": 3}, \"gripper_from_camera\": [] }",
            true,
            "robot_from_gripper.matrix",
        ),
    ];
    for (doc, is_json, want) in cases {
        let e = robot_from_camera_from_str(doc, "T.doc", is_json).unwrap_err();
        let msg = e.to_string();
        assert!(msg.contains(want) && msg.starts_with("T.doc: "), "want {want:?} in {msg:?}");
    }
}

#[test]
fn malformed_json_and_yaml_give_lines() {
    let e =
        robot_from_camera_from_str("{\n  \"matrix\": [[1, 0, 0, 0],\n  oops\n}", "T.json", true).unwrap_err();
    assert!(matches!(e, PoseError::Parse { line: Some(3), .. }), "{e:?}");
    let e = robot_from_camera_from_str("translation: [1, 2, 3]\nrotation_xyzw: [0, 0\n", "T.yaml", false)
        .unwrap_err();
    assert!(matches!(e, PoseError::Parse { line: Some(_), .. }), "{e:?}");
    assert!(e.to_string().starts_with("T.yaml: "));
}

#[test]
fn the_transform_maps_camera_points_to_robot_points() {
    // A camera 1 m above the table looking straight down: camera z is robot -z.
    let doc = "matrix:\n- [1, 0, 0, 0.5]\n- [0, -1, 0, 0]\n- [0, 0, -1, 1.0]\n- [0, 0, 0, 1]\n";
    let t = robot_from_camera_from_str(doc, "T.yaml", false).unwrap();
    assert_abs_diff_eq!(t * Point3::new(0.0, 0.0, 1.0), Point3::new(0.5, 0.0, 0.0), epsilon = 1e-12);
    assert_abs_diff_eq!(t.rotation * Vector3::y(), -Vector3::y(), epsilon = 1e-12);
}
