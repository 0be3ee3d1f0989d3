//! ROS `camera_info` files: the calibration file format of `camera_calibration_parsers`
//! (`camera_matrix`, `distortion_coefficients`, ...) and `sensor_msgs/CameraInfo` as printed by
//! `rostopic echo` (`K`, `D`) or `ros2 topic echo` (`k`, `d`).
use std::path::Path;

use serde::Deserialize;

use crate::{CameraIntrinsics, Distortion, PoseError};

#[derive(Debug, Deserialize)]
struct Matrix {
    rows: Option<usize>,
    cols: Option<usize>,
    data: Vec<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(expecting = "a ROS camera_info mapping (camera_matrix, distortion_model, ... or K, D, ...)")]
struct RawCameraInfo {
    image_width: Option<u32>,
    image_height: Option<u32>,
    camera_matrix: Option<Matrix>,
    distortion_model: Option<String>,
    distortion_coefficients: Option<Matrix>,
    width: Option<u32>,
    height: Option<u32>,
    #[serde(alias = "K")]
    k: Option<Vec<f64>>,
    #[serde(alias = "D")]
    d: Option<Vec<f64>>,
}

impl CameraIntrinsics {
    /// Reads a ROS camera_info YAML file (see [`Self::from_camera_info_str`]).
    pub fn from_camera_info_yaml(path: &Path) -> Result<Self, PoseError> {
        let text = std::fs::read_to_string(path).map_err(|e| PoseError::io(path, e))?;
        Self::from_camera_info_str(&text, &path.display().to_string())
    }

    /// Parses camera_info YAML (JSON works too); `origin` names the source in errors. Uses `K`
    /// and `D`, the intrinsics of the raw (distorted) image: for `image_rect` topics use
    /// [`Self::pinhole`] with the projection matrix `P` instead. Only the first YAML document is
    /// read, so the trailing `---` of `rostopic echo` output is fine.
    pub fn from_camera_info_str(s: &str, origin: &str) -> Result<Self, PoseError> {
        if s.trim().is_empty() {
            return Err(semantic(origin, s, None, "the document is empty".into()));
        }
        let first = serde_yaml_ng::Deserializer::from_str(s)
            .next()
            .ok_or_else(|| semantic(origin, s, None, "the document is empty".into()))?;
        let raw =
            RawCameraInfo::deserialize(first).map_err(|e| PoseError::from_yaml(origin, "camera_info", &e))?;
        intrinsics_from_raw(raw, s, origin)
    }
}

fn intrinsics_from_raw(raw: RawCameraInfo, text: &str, origin: &str) -> Result<CameraIntrinsics, PoseError> {
    let k = match (raw.camera_matrix, raw.k) {
        (Some(m), _) => {
            check_shape(&m, 3, 3, "camera_matrix", text, origin)?;
            m.data
        }
        (None, Some(k)) => k,
        (None, None) => {
            return Err(semantic(
                origin,
                text,
                None,
                "missing the camera matrix: expected `camera_matrix: {rows: 3, cols: 3, data: [..]}` \
                 or `K: [9 numbers]`"
                    .into(),
            ))
        }
    };
    let key = first_present_key(text, &["camera_matrix", "K", "k"]);
    if k.len() != 9 {
        return Err(semantic(
            origin,
            text,
            Some(key),
            format!("expected 9 numbers (3x3), found {}", k.len()),
        ));
    }
    if k.iter().any(|v| !v.is_finite()) {
        return Err(semantic(origin, text, Some(key), "contains a non-finite number".into()));
    }
    let (fx, skew, cx, fy, cy) = (k[0], k[1], k[2], k[4], k[5]);
    if fx <= 0.0 || fy <= 0.0 {
        return Err(semantic(
            origin,
            text,
            Some(key),
            format!("focal lengths must be positive, found fx = {fx}, fy = {fy} (an uncalibrated camera?)"),
        ));
    }
    if skew.abs() > 1e-9 * fx {
        return Err(semantic(origin, text, Some(key), format!("skew {skew} is not supported (expected 0)")));
    }
    if k[3] != 0.0 || k[6] != 0.0 || k[7] != 0.0 || k[8] != 1.0 {
        return Err(semantic(
            origin,
            text,
            Some(key),
            format!("expected [fx 0 cx; 0 fy cy; 0 0 1], found last rows {:?}", &k[3..]),
        ));
    }
    let width_px = raw.image_width.or(raw.width).unwrap_or(0);
    let height_px = raw.image_height.or(raw.height).unwrap_or(0);
    if width_px == 0 || height_px == 0 {
        return Err(semantic(
            origin,
            text,
            None,
            format!(
                "image size missing or zero ({width_px}x{height_px}): expected `image_width`/`image_height` \
                 or `width`/`height`"
            ),
        ));
    }
    let (d, d_key) = match (raw.distortion_coefficients, raw.d) {
        (Some(m), _) => {
            check_shape(&m, 1, m.cols.unwrap_or(m.data.len()), "distortion_coefficients", text, origin)?;
            (m.data, "distortion_coefficients")
        }
        (None, Some(d)) => (d, first_present_key(text, &["D", "d"])),
        (None, None) => (Vec::new(), "distortion_model"),
    };
    let model = raw.distortion_model.unwrap_or_default();
    let distortion = distortion_from(&model, &d).map_err(|m| semantic(origin, text, Some(d_key), m))?;
    Ok(CameraIntrinsics { fx, fy, cx, cy, width_px, height_px, distortion })
}

fn distortion_from(model: &str, d: &[f64]) -> Result<Distortion, String> {
    if d.iter().any(|v| !v.is_finite()) {
        return Err("distortion coefficients contain a non-finite number".into());
    }
    match (model, d.len()) {
        (_, 0) => Ok(Distortion::None),
        ("plumb_bob", 5) => Ok(Distortion::PlumbBob { k1: d[0], k2: d[1], p1: d[2], p2: d[3], k3: d[4] }),
        ("rational_polynomial", 8) => Ok(Distortion::RationalPolynomial {
            k1: d[0],
            k2: d[1],
            p1: d[2],
            p2: d[3],
            k3: d[4],
            k4: d[5],
            k5: d[6],
            k6: d[7],
        }),
        ("plumb_bob", n) => Err(format!("plumb_bob needs 5 coefficients (k1 k2 p1 p2 k3), found {n}")),
        ("rational_polynomial", n) => {
            Err(format!("rational_polynomial needs 8 coefficients (k1 k2 p1 p2 k3 k4 k5 k6), found {n}"))
        }
        ("" | "none", _) if d.iter().all(|&v| v == 0.0) => Ok(Distortion::None),
        (m, _) => Err(format!(
            "unsupported distortion_model {m:?} with non-zero coefficients; supported: plumb_bob, \
             rational_polynomial"
        )),
    }
}

fn check_shape(
    m: &Matrix,
    rows: usize,
    cols: usize,
    key: &str,
    text: &str,
    origin: &str,
) -> Result<(), PoseError> {
    let declared_ok = m.rows.is_none_or(|r| r == rows) && m.cols.is_none_or(|c| c == cols);
    if !declared_ok || m.data.len() != rows * cols {
        return Err(semantic(
            origin,
            text,
            Some(key),
            format!(
                "expected a {rows}x{cols} matrix, found rows {:?}, cols {:?} and {} numbers",
                m.rows,
                m.cols,
                m.data.len()
            ),
        ));
    }
    Ok(())
}

/// An error about a value the YAML parser accepted; names the line of `key` when it finds it.
fn semantic(origin: &str, text: &str, key: Option<&str>, message: String) -> PoseError {
    let located = key.and_then(|k| line_of_key(text, k).map(|line| format!("{k} (line {line}): ")));
    let prefix = located.or_else(|| key.map(|k| format!("{k}: "))).unwrap_or_default();
    PoseError::CameraInfo { origin: origin.to_string(), message: format!("{prefix}{message}") }
}

fn first_present_key<'a>(text: &str, keys: &[&'a str]) -> &'a str {
    keys.iter().copied().find(|k| line_of_key(text, k).is_some()).unwrap_or(keys[0])
}

/// 1-based line of the first `key:` (YAML) or `"key":` (JSON).
fn line_of_key(text: &str, key: &str) -> Option<usize> {
    let quoted = format!("\"{key}\"");
    text.lines()
        .position(|line| {
            let t = line.trim_start();
            [key, quoted.as_str()]
                .iter()
                .any(|k| t.strip_prefix(k).is_some_and(|r| r.trim_start().starts_with(':')))
        })
        .map(|i| i + 1)
}
