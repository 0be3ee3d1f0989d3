//! The Cornell and Jacquard readers from Python: a lazy [`Dataset`](PyDataset) whose items are
//! [`Sample`](PySample)s holding numpy arrays (moved from Rust, not copied).
use crate::convert;
use crate::errors::{dataset, value};
use grasp_dataset::{
    CornellDataset, CornellOptions, Dataset, JacquardDataset, JacquardDepth, JacquardOptions,
};
use numpy::IntoPyArray;
use pyo3::prelude::*;
use std::path::PathBuf;

/// One RGB-D image with its grasp rectangles (pixels of this image).
#[pyclass(name = "Sample", module = "grasp_rs", frozen)]
pub struct PySample {
    #[pyo3(get)]
    id: String,
    #[pyo3(get)]
    object_id: String,
    /// `(rows, cols, 3)` uint8.
    #[pyo3(get)]
    rgb: Py<PyAny>,
    /// `(rows, cols)` float32, metres, holes inpainted.
    #[pyo3(get)]
    depth: Py<PyAny>,
    /// `(rows, cols)` bool object mask (Jacquard's `mask.png`), or None.
    #[pyo3(get)]
    mask: Option<Py<PyAny>>,
    /// `(N, 5)` float64 `[x, y, theta, length, jaw]` of the positive rectangles.
    #[pyo3(get)]
    positives: Py<PyAny>,
    /// `(N, 5)` negative rectangles (Cornell `cneg.txt`; empty for Jacquard).
    #[pyo3(get)]
    negatives: Py<PyAny>,
    /// `(N, 4, 2)` corners `[x, y]` of the positives, Cornell order.
    #[pyo3(get)]
    positive_corners: Py<PyAny>,
}

#[pymethods]
impl PySample {
    fn __repr__(&self, py: Python<'_>) -> PyResult<String> {
        let shape = self.depth.bind(py).getattr("shape")?.repr()?.to_string();
        let n = self.positives.bind(py).len()?;
        Ok(format!("Sample(id={:?}, object_id={:?}, shape={shape}, positives={n})", self.id, self.object_id))
    }
}

fn to_py_sample(py: Python<'_>, s: grasp_dataset::Sample) -> PyResult<PySample> {
    Ok(PySample {
        positive_corners: convert::corner_rows(&s.positives).into_pyarray(py).into_any().unbind(),
        positives: convert::rect_rows(&s.positives).into_pyarray(py).into_any().unbind(),
        negatives: convert::rect_rows(&s.negatives).into_pyarray(py).into_any().unbind(),
        rgb: s.rgb.into_pyarray(py).into_any().unbind(),
        depth: s.depth.into_pyarray(py).into_any().unbind(),
        mask: s.mask.map(|m| m.into_pyarray(py).into_any().unbind()),
        id: s.id,
        object_id: s.object_id,
    })
}

/// A data set folder; samples are read from disk on each access (`len`, `ds[i]`, iteration).
#[pyclass(name = "Dataset", module = "grasp_rs", frozen)]
pub struct PyDataset {
    inner: Box<dyn Dataset>,
    format: &'static str,
}

#[pymethods]
impl PyDataset {
    fn __len__(&self) -> usize {
        self.inner.len()
    }

    /// The sample at `index` (negative counts from the end).
    fn __getitem__(&self, py: Python<'_>, index: isize) -> PyResult<PySample> {
        let len = self.inner.len();
        let i = if index < 0 { index + len as isize } else { index };
        if i < 0 || i as usize >= len {
            return Err(pyo3::exceptions::PyIndexError::new_err(format!(
                "sample index {index} is out of range (the data set has {len} samples)"
            )));
        }
        let sample = py.detach(|| self.inner.get(i as usize)).map_err(dataset)?;
        to_py_sample(py, sample)
    }

    fn __iter__(slf: Bound<'_, Self>) -> PyDatasetIter {
        PyDatasetIter { dataset: slf.unbind(), next: 0 }
    }

    /// Sample ids in order.
    #[getter]
    fn ids(&self) -> Vec<String> {
        (0..self.inner.len()).map(|i| self.inner.sample_id(i).to_string()).collect()
    }

    /// Object ids in order (Cornell: from `objects.txt`/`z.txt` when present, else the image id).
    #[getter]
    fn object_ids(&self) -> Vec<String> {
        (0..self.inner.len()).map(|i| self.inner.object_id(i).to_string()).collect()
    }

    /// The index of the sample with this id, or None.
    fn find(&self, sample_id: &str) -> Option<usize> {
        self.inner.find(sample_id)
    }

    fn __repr__(&self) -> String {
        format!("Dataset(format={:?}, samples={})", self.format, self.inner.len())
    }
}

/// Iterates over a [`PyDataset`]'s samples in order, reading each on demand.
#[pyclass(module = "grasp_rs")]
pub struct PyDatasetIter {
    dataset: Py<PyDataset>,
    next: usize,
}

#[pymethods]
impl PyDatasetIter {
    fn __iter__(slf: PyRef<'_, Self>) -> PyRef<'_, Self> {
        slf
    }

    fn __next__(&mut self, py: Python<'_>) -> PyResult<Option<PySample>> {
        let ds = self.dataset.get();
        if self.next >= ds.inner.len() {
            return Ok(None);
        }
        self.next += 1;
        ds.__getitem__(py, (self.next - 1) as isize).map(Some)
    }
}

/// Opens a Cornell folder (`ROOT/NN/pcdXXXX{r.png, d.tiff, cpos.txt, cneg.txt}`).
#[pyfunction]
#[pyo3(signature = (folder, object_map=None))]
pub fn read_cornell(py: Python<'_>, folder: PathBuf, object_map: Option<PathBuf>) -> PyResult<PyDataset> {
    let options = CornellOptions { object_map, ..Default::default() };
    let ds = py.detach(|| CornellDataset::open(&folder, &options)).map_err(dataset)?;
    Ok(PyDataset { inner: Box::new(ds), format: "cornell" })
}

/// Opens a Jacquard folder; `depth` is "perfect" (rendered) or "stereo" (holes inpainted).
#[pyfunction]
#[pyo3(signature = (folder, depth="perfect"))]
pub fn read_jacquard(py: Python<'_>, folder: PathBuf, depth: &str) -> PyResult<PyDataset> {
    let depth = match depth {
        "perfect" => JacquardDepth::Perfect,
        "stereo" => JacquardDepth::Stereo,
        other => return Err(value(format!("depth must be \"perfect\" or \"stereo\", found {other:?}"))),
    };
    let ds = py.detach(|| JacquardDataset::open(&folder, &JacquardOptions { depth })).map_err(dataset)?;
    Ok(PyDataset { inner: Box::new(ds), format: "jacquard" })
}
