//! Rigid transforms from hand-eye calibration files, validated. `a_from_b` maps points in frame
//! `b` to frame `a`: `p_in_robot = robot_from_camera * p_in_camera`.
use std::path::Path;

use nalgebra::{Isometry3, Matrix3, Matrix4, Quaternion, Rotation3, Translation3, UnitQuaternion};
use serde_json::Value;

use crate::PoseError;

/// Largest `|R^T R - I|` entry accepted for a rotation matrix (and `|q| - 1` for a quaternion).
pub const ORTHONORMAL_TOLERANCE: f64 = 1e-6;
/// Largest deviation from `0 0 0 1` accepted in a matrix's last row (printing round-off).
pub const LAST_ROW_TOLERANCE: f64 = 1e-9;

/// `robot_from_camera` for a camera on the arm: the calibrated `gripper_from_camera` (hand-eye)
/// composed with the arm's `robot_from_gripper` at the moment the image was taken.
pub fn robot_from_camera_eye_in_hand(
    robot_from_gripper: &Isometry3<f64>,
    gripper_from_camera: &Isometry3<f64>,
) -> Isometry3<f64> {
    robot_from_gripper * gripper_from_camera
}

/// Reads `robot_from_camera` from a JSON (`.json`) or YAML file. Accepted documents:
/// - `{"matrix": [[r00, r01, r02, tx], [..], [..], [0, 0, 0, 1]]}` (or the bare 4x4 array);
/// - `{"translation": [x, y, z], "rotation_xyzw": [x, y, z, w]}`;
/// - geometry_msgs/Transform: `{"translation": {x, y, z}, "rotation": {x, y, z, w}}`, also under
///   `transform` (easy_handeye2 `.calib` files);
/// - easy_handeye (ROS 1) output: `transformation: {x, y, z, qx, qy, qz, qw}`;
/// - eye-in-hand: `{"robot_from_gripper": T, "gripper_from_camera": T}`, each T any form above.
///
/// An eye-in-hand calibration alone (easy_handeye `eye_on_hand: true`, easy_handeye2
/// `calibration_type: eye_in_hand`) is an error: it holds `gripper_from_camera` only.
pub fn load_robot_from_camera(path: &Path) -> Result<Isometry3<f64>, PoseError> {
    let (value, origin) = read_document(path)?;
    robot_from_camera_from_value(&value, &origin)
}

/// `robot_from_camera` from two files, for a camera on the arm (see
/// [`robot_from_camera_eye_in_hand`]); each file holds one transform in any form that
/// [`load_robot_from_camera`] accepts.
pub fn load_robot_from_camera_eye_in_hand(
    robot_from_gripper: &Path,
    gripper_from_camera: &Path,
) -> Result<Isometry3<f64>, PoseError> {
    let a = load_transform(robot_from_gripper)?;
    let b = load_transform(gripper_from_camera)?;
    Ok(robot_from_camera_eye_in_hand(&a, &b))
}

/// One transform from a file, whatever frames it names (no eye-in-hand check).
pub fn load_transform(path: &Path) -> Result<Isometry3<f64>, PoseError> {
    let (value, origin) = read_document(path)?;
    transform_from_value(&value, &origin, "")
}

/// Like [`load_robot_from_camera`], from text; `is_json` picks the parser (YAML otherwise).
pub fn robot_from_camera_from_str(s: &str, origin: &str, is_json: bool) -> Result<Isometry3<f64>, PoseError> {
    robot_from_camera_from_value(&parse_document(s, origin, is_json)?, origin)
}

/// A validated rigid transform from a homogeneous 4x4 matrix: the rotation block must be
/// orthonormal within [`ORTHONORMAL_TOLERANCE`] with determinant +1 and the last row `0 0 0 1`.
/// The rotation is snapped to the nearest rotation matrix.
pub fn isometry_from_matrix(m: &Matrix4<f64>, origin: &str) -> Result<Isometry3<f64>, PoseError> {
    let err = |message: String| PoseError::Transform { origin: origin.to_string(), message };
    if m.iter().any(|v| !v.is_finite()) {
        return Err(err("matrix contains a non-finite number".into()));
    }
    let last = [m[(3, 0)], m[(3, 1)], m[(3, 2)], m[(3, 3)]];
    if last.iter().zip([0.0, 0.0, 0.0, 1.0]).any(|(a, b)| (a - b).abs() > LAST_ROW_TOLERANCE) {
        return Err(err(format!("the matrix's last row must be [0, 0, 0, 1], found {last:?}")));
    }
    let r: Matrix3<f64> = m.fixed_view::<3, 3>(0, 0).into_owned();
    let deviation = (r.transpose() * r - Matrix3::identity()).abs().max();
    let det = r.determinant();
    if deviation > ORTHONORMAL_TOLERANCE {
        return Err(err(format!(
            "the rotation block is not orthonormal: max |R^T R - I| = {deviation:.3e} (tolerance \
             {ORTHONORMAL_TOLERANCE:e}), determinant {det:.6}; expected a rigid transform (no scale, shear \
             or singular rows)"
        )));
    }
    if det < 0.0 {
        return Err(err(format!(
            "the rotation block has determinant {det:.6}: a reflection, not a rotation"
        )));
    }
    let svd = r.svd(true, true);
    let (Some(u), Some(v_t)) = (svd.u, svd.v_t) else {
        return Err(err("could not decompose the rotation block".into()));
    };
    let rotation = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(u * v_t));
    Ok(Isometry3::from_parts(Translation3::new(m[(0, 3)], m[(1, 3)], m[(2, 3)]), rotation))
}

/// A validated rigid transform from a translation and a quaternion `[x, y, z, w]` whose norm
/// is 1 within [`ORTHONORMAL_TOLERANCE`].
pub fn isometry_from_translation_quaternion(
    translation: [f64; 3],
    rotation_xyzw: [f64; 4],
    origin: &str,
) -> Result<Isometry3<f64>, PoseError> {
    let err = |message: String| PoseError::Transform { origin: origin.to_string(), message };
    if translation.iter().chain(&rotation_xyzw).any(|v| !v.is_finite()) {
        return Err(err("translation or rotation contains a non-finite number".into()));
    }
    let [x, y, z, w] = rotation_xyzw;
    let q = Quaternion::new(w, x, y, z);
    if (q.norm() - 1.0).abs() > ORTHONORMAL_TOLERANCE {
        return Err(err(format!(
            "rotation quaternion [x, y, z, w] = {rotation_xyzw:?} has norm {:.9}, expected 1 (within \
             {ORTHONORMAL_TOLERANCE:e})",
            q.norm()
        )));
    }
    let [tx, ty, tz] = translation;
    Ok(Isometry3::from_parts(Translation3::new(tx, ty, tz), UnitQuaternion::from_quaternion(q)))
}

fn read_document(path: &Path) -> Result<(Value, String), PoseError> {
    let text = std::fs::read_to_string(path).map_err(|e| PoseError::io(path, e))?;
    let origin = path.display().to_string();
    let is_json = path.extension().is_some_and(|e| e.eq_ignore_ascii_case("json"));
    Ok((parse_document(&text, &origin, is_json)?, origin))
}

fn parse_document(s: &str, origin: &str, is_json: bool) -> Result<Value, PoseError> {
    if is_json {
        serde_json::from_str(s).map_err(|e| PoseError::from_json(origin, "transform", &e))
    } else {
        serde_yaml_ng::from_str(s).map_err(|e| PoseError::from_yaml(origin, "transform", &e))
    }
}

fn robot_from_camera_from_value(v: &Value, origin: &str) -> Result<Isometry3<f64>, PoseError> {
    if let (Some(a), Some(b)) = (v.get("robot_from_gripper"), v.get("gripper_from_camera")) {
        let robot_from_gripper = transform_from_value(a, origin, "robot_from_gripper.")?;
        let gripper_from_camera = transform_from_value(b, origin, "gripper_from_camera.")?;
        return Ok(robot_from_camera_eye_in_hand(&robot_from_gripper, &gripper_from_camera));
    }
    if let Some(inner) = v.get("robot_from_camera") {
        return transform_from_value(inner, origin, "robot_from_camera.");
    }
    let eye_on_hand = v.get("eye_on_hand").and_then(Value::as_bool) == Some(true)
        || v.pointer("/parameters/calibration_type").and_then(Value::as_str) == Some("eye_in_hand");
    if eye_on_hand {
        return Err(PoseError::Transform {
            origin: origin.to_string(),
            message:
                "this is an eye-in-hand calibration (gripper_from_camera); robot_from_camera also needs \
                      the arm's pose when the image was taken: give {\"robot_from_gripper\": .., \
                      \"gripper_from_camera\": ..} or the two files separately"
                    .into(),
        });
    }
    transform_from_value(v, origin, "")
}

/// `at` is the key path so far (for messages), ending in '.' when not empty.
fn transform_from_value(v: &Value, origin: &str, at: &str) -> Result<Isometry3<f64>, PoseError> {
    let err = |message: String| PoseError::Transform { origin: origin.to_string(), message };
    if v.is_array() {
        return isometry_from_matrix(&matrix4(v, origin, &format!("{at}(4x4 array)"))?, origin);
    }
    if let Some(m) = v.get("matrix") {
        return isometry_from_matrix(&matrix4(m, origin, &format!("{at}matrix"))?, origin);
    }
    if let Some(t) = v.get("transformation") {
        let key = |k: &str| number(t.get(k), origin, &format!("{at}transformation.{k}"));
        let translation = [key("x")?, key("y")?, key("z")?];
        let rotation = [key("qx")?, key("qy")?, key("qz")?, key("qw")?];
        return isometry_from_translation_quaternion(translation, rotation, origin);
    }
    if let Some(t) = v.get("transform") {
        return transform_from_value(t, origin, &format!("{at}transform."));
    }
    match (v.get("translation"), v.get("rotation_xyzw"), v.get("rotation")) {
        (Some(t), Some(r), _) => {
            let translation = numbers::<3>(t, origin, &format!("{at}translation"))?;
            let rotation = numbers::<4>(r, origin, &format!("{at}rotation_xyzw"))?;
            isometry_from_translation_quaternion(translation, rotation, origin)
        }
        (Some(t), None, Some(r)) => {
            let translation = xyz(t, origin, &format!("{at}translation"), &["x", "y", "z"])?;
            let rotation = xyz(r, origin, &format!("{at}rotation"), &["x", "y", "z", "w"])?;
            isometry_from_translation_quaternion(
                [translation[0], translation[1], translation[2]],
                [rotation[0], rotation[1], rotation[2], rotation[3]],
                origin,
            )
        }
        _ => {
            let place = if at.is_empty() { String::new() } else { format!("{}: ", at.trim_end_matches('.')) };
            Err(err(format!(
                "{place}expected {{\"matrix\": 4x4}}, {{\"translation\": [x, y, z], \"rotation_xyzw\": [x, y, z, \
                 w]}}, {{\"translation\": {{x, y, z}}, \"rotation\": {{x, y, z, w}}}}, an easy_handeye \
                 `transformation`, or {{\"robot_from_gripper\": .., \"gripper_from_camera\": ..}}"
            )))
        }
    }
}

fn number(v: Option<&Value>, origin: &str, at: &str) -> Result<f64, PoseError> {
    v.and_then(Value::as_f64).ok_or_else(|| PoseError::Transform {
        origin: origin.to_string(),
        message: format!("{at}: expected a number, found {}", v.map_or("nothing".into(), Value::to_string)),
    })
}

fn numbers<const N: usize>(v: &Value, origin: &str, at: &str) -> Result<[f64; N], PoseError> {
    let bad = || PoseError::Transform {
        origin: origin.to_string(),
        message: format!("{at}: expected an array of {N} numbers, found {v}"),
    };
    let items = v.as_array().filter(|a| a.len() == N).ok_or_else(bad)?;
    let mut out = [0.0; N];
    for (o, item) in out.iter_mut().zip(items) {
        *o = item.as_f64().ok_or_else(bad)?;
    }
    Ok(out)
}

fn xyz(v: &Value, origin: &str, at: &str, keys: &[&str]) -> Result<Vec<f64>, PoseError> {
    keys.iter().map(|k| number(v.get(*k), origin, &format!("{at}.{k}"))).collect()
}

fn matrix4(v: &Value, origin: &str, at: &str) -> Result<Matrix4<f64>, PoseError> {
    let bad = || PoseError::Transform {
        origin: origin.to_string(),
        message: format!("{at}: expected 4 rows of 4 numbers, found {v}"),
    };
    let rows = v.as_array().filter(|r| r.len() == 4).ok_or_else(bad)?;
    let mut m = Matrix4::zeros();
    for (i, row) in rows.iter().enumerate() {
        let row = row.as_array().filter(|r| r.len() == 4).ok_or_else(bad)?;
        for (j, x) in row.iter().enumerate() {
            m[(i, j)] = x.as_f64().ok_or_else(bad)?;
        }
    }
    Ok(m)
}
