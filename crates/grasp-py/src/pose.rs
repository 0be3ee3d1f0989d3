//! Robot poses from Python: camera intrinsics from a ROS camera_info YAML, `robot_from_camera`
//! from a calibration file or a 4x4 array, and the gripper pose of an image grasp.
use crate::errors::{pose, value};
use nalgebra::Matrix4;
use numpy::{AllowTypeChange, PyArray1, PyArray2, PyArrayLike2, ToPyArray};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use robot_pose::{
    grasp_pose as rust_grasp_pose, isometry_from_matrix, load_robot_from_camera, CameraIntrinsics, DepthKind,
    ImageGrasp, Isometry3, PoseConfig,
};
use std::path::PathBuf;

/// Camera intrinsics (and distortion) read from a ROS camera_info YAML file.
#[pyclass(name = "CameraInfo", module = "grasp_rs", frozen)]
pub struct PyCameraInfo(CameraIntrinsics);

#[pymethods]
impl PyCameraInfo {
    #[staticmethod]
    fn from_yaml(path: PathBuf) -> PyResult<Self> {
        CameraIntrinsics::from_camera_info_yaml(&path).map(Self).map_err(pose)
    }
    #[getter]
    fn fx(&self) -> f64 {
        self.0.fx
    }
    #[getter]
    fn fy(&self) -> f64 {
        self.0.fy
    }
    #[getter]
    fn cx(&self) -> f64 {
        self.0.cx
    }
    #[getter]
    fn cy(&self) -> f64 {
        self.0.cy
    }
    #[getter]
    fn width_px(&self) -> u32 {
        self.0.width_px
    }
    #[getter]
    fn height_px(&self) -> u32 {
        self.0.height_px
    }
    fn __repr__(&self) -> String {
        let c = &self.0;
        format!(
            "CameraInfo(fx={}, fy={}, cx={}, cy={}, {}x{})",
            c.fx, c.fy, c.cx, c.cy, c.width_px, c.height_px
        )
    }
}

/// Reads `robot_from_camera` from a JSON or YAML calibration file (a 4x4 matrix, translation +
/// quaternion, geometry_msgs/Transform, easy_handeye output, or an eye-in-hand pair) and returns
/// the validated rigid transform as a `(4, 4)` float64 array.
#[pyfunction]
pub fn robot_from_camera<'py>(py: Python<'py>, path: PathBuf) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let iso = load_robot_from_camera(&path).map_err(pose)?;
    Ok(homogeneous(py, &iso))
}

fn homogeneous<'py>(py: Python<'py>, iso: &Isometry3<f64>) -> Bound<'py, PyArray2<f64>> {
    let m = iso.to_homogeneous();
    ndarray::Array2::from_shape_fn((4, 4), |(i, j)| m[(i, j)]).to_pyarray(py)
}

fn camera(arg: &Bound<'_, PyAny>) -> PyResult<CameraIntrinsics> {
    if let Ok(c) = arg.cast::<PyCameraInfo>() {
        return Ok(c.get().0);
    }
    let path: PathBuf =
        arg.extract().map_err(|_| value("camera_info: expected a CameraInfo or a YAML file path"))?;
    CameraIntrinsics::from_camera_info_yaml(&path).map_err(pose)
}

fn transform(arg: Option<&Bound<'_, PyAny>>) -> PyResult<Isometry3<f64>> {
    let Some(arg) = arg else { return Ok(Isometry3::identity()) };
    if let Ok(path) = arg.extract::<PathBuf>() {
        return load_robot_from_camera(&path).map_err(pose);
    }
    let m: PyArrayLike2<'_, f64, AllowTypeChange> = arg
        .extract()
        .map_err(|_| value("robot_from_camera: expected a (4, 4) array or a calibration file path"))?;
    let a = m.as_array();
    if a.dim() != (4, 4) {
        return Err(value(format!(
            "robot_from_camera: expected a (4, 4) array, found shape {:?}",
            a.shape()
        )));
    }
    isometry_from_matrix(&Matrix4::from_fn(|i, j| a[[i, j]]), "robot_from_camera").map_err(pose)
}

/// The gripper pose of an image grasp: centre `(u, v)` (column, row), opening angle `theta`
/// (radians), opening width in pixels and the depth at the centre in metres. `camera_info` is a
/// `CameraInfo` or a camera_info YAML path; `robot_from_camera` a `(4, 4)` array, a calibration
/// file path, or None (poses in the camera frame). `depth_kind`: "z_depth" (along the optical
/// axis) or "range" (along the pixel's ray, Cornell). Returns a dict of float64 arrays and floats.
#[pyfunction]
#[pyo3(signature = (u, v, theta, width_px, depth_m, camera_info, robot_from_camera=None, *,
                    depth_kind="z_depth", pre_grasp_distance_m=0.10))]
pub fn grasp_pose<'py>(
    py: Python<'py>,
    u: f64,
    v: f64,
    theta: f64,
    width_px: f64,
    depth_m: f64,
    camera_info: &Bound<'py, PyAny>,
    robot_from_camera: Option<&Bound<'py, PyAny>>,
    depth_kind: &str,
    pre_grasp_distance_m: f64,
) -> PyResult<Bound<'py, PyDict>> {
    let depth_kind = match depth_kind {
        "z_depth" => DepthKind::ZDepth,
        "range" => DepthKind::Range,
        other => return Err(value(format!("depth_kind must be \"z_depth\" or \"range\", found {other:?}"))),
    };
    let cam = camera(camera_info)?;
    let iso = transform(robot_from_camera)?;
    let cfg = PoseConfig { pre_grasp_distance_m, depth_kind, ..Default::default() };
    let grasp = ImageGrasp { u, v, theta, width_px, depth_m: Some(depth_m) };
    let p = rust_grasp_pose(&grasp, &cam, &iso, &cfg).map_err(pose)?;
    let d = PyDict::new(py);
    let vec3 = [
        ("center_in_camera", p.center_in_camera),
        ("center_in_robot", p.center_in_robot),
        ("jaw_a_in_camera", p.jaw_a_in_camera),
        ("jaw_b_in_camera", p.jaw_b_in_camera),
        ("jaw_a_in_robot", p.jaw_a_in_robot),
        ("jaw_b_in_robot", p.jaw_b_in_robot),
        ("closing_axis_in_camera", p.closing_axis_in_camera),
        ("closing_axis_in_robot", p.closing_axis_in_robot),
        ("approach_axis_in_robot", p.approach_axis_in_robot),
        ("pre_grasp_in_robot", p.pre_grasp_in_robot),
    ];
    for (k, a) in vec3 {
        d.set_item(k, PyArray1::from_slice(py, &a))?;
    }
    d.set_item("orientation_in_robot", PyArray1::from_slice(py, &p.orientation_in_robot))?;
    let rot = ndarray::Array2::from_shape_fn((3, 3), |(i, j)| p.rotation_in_robot[i][j]);
    d.set_item("rotation_in_robot", rot.to_pyarray(py))?;
    let rfg = ndarray::Array2::from_shape_fn((4, 4), |(i, j)| p.robot_from_grasp[i][j]);
    d.set_item("robot_from_grasp", rfg.to_pyarray(py))?;
    d.set_item("width_m", p.width_m)?;
    d.set_item("depth_m", p.depth_m)?;
    Ok(d)
}
