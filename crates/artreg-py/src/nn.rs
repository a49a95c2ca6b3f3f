//! `artreg._core.ModelIndex`: exact nearest-neighbour search in a model cloud.
//!
//! A thin wrapper over `artreg_core::nn::ModelIndex`: the arrays are checked here (float64,
//! shape `(N, 3)`, finite, within `arrays::MAX_COORDINATE`), the build and batched queries run
//! with the GIL released, and every error is a `ValueError`/`TypeError` naming the argument.

use std::sync::Arc;

use artreg_core::nn::{ModelIndex, Nearest, SearchKind};
use numpy::{IntoPyArray, PyArray1, PyArray2};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyBool;

use crate::arrays::{f64_array, points_n3};

/// `(indices, dist_sq)` as numpy arrays.
type QueryResult<'py> = (Bound<'py, PyArray1<i64>>, Bound<'py, PyArray1<f64>>);

fn type_name(obj: &Bound<'_, PyAny>) -> String {
    obj.get_type()
        .name()
        .map_or_else(|_| "an object".to_owned(), |n| n.to_string())
}

/// An optional length in metres: `default` when absent, a `TypeError` naming `arg` for
/// anything but a number (a bool is an int to Python, but never a length).
fn metres(obj: Option<&Bound<'_, PyAny>>, arg: &str, default: f64) -> PyResult<f64> {
    match obj {
        None => Ok(default),
        Some(c) if c.is_instance_of::<PyBool>() => Err(PyTypeError::new_err(format!(
            "{arg} must be a float (metres), got bool"
        ))),
        Some(c) => c.extract().map_err(|_| {
            PyTypeError::new_err(format!(
                "{arg} must be a float (metres), got {}",
                type_name(c)
            ))
        }),
    }
}

/// Exact nearest-neighbour index over a model cloud (model frame), built once per model.
///
/// ``ModelIndex(points, kind="kdtree", cell=0.002)``: ``points`` float64 ``(N, 3)``;
/// ``kind`` ``"kdtree"`` or ``"grid"`` (an exact precomputed grid of cubic cells of side
/// ``cell`` metres over the model's bounding box grown by at least ``margin`` metres, kd-tree
/// fallback outside it; ``cell`` and ``margin`` are ignored for ``"kdtree"``).
/// Ties go to the lowest model index. Distances are squared. Trackers built on it
/// (``Tracker.from_index``) share it.
#[pyclass(name = "ModelIndex", module = "artreg._core", frozen)]
pub struct PyModelIndex {
    inner: Arc<ModelIndex>,
}

impl PyModelIndex {
    /// The index, shared (for the trackers built on it).
    pub(crate) fn shared(&self) -> Arc<ModelIndex> {
        Arc::clone(&self.inner)
    }
}

#[pymethods]
impl PyModelIndex {
    #[new]
    #[pyo3(
        signature = (points, kind = None, cell = None, margin = None),
        text_signature = "(points, kind='kdtree', cell=0.002, margin=0.0)"
    )]
    fn new(
        py: Python<'_>,
        points: &Bound<'_, PyAny>,
        kind: Option<&Bound<'_, PyAny>>,
        cell: Option<&Bound<'_, PyAny>>,
        margin: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        // Extracted by hand so that a wrong type raises a TypeError that names the argument.
        let kind: String = match kind {
            None => "kdtree".to_owned(),
            Some(k) => k.extract().map_err(|_| {
                PyTypeError::new_err(format!("kind must be a str, got {}", type_name(k)))
            })?,
        };
        let cell = metres(cell, "cell", 0.002)?;
        let margin = metres(margin, "margin", 0.0)?;
        let search = match kind.as_str() {
            "kdtree" => SearchKind::KdTree,
            "grid" => SearchKind::Grid { cell },
            other => {
                return Err(PyValueError::new_err(format!(
                    "kind must be 'kdtree' or 'grid', got {other:?}"
                )))
            }
        };
        let array = f64_array(points, "points")?;
        let view = array.as_array();
        let pts = points_n3(&view, "points")?;
        let inner = py
            .detach(|| ModelIndex::build_with_margin(&pts, &search, margin))
            .map_err(|e| PyValueError::new_err(e.to_string()))?;
        Ok(PyModelIndex {
            inner: Arc::new(inner),
        })
    }

    /// Nearest model point of each query: ``(indices int64 (N,), dist_sq float64 (N,))``.
    ///
    /// ``queries``: float64 ``(N, 3)``, finite. Runs with the GIL released.
    fn query<'py>(
        &self,
        py: Python<'py>,
        queries: &Bound<'py, PyAny>,
    ) -> PyResult<QueryResult<'py>> {
        let array = f64_array(queries, "queries")?;
        let view = array.as_array();
        let (indices, dist_sq) = py.detach(|| -> PyResult<(Vec<i64>, Vec<f64>)> {
            let qs = points_n3(&view, "queries")?;
            let mut out = vec![Nearest::default(); qs.len()];
            self.inner.nearest_many(&qs, &mut out);
            Ok(out.iter().map(|n| (n.index as i64, n.dist_sq)).unzip())
        })?;
        Ok((indices.into_pyarray(py), dist_sq.into_pyarray(py)))
    }

    /// Mean distance (not squared) from each model point to its nearest other model point.
    fn mean_spacing(&self, py: Python<'_>) -> f64 {
        py.detach(|| self.inner.mean_spacing())
    }

    /// Unit surface normals of the model points, float64 ``(N, 3)``: PCA of each point and its
    /// 11 nearest others, sign arbitrary (largest component positive); computed once, cached.
    fn normals<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let flat: Vec<f64> = py.detach(|| self.inner.normals().iter().flatten().copied().collect());
        numpy::ndarray::Array2::from_shape_vec((flat.len() / 3, 3), flat)
            .expect("N x 3 values by construction")
            .into_pyarray(py)
    }

    /// The model points, a float64 ``(N, 3)`` copy.
    #[getter]
    fn points<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let pts = self.inner.points();
        let flat: Vec<f64> = pts.iter().flatten().copied().collect();
        numpy::ndarray::Array2::from_shape_vec((pts.len(), 3), flat)
            .expect("N x 3 values by construction")
            .into_pyarray(py)
    }

    /// ``"kdtree"`` or ``"grid"``.
    #[getter]
    fn kind(&self) -> &'static str {
        match self.inner.kind() {
            SearchKind::KdTree => "kdtree",
            SearchKind::Grid { .. } => "grid",
        }
    }

    /// The grid's cell side in metres, ``None`` for a kd-tree.
    #[getter]
    fn cell(&self) -> Option<f64> {
        match self.inner.kind() {
            SearchKind::KdTree => None,
            SearchKind::Grid { cell } => Some(cell),
        }
    }

    /// Heap bytes held by the index (points, kd-tree and grid).
    #[getter]
    fn nbytes(&self) -> usize {
        self.inner.heap_bytes()
    }

    fn __len__(&self) -> usize {
        self.inner.points().len()
    }

    fn __repr__(&self) -> String {
        match self.inner.kind() {
            SearchKind::KdTree => format!(
                "ModelIndex(<{} points>, kind='kdtree')",
                self.inner.points().len()
            ),
            SearchKind::Grid { cell } => {
                format!(
                    "ModelIndex(<{} points>, kind='grid', cell={cell})",
                    self.inner.points().len()
                )
            }
        }
    }
}

/// Adds `ModelIndex` to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyModelIndex>()
}
