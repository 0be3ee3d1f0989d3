//! Between numpy arrays (or Python sequences) and the Rust types: rectangles given as corner
//! arrays `(N, 4, 2)` of `[x, y]` (x = column, y = row) or as `(N, 5)` rows
//! `[x, y, theta, length, jaw]`, and JSON-shaped Rust records as Python dicts.
use crate::errors::value;
use grasp_core::{GraspRect, Point};
use ndarray::{ArrayView2, ArrayViewD};
use numpy::{AllowTypeChange, PyArrayLikeDyn};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyList};
use serde_json::Value;
use std::f64::consts::FRAC_PI_2;

/// A float64 view of whatever the caller passed: no copy for a float64 numpy array, one
/// conversion otherwise (lists, float32, ints).
pub type AnyF64<'py> = PyArrayLikeDyn<'py, f64, AllowTypeChange>;

const SHAPES: &str = "an (N, 4, 2) array of corners [x, y] or an (N, 5) array [x, y, theta, length, jaw]";

/// `(N, 4, 2)` corners, `(N, 5)` parameters, or an empty sequence.
pub fn quads(a: &ArrayViewD<f64>, what: &str) -> PyResult<Vec<[Point; 4]>> {
    match a.shape() {
        [0] => Ok(Vec::new()),
        [_, 4, 2] => {
            Ok(a.outer_iter().map(|c| std::array::from_fn(|k| Point::new(c[[k, 0]], c[[k, 1]]))).collect())
        }
        [_, 5] => Ok(params(a)?.into_iter().map(|r| r.corners()).collect()),
        s => Err(value(format!("{what}: expected {SHAPES}, found shape {s:?}"))),
    }
}

/// Rectangles as the Rust API reads them: corners through [`GraspRect::from_corners`] (centre =
/// mean of the corners, length |c1 - c0|, jaw |c2 - c1|, as the Cornell reader does).
pub fn rects(a: &ArrayViewD<f64>, what: &str) -> PyResult<Vec<GraspRect>> {
    match a.shape() {
        [_, 5] => params(a),
        _ => Ok(quads(a, what)?.iter().map(GraspRect::from_corners).collect()),
    }
}

fn params(a: &ArrayViewD<f64>) -> PyResult<Vec<GraspRect>> {
    Ok(a.outer_iter().map(|r| rect_from_row(r[0], r[1], r[2], r[3], r[4])).collect())
}

/// A rectangle from its parameters. An angle already in the canonical range is kept as given:
/// canonicalising it again can move its last bit, and rows read back from Rust must give back
/// exactly the rectangles Rust had.
pub fn rect_from_row(x: f64, y: f64, theta: f64, length: f64, jaw: f64) -> GraspRect {
    if (-FRAC_PI_2..FRAC_PI_2).contains(&theta) {
        GraspRect { x, y, theta, length_px: length, jaw_px: jaw }
    } else {
        GraspRect::new(x, y, theta, length, jaw)
    }
}

const ONE: &str = "a (4, 2) array of corners [x, y] or a (5,) array [x, y, theta, length, jaw]";

/// One rectangle's corners: `(4, 2)` as given, or the corners of `(5,)` parameters.
pub fn one_quad(a: &ArrayViewD<f64>, what: &str) -> PyResult<[Point; 4]> {
    match a.shape() {
        [4, 2] => Ok(std::array::from_fn(|k| Point::new(a[[k, 0]], a[[k, 1]]))),
        [5] => Ok(rect_from_row(a[[0]], a[[1]], a[[2]], a[[3]], a[[4]]).corners()),
        s => Err(value(format!("{what}: expected {ONE}, found shape {s:?}"))),
    }
}

/// One rectangle as the Rust API reads it (see [`rects`]).
pub fn one_rect(a: &ArrayViewD<f64>, what: &str) -> PyResult<GraspRect> {
    match a.shape() {
        [5] => Ok(rect_from_row(a[[0]], a[[1]], a[[2]], a[[3]], a[[4]])),
        _ => Ok(GraspRect::from_corners(&one_quad(a, what)?)),
    }
}

/// `rects` as an `(N, 5)` float64 array.
pub fn rect_rows(rects: &[GraspRect]) -> ndarray::Array2<f64> {
    let mut out = ndarray::Array2::zeros((rects.len(), 5));
    for (mut row, r) in out.outer_iter_mut().zip(rects) {
        row.assign(&ndarray::arr1(&[r.x, r.y, r.theta, r.length_px, r.jaw_px]));
    }
    out
}

/// `rects` as an `(N, 4, 2)` float64 array of corners in Cornell order.
pub fn corner_rows(rects: &[GraspRect]) -> ndarray::Array3<f64> {
    let mut out = ndarray::Array3::zeros((rects.len(), 4, 2));
    for (mut quad, r) in out.outer_iter_mut().zip(rects) {
        for (k, p) in r.corners().iter().enumerate() {
            quad[[k, 0]] = p.x;
            quad[[k, 1]] = p.y;
        }
    }
    out
}

/// A boolean `(rows, cols)` mask view, or a ValueError naming `what`.
pub fn mask2<'a>(a: &'a ArrayViewD<'a, bool>, what: &str) -> PyResult<ArrayView2<'a, bool>> {
    a.view().into_dimensionality().map_err(|_| {
        value(format!("{what}: expected a 2-D (rows, cols) boolean array, found shape {:?}", a.shape()))
    })
}

/// A JSON value (a serialised Rust record) as plain Python objects: dicts, lists, floats, None.
pub fn json_to_py<'py>(py: Python<'py>, v: &Value) -> PyResult<Bound<'py, PyAny>> {
    Ok(match v {
        Value::Null => py.None().into_bound(py),
        Value::Bool(b) => PyBool::new(py, *b).to_owned().into_any(),
        Value::Number(n) => match (n.as_u64(), n.as_i64()) {
            (Some(u), _) => u.into_pyobject(py)?.into_any(),
            (None, Some(i)) => i.into_pyobject(py)?.into_any(),
            _ => n.as_f64().unwrap_or(f64::NAN).into_pyobject(py)?.into_any(),
        },
        Value::String(s) => s.into_pyobject(py)?.into_any(),
        Value::Array(items) => {
            PyList::new(py, items.iter().map(|x| json_to_py(py, x)).collect::<PyResult<Vec<_>>>()?)?
                .into_any()
        }
        Value::Object(map) => {
            let d = PyDict::new(py);
            for (k, x) in map {
                d.set_item(k, json_to_py(py, x)?)?;
            }
            d.into_any()
        }
    })
}

/// A serialisable Rust value as Python objects (see [`json_to_py`]).
pub fn to_py<'py, T: serde::Serialize>(py: Python<'py>, record: &T) -> PyResult<Bound<'py, PyAny>> {
    let v = serde_json::to_value(record).map_err(|e| value(format!("cannot convert a record: {e}")))?;
    json_to_py(py, &v)
}
