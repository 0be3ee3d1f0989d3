//! The rectangle metric from Python: pair IoU and angle difference, their batch forms, and the
//! data-set [`Evaluator`](PyEvaluator).
use crate::convert::{self, AnyF64};
use crate::errors::{metrics, value};
use crate::labels::PyGrasp;
use grasp_core::{Grasp, GraspRect};
use grasp_metrics::{angle_diff as rect_angle_diff, polygon_iou, Evaluator, SweepConfig};
use ndarray::{Array1, Array2};
use numpy::{AllowTypeChange, IntoPyArray, PyArray1, PyArray2, PyArrayLikeDyn};
use pyo3::prelude::*;
use pyo3::types::{PyList, PyTuple};
use rayon::prelude::*;

/// Exact IoU (Jaccard index) of two rectangles: the area ratio of the quadrilaterals as given,
/// corners in any order. `a`, `b`: `(4, 2)` corners `[x, y]` or `(5,)` `[x, y, theta, length, jaw]`.
#[pyfunction]
pub fn iou(a: AnyF64<'_>, b: AnyF64<'_>) -> PyResult<f64> {
    Ok(polygon_iou(&convert::one_quad(&a.as_array(), "a")?, &convert::one_quad(&b.as_array(), "b")?))
}

/// Smallest angle between the two opening axes modulo pi, radians in `[0, pi/2]`. Corners must be
/// in Cornell order (corner 0 -> 1 along the opening axis), or reversed.
#[pyfunction]
pub fn angle_diff(a: AnyF64<'_>, b: AnyF64<'_>) -> PyResult<f64> {
    Ok(rect_angle_diff(&convert::one_rect(&a.as_array(), "a")?, &convert::one_rect(&b.as_array(), "b")?))
}

fn pair_counts(na: usize, nb: usize) -> PyResult<()> {
    if na != nb {
        return Err(value(format!("a holds {na} rectangles and b {nb}: batch calls pair them one to one")));
    }
    Ok(())
}

/// IoU of each pair `(a[i], b[i])`: `a`, `b` are `(N, 4, 2)` or `(N, 5)`; returns `(N,)` float64.
/// The GIL is released while it runs, and the pairs are spread over the cores.
#[pyfunction]
pub fn iou_batch<'py>(
    py: Python<'py>,
    a: AnyF64<'py>,
    b: AnyF64<'py>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let qa = convert::quads(&a.as_array(), "a")?;
    let qb = convert::quads(&b.as_array(), "b")?;
    pair_counts(qa.len(), qb.len())?;
    // Pairs are independent: split over the cores (rayon keeps the order).
    let out: Vec<f64> = py.detach(|| qa.par_iter().zip(&qb).map(|(p, q)| polygon_iou(p, q)).collect());
    Ok(Array1::from_vec(out).into_pyarray(py))
}

/// IoU of every rectangle of `a` (`N`) with every one of `b` (`M`): an `(N, M)` float64 array.
#[pyfunction]
pub fn iou_matrix<'py>(
    py: Python<'py>,
    a: AnyF64<'py>,
    b: AnyF64<'py>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let qa = convert::quads(&a.as_array(), "a")?;
    let qb = convert::quads(&b.as_array(), "b")?;
    let rows: Vec<f64> =
        py.detach(|| qa.par_iter().flat_map_iter(|p| qb.iter().map(move |q| polygon_iou(p, q))).collect());
    let out = Array2::from_shape_vec((qa.len(), qb.len()), rows).map_err(|e| value(e.to_string()))?;
    Ok(out.into_pyarray(py))
}

/// Angle difference (radians) of each pair `(a[i], b[i])`, `(N,)` float64.
#[pyfunction]
pub fn angle_diff_batch<'py>(
    py: Python<'py>,
    a: AnyF64<'py>,
    b: AnyF64<'py>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let ra = convert::rects(&a.as_array(), "a")?;
    let rb = convert::rects(&b.as_array(), "b")?;
    pair_counts(ra.len(), rb.len())?;
    let out: Array1<f64> = ra.iter().zip(&rb).map(|(p, q)| rect_angle_diff(p, q)).collect();
    Ok(out.into_pyarray(py))
}

/// `(N, 5)` rows `[x, y, theta, length, jaw]` as `(N, 4, 2)` corners in Cornell order.
#[pyfunction]
pub fn rects_to_corners<'py>(
    py: Python<'py>,
    rects: AnyF64<'py>,
) -> PyResult<Bound<'py, numpy::PyArray3<f64>>> {
    Ok(convert::corner_rows(&convert::rects(&rects.as_array(), "rects")?).into_pyarray(py))
}

/// `(N, 4, 2)` corners as `(N, 5)` rows `[x, y, theta, length, jaw]` (centre = mean of corners).
#[pyfunction]
pub fn corners_to_rects<'py>(py: Python<'py>, corners: AnyF64<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
    Ok(convert::rect_rows(&convert::rects(&corners.as_array(), "corners")?).into_pyarray(py))
}

/// Predictions given as a list of [`PyGrasp`] (from `decode`) or as rectangles with an optional
/// `quality` array (best first either way).
fn predictions(preds: &Bound<'_, PyAny>, quality: Option<AnyF64<'_>>) -> PyResult<Vec<Grasp>> {
    let is_seq = preds.is_instance_of::<PyList>() || preds.is_instance_of::<PyTuple>();
    if is_seq && (preds.len()? == 0 || preds.get_item(0)?.is_instance_of::<PyGrasp>()) {
        if quality.is_some() {
            return Err(value("quality: not used with Grasp objects, which carry their own"));
        }
        let grasps: Vec<Bound<'_, PyGrasp>> = preds.extract()?;
        return Ok(grasps.iter().map(|g| g.get().0).collect());
    }
    let arr: AnyF64<'_> = preds.extract()?;
    let rects: Vec<GraspRect> = convert::rects(&arr.as_array(), "predictions")?;
    let q: Vec<f64> = match quality {
        Some(q) => q.as_array().iter().copied().collect(),
        // The order is the ranking; records then show no quality (None).
        None => vec![f64::NAN; rects.len()],
    };
    if q.len() != rects.len() {
        return Err(value(format!("quality holds {} values for {} predictions", q.len(), rects.len())));
    }
    Ok(rects.into_iter().zip(q).map(|(rect, quality)| Grasp { rect, quality }).collect())
}

/// Image-level success over the threshold sweeps, with per-image records (SPEC.md): a
/// prediction matches when the angle difference is below `default_angle_deg` and the IoU above
/// `default_jaccard`; an image succeeds when one of its `top_n` predictions matches.
#[pyclass(name = "Evaluator", module = "grasp_rs")]
pub struct PyEvaluator(Evaluator);

#[pymethods]
impl PyEvaluator {
    #[new]
    #[pyo3(signature = (jaccard=None, angle_deg=None, default_jaccard=0.25, default_angle_deg=30.0, top_n=1))]
    fn new(
        jaccard: Option<Vec<f64>>,
        angle_deg: Option<Vec<f64>>,
        default_jaccard: f64,
        default_angle_deg: f64,
        top_n: usize,
    ) -> PyResult<Self> {
        let d = SweepConfig::default();
        let cfg = SweepConfig {
            jaccard: jaccard.unwrap_or(d.jaccard),
            angle_deg: angle_deg.unwrap_or(d.angle_deg),
            default_jaccard,
            default_angle_deg,
            top_n,
        };
        Ok(Self(Evaluator::try_new(cfg).map_err(metrics)?))
    }

    /// Scores one image and returns its record (a dict). `predictions`: best first, a list of
    /// `Grasp` or an `(N, 4, 2)` / `(N, 5)` array (then `quality`, if given, `(N,)`);
    /// `ground_truth`: `(M, 4, 2)` or `(M, 5)`; `mask`: optional `(rows, cols)` bool object mask.
    #[pyo3(signature = (image_id, predictions, ground_truth, quality=None, mask=None))]
    fn add_image<'py>(
        &mut self,
        py: Python<'py>,
        image_id: &str,
        predictions: &Bound<'py, PyAny>,
        ground_truth: AnyF64<'py>,
        quality: Option<AnyF64<'py>>,
        mask: Option<PyArrayLikeDyn<'py, bool, AllowTypeChange>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let preds = self::predictions(predictions, quality)?;
        let gts = convert::rects(&ground_truth.as_array(), "ground_truth")?;
        let mask_view = mask.as_ref().map(|m| m.as_array());
        let mask2 = mask_view.as_ref().map(|m| convert::mask2(m, "mask")).transpose()?;
        let record = self.0.add_image(image_id, &preds, &gts, mask2);
        convert::to_py(py, record)
    }

    /// Every image record so far, in order (dicts).
    #[getter]
    fn records<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        convert::to_py(py, &self.0.records())
    }

    /// Totals: success rate, the Jaccard and angle sweeps, false-positive counts, means.
    fn summary<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        convert::to_py(py, &self.0.summary())
    }

    fn __len__(&self) -> usize {
        self.0.records().len()
    }

    fn __repr__(&self) -> String {
        let c = self.0.config();
        format!(
            "Evaluator(images={}, default_jaccard={}, default_angle_deg={}, top_n={})",
            self.0.records().len(),
            c.default_jaccard,
            c.default_angle_deg,
            c.top_n
        )
    }
}
