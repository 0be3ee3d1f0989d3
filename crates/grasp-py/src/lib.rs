//! Python bindings (`import grasp_rs`) of the tch-free crates: the exact rectangle metric
//! ([`grasp_metrics`]), label encoding and decoding ([`grasp_labels`]), the Cornell and Jacquard
//! readers ([`grasp_dataset`]) and gripper poses ([`robot_pose`]). Built as an abi3 wheel with
//! maturin (`cargo xtask wheel`); the Python API and its types are in `grasp_rs.pyi`, the tests
//! in `pytests/` (run by `cargo xtask test`).
//!
//! Rectangles cross the boundary as numpy arrays: corners `(N, 4, 2)` of `[x, y]` (x = column,
//! y = row, Cornell order) or rows `(N, 5)` of `[x, y, theta, length, jaw]`. Arrays made in Rust
//! (maps, images) are handed to numpy without a copy; float64/float32 inputs of the right dtype
//! are read in place. Errors are Python exceptions whose message names the file and line.
//!
//! ```python
//! import grasp_rs, numpy as np
//! gt = np.array([[[0, 0], [4, 0], [4, 2], [0, 2]]], float)
//! assert abs(grasp_rs.iou(gt[0], gt[0] + [2, 0]) - 1 / 3) < 1e-12
//! ```

mod convert;
mod dataset;
mod errors;
mod labels;
mod metrics;
mod pose;

use pyo3::prelude::*;

#[pymodule]
fn grasp_rs(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_function(wrap_pyfunction!(metrics::iou, m)?)?;
    m.add_function(wrap_pyfunction!(metrics::angle_diff, m)?)?;
    m.add_function(wrap_pyfunction!(metrics::iou_batch, m)?)?;
    m.add_function(wrap_pyfunction!(metrics::iou_matrix, m)?)?;
    m.add_function(wrap_pyfunction!(metrics::angle_diff_batch, m)?)?;
    m.add_function(wrap_pyfunction!(metrics::rects_to_corners, m)?)?;
    m.add_function(wrap_pyfunction!(metrics::corners_to_rects, m)?)?;
    m.add_class::<metrics::PyEvaluator>()?;
    m.add_class::<labels::PyGrasp>()?;
    m.add_function(wrap_pyfunction!(labels::encode_labels, m)?)?;
    m.add_function(wrap_pyfunction!(labels::decode, m)?)?;
    m.add_function(wrap_pyfunction!(labels::decode_cos_sin, m)?)?;
    m.add_class::<dataset::PyDataset>()?;
    m.add_class::<dataset::PySample>()?;
    m.add_function(wrap_pyfunction!(dataset::read_cornell, m)?)?;
    m.add_function(wrap_pyfunction!(dataset::read_jacquard, m)?)?;
    m.add_class::<pose::PyCameraInfo>()?;
    m.add_function(wrap_pyfunction!(pose::robot_from_camera, m)?)?;
    m.add_function(wrap_pyfunction!(pose::grasp_pose, m)?)?;
    Ok(())
}
