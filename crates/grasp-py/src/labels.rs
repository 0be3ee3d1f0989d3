//! Label encoding and decoding from Python: `encode_labels` renders rectangles into numpy maps
//! at every scale, `decode` / `decode_cos_sin` turn maps into ranked [`Grasp`](PyGrasp)s.
use crate::convert::{self, AnyF64};
use crate::errors::value;
use grasp_core::Grasp;
use grasp_labels::{
    default_width_max, encode, try_decode, try_decode_cos_sin, DecodeConfig, EncodeConfig, LabelMode,
};
use numpy::{AllowTypeChange, IntoPyArray, PyArray1, PyArray2, PyArrayLike2, PyArrayLike3};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

type Map2<'py> = PyArrayLike2<'py, f32, AllowTypeChange>;

/// A detected grasp: rectangle (pixels; `theta` radians, canonical in `[-pi/2, pi/2)`) and quality.
#[pyclass(name = "Grasp", module = "grasp_rs", frozen)]
#[derive(Clone)]
pub struct PyGrasp(pub Grasp);

#[pymethods]
impl PyGrasp {
    #[new]
    #[pyo3(signature = (x, y, theta, length, jaw, quality=1.0))]
    fn new(x: f64, y: f64, theta: f64, length: f64, jaw: f64, quality: f64) -> Self {
        Self(Grasp { rect: convert::rect_from_row(x, y, theta, length, jaw), quality })
    }
    #[getter]
    fn x(&self) -> f64 {
        self.0.rect.x
    }
    #[getter]
    fn y(&self) -> f64 {
        self.0.rect.y
    }
    #[getter]
    fn theta(&self) -> f64 {
        self.0.rect.theta
    }
    #[getter]
    fn length(&self) -> f64 {
        self.0.rect.length_px
    }
    #[getter]
    fn jaw(&self) -> f64 {
        self.0.rect.jaw_px
    }
    #[getter]
    fn quality(&self) -> f64 {
        self.0.quality
    }
    /// `(4, 2)` corners `[x, y]` in Cornell order (corner 0 -> 1 along the opening axis).
    fn corners<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        convert::corner_rows(&[self.0.rect]).index_axis_move(ndarray::Axis(0), 0).into_pyarray(py)
    }
    /// `(5,)` `[x, y, theta, length, jaw]`.
    fn rect<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        let r = &self.0.rect;
        PyArray1::from_slice(py, &[r.x, r.y, r.theta, r.length_px, r.jaw_px])
    }
    fn __repr__(&self) -> String {
        let r = &self.0.rect;
        format!(
            "Grasp(x={:.2}, y={:.2}, theta={:.4}, length={:.2}, jaw={:.2}, quality={:.4})",
            r.x, r.y, r.theta, r.length_px, r.jaw_px, self.0.quality
        )
    }
}

fn check_range(name: &str, v: usize, lo: usize, hi: usize) -> PyResult<()> {
    if (lo..=hi).contains(&v) {
        Ok(())
    } else {
        Err(value(format!("{name} must be in [{lo}, {hi}], found {v}")))
    }
}

fn positive(name: &str, v: f64) -> PyResult<f64> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(value(format!("{name} must be a positive number, found {v}")))
    }
}

/// Renders rectangles into training maps; returns one dict per scale (index 0 = `size`, then
/// `size/2`, ...) with `quality` `(S, S)`, `angle` `(K, S, S)` and `width` `(S, S)` float32 arrays.
#[pyfunction]
#[pyo3(signature = (rects, size, mode="ggt", *, angle_bins=18, sigma_a=1.0, angle_cutoff_bins=3,
                    width_max_px=None, region_ratio=1.0/3.0, scales=3))]
pub fn encode_labels<'py>(
    py: Python<'py>,
    rects: AnyF64<'py>,
    size: usize,
    mode: &str,
    angle_bins: usize,
    sigma_a: f64,
    angle_cutoff_bins: usize,
    width_max_px: Option<f64>,
    region_ratio: f64,
    scales: usize,
) -> PyResult<Bound<'py, PyList>> {
    let rects = convert::rects(&rects.as_array(), "rects")?;
    check_range("size", size, 1, 8192)?;
    check_range("angle_bins", angle_bins, 1, 360)?;
    check_range("scales", scales, 1, 8)?;
    if !(region_ratio > 0.0 && region_ratio <= 1.0) {
        return Err(value(format!("region_ratio must be in (0, 1], found {region_ratio}")));
    }
    let cfg = EncodeConfig {
        size,
        mode: mode.parse::<LabelMode>().map_err(|e| value(e.to_string()))?,
        angle_bins,
        sigma_a: positive("sigma_a", sigma_a)?,
        angle_cutoff_bins,
        width_max_px: positive("width_max_px", width_max_px.unwrap_or(default_width_max(size)))?,
        region_ratio,
        scales,
    };
    let maps = py.detach(|| encode(&rects, &cfg));
    let out = PyList::empty(py);
    for m in maps.scales {
        let d = PyDict::new(py);
        d.set_item("quality", m.quality.into_pyarray(py))?;
        d.set_item("angle", m.angle.into_pyarray(py))?;
        d.set_item("width", m.width.into_pyarray(py))?;
        out.append(d)?;
    }
    Ok(out)
}

/// The decoding settings shared by `decode` and `decode_cos_sin`.
fn decode_config(
    side: usize,
    angle_bins: usize,
    top_n: usize,
    threshold: f32,
    blur_sigma_px: f64,
    min_distance_px: usize,
    width_max_px: Option<f64>,
    jaw_ratio: f64,
    fixed_jaw_px: Option<f64>,
) -> PyResult<DecodeConfig> {
    if !(blur_sigma_px.is_finite() && blur_sigma_px >= 0.0) {
        return Err(value(format!("blur_sigma_px must be >= 0, found {blur_sigma_px}")));
    }
    let d = DecodeConfig::new(side);
    Ok(DecodeConfig {
        blur_sigma_px,
        threshold,
        min_distance_px,
        top_n,
        jaw_ratio: positive("jaw_ratio", jaw_ratio)?,
        fixed_jaw_px: fixed_jaw_px.map(|j| positive("fixed_jaw_px", j)).transpose()?,
        width_max_px: positive("width_max_px", width_max_px.unwrap_or(d.width_max_px))?,
        angle_bins,
        ..d
    })
}

fn grasp_list(py: Python<'_>, grasps: Vec<Grasp>) -> PyResult<Bound<'_, PyList>> {
    PyList::new(py, grasps.into_iter().map(PyGrasp))
}

/// Ranked grasps (best first) from a quality map `(H, W)`, angle-class maps `(K, H, W)` and a
/// width map `(H, W)` (width 1 = `width_max_px`, default `150 * W / 300`). Coordinates are map pixels.
#[pyfunction]
#[pyo3(signature = (quality, angle, width, *, top_n=1, threshold=0.2, blur_sigma_px=2.0,
                    min_distance_px=20, width_max_px=None, jaw_ratio=0.5, fixed_jaw_px=None))]
pub fn decode<'py>(
    py: Python<'py>,
    quality: Map2<'py>,
    angle: PyArrayLike3<'py, f32, AllowTypeChange>,
    width: Map2<'py>,
    top_n: usize,
    threshold: f32,
    blur_sigma_px: f64,
    min_distance_px: usize,
    width_max_px: Option<f64>,
    jaw_ratio: f64,
    fixed_jaw_px: Option<f64>,
) -> PyResult<Bound<'py, PyList>> {
    let (q, a, w) = (quality.as_array(), angle.as_array(), width.as_array());
    let cfg = decode_config(
        q.ncols(),
        a.shape()[0],
        top_n,
        threshold,
        blur_sigma_px,
        min_distance_px,
        width_max_px,
        jaw_ratio,
        fixed_jaw_px,
    )?;
    let grasps = py.detach(|| try_decode(q, a, w, &cfg)).map_err(|e| value(e.to_string()))?;
    grasp_list(py, grasps)
}

/// Ranked grasps from GR-ConvNet-style heads: quality, `cos 2 theta`, `sin 2 theta` and width,
/// each `(H, W)`. GR-ConvNet's own evaluation scales width by 150: pass `width_max_px=150`.
#[pyfunction]
#[pyo3(signature = (quality, cos2, sin2, width, *, top_n=1, threshold=0.2, blur_sigma_px=2.0,
                    min_distance_px=20, width_max_px=None, jaw_ratio=0.5, fixed_jaw_px=None))]
pub fn decode_cos_sin<'py>(
    py: Python<'py>,
    quality: Map2<'py>,
    cos2: Map2<'py>,
    sin2: Map2<'py>,
    width: Map2<'py>,
    top_n: usize,
    threshold: f32,
    blur_sigma_px: f64,
    min_distance_px: usize,
    width_max_px: Option<f64>,
    jaw_ratio: f64,
    fixed_jaw_px: Option<f64>,
) -> PyResult<Bound<'py, PyList>> {
    let (q, c, s, w) = (quality.as_array(), cos2.as_array(), sin2.as_array(), width.as_array());
    let cfg = decode_config(
        q.ncols(),
        1,
        top_n,
        threshold,
        blur_sigma_px,
        min_distance_px,
        width_max_px,
        jaw_ratio,
        fixed_jaw_px,
    )?;
    let grasps = py.detach(|| try_decode_cos_sin(q, c, s, w, &cfg)).map_err(|e| value(e.to_string()))?;
    grasp_list(py, grasps)
}
