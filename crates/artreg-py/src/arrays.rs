//! Reading numpy arguments: dtype, shape and batch checks that raise errors naming the argument.
//!
//! Any float64 array is accepted, whatever its strides (non-contiguous views are read through
//! their strides, never copied into or modified). Other dtypes raise `TypeError`; wrong shapes
//! and invalid values raise `ValueError`.

use numpy::ndarray::{ArrayViewD, Axis};
use numpy::{
    PyArrayDyn, PyArrayMethods, PyReadonlyArrayDyn, PyUntypedArray, PyUntypedArrayMethods,
};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;

/// Borrow `obj` as a read-only float64 array, or raise `TypeError` naming `arg`.
pub fn f64_array<'py>(
    obj: &Bound<'py, PyAny>,
    arg: &str,
) -> PyResult<PyReadonlyArrayDyn<'py, f64>> {
    if let Ok(array) = obj.cast::<PyArrayDyn<f64>>() {
        return array
            .try_readonly()
            .map_err(|e| PyValueError::new_err(format!("{arg}: cannot be read ({e})")));
    }
    let what = match obj.cast::<PyUntypedArray>() {
        Ok(untyped) => format!("an array of dtype {}", untyped.dtype()),
        Err(_) => format!("{}", obj.get_type().name()?),
    };
    Err(PyTypeError::new_err(format!(
        "{arg} must be a float64 numpy array, got {what}"
    )))
}

/// The number of items in a batch: `None` for one item of shape `item`, `Some(n)` for `(n, *item)`.
pub fn batch_len(view: &ArrayViewD<'_, f64>, item: &[usize], arg: &str) -> PyResult<Option<usize>> {
    let shape = view.shape();
    if shape == item {
        return Ok(None);
    }
    if shape.len() == item.len() + 1 && &shape[1..] == item {
        return Ok(Some(shape[0]));
    }
    let dims: Vec<String> = item.iter().map(|d| d.to_string()).collect();
    Err(PyValueError::new_err(format!(
        "{arg} must have shape {} or (N, {}), got {}",
        shape_str(item),
        dims.join(", "),
        shape_str(shape)
    )))
}

/// A shape as Python prints it: `(3,)`, `(4, 4)`.
pub fn shape_str(shape: &[usize]) -> String {
    let dims = shape
        .iter()
        .map(|d| d.to_string())
        .collect::<Vec<_>>()
        .join(", ");
    if shape.len() == 1 {
        format!("({dims},)")
    } else {
        format!("({dims})")
    }
}

/// Batch sizes of two broadcast arguments: one item against many, or equal counts.
pub fn broadcast(
    a: Option<usize>,
    a_arg: &str,
    b: Option<usize>,
    b_arg: &str,
) -> PyResult<Option<usize>> {
    match (a, b) {
        (Some(n), Some(m)) if n != m => Err(PyValueError::new_err(format!(
            "{a_arg} has {n} items and {b_arg} has {m}: batch sizes must match (or one must be a single item)"
        ))),
        (Some(n), _) | (_, Some(n)) => Ok(Some(n)),
        (None, None) => Ok(None),
    }
}

/// Item `i` of a batch (or the whole view when it is a single item), as a flat row-major array.
pub fn item<const K: usize>(
    view: &ArrayViewD<'_, f64>,
    batch: Option<usize>,
    i: usize,
) -> [f64; K] {
    let mut out = [0.0; K];
    if let Some(flat) = view.as_slice() {
        // C-contiguous fast path; item `i` of a single-item view is the whole view.
        let start = if batch.is_some() { i * K } else { 0 };
        out.copy_from_slice(&flat[start..start + K]);
        return out;
    }
    let sub = match batch {
        Some(_) => view.index_axis(Axis(0), i),
        None => view.view(),
    };
    for (o, x) in out.iter_mut().zip(sub.iter()) {
        *o = *x;
    }
    out
}

/// Turn a core error on item `i` of a batch into a `ValueError` that says which item.
pub fn value_error(e: artreg_core::Error, batch: Option<usize>, i: usize) -> PyErr {
    match batch {
        Some(_) => PyValueError::new_err(format!("{e} (item {i} of the batch)")),
        None => PyValueError::new_err(e.to_string()),
    }
}

/// Largest coordinate magnitude (m) accepted in a point cloud or a tracker pose's translation.
///
/// A tabletop tracker has no use for points a thousand kilometres away, and beyond ~1e154 the
/// squared distances of the correspondence search overflow to infinity; refusing them here
/// names the argument instead of returning a silently meaningless estimate.
pub const MAX_COORDINATE: f64 = 1e6;

/// Reads an `(N, 3)` float64 array (any strides) into points, checking every value is finite
/// and within [`MAX_COORDINATE`]; `ValueError` names `arg` (and the first bad row). `N = 0` is
/// allowed: callers that need points say so.
pub fn points_n3(view: &ArrayViewD<'_, f64>, arg: &str) -> PyResult<Vec<[f64; 3]>> {
    let shape = view.shape();
    if shape.len() != 2 || shape[1] != 3 {
        return Err(PyValueError::new_err(format!(
            "{arg} must have shape (N, 3), got {}",
            shape_str(shape)
        )));
    }
    let n = shape[0];
    let points: Vec<[f64; 3]> = match view.as_slice() {
        Some(flat) => flat.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect(),
        None => (0..n).map(|i| item::<3>(view, Some(n), i)).collect(),
    };
    if let Some(i) = points.iter().position(|p| p.iter().any(|v| !v.is_finite())) {
        return Err(PyValueError::new_err(format!(
            "{arg} must be finite (row {i} contains NaN or inf)"
        )));
    }
    if let Some(i) = points
        .iter()
        .position(|p| p.iter().any(|v| v.abs() > MAX_COORDINATE))
    {
        return Err(PyValueError::new_err(format!(
            "{arg} must lie within +-{MAX_COORDINATE:.0e} m (row {i} is {:?})",
            points[i]
        )));
    }
    Ok(points)
}

/// Checks that a pose's translation (row-major 4x4 values) is within [`MAX_COORDINATE`].
pub fn translation_within(m: &[f64; 16], arg: &str) -> PyResult<()> {
    let t = [m[3], m[7], m[11]];
    if t.iter().any(|v| v.abs() > MAX_COORDINATE) {
        return Err(PyValueError::new_err(format!(
            "{arg} must have its translation within +-{MAX_COORDINATE:.0e} m (got {t:?})"
        )));
    }
    Ok(())
}

/// Reads a fixed-shape float64 matrix (`R x C`, row-major values), or `ValueError` naming `arg`.
pub fn matrix<const N: usize>(
    obj: &Bound<'_, PyAny>,
    shape: &[usize],
    arg: &str,
) -> PyResult<[f64; N]> {
    let array = f64_array(obj, arg)?;
    let view = array.as_array();
    if view.shape() != shape {
        return Err(PyValueError::new_err(format!(
            "{arg} must have shape {}, got {}",
            shape_str(shape),
            shape_str(view.shape())
        )));
    }
    Ok(item::<N>(&view, None, 0))
}
