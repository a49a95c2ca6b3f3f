//! `artreg._core.cloud_knn`, `cloud_normals`, `graph_components`, `depth_boundaries`,
//! `plane_inlier_counts`, `segment_gaps`: perception's neighbour graph, normals, connected
//! components, boundary pixels, RANSAC scores and free-space test.
//!
//! Thin wrappers over `artreg_core::perception`: arrays are checked here (float64 `(N, 3)`,
//! finite, within `arrays::MAX_COORDINATE`; int64 neighbour indices), the work runs with the
//! GIL released, and every error is a `ValueError`/`TypeError` naming the argument. The
//! Python caller is `artreg.perception.segment`.

use artreg_core::perception::{
    boundary_mask, components, knn_self, pca_normals, plane_inlier_counts, segment_gaps, Pinhole,
};
use numpy::ndarray::Array2;
use numpy::{
    IntoPyArray, PyArray1, PyArray2, PyArrayMethods, PyUntypedArray, PyUntypedArrayMethods,
};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;

use crate::arrays::{f64_array, matrix, points_n3, shape_str};

type Knn<'py> = (Bound<'py, PyArray2<i64>>, Bound<'py, PyArray2<f64>>);
type Normals<'py> = (Bound<'py, PyArray2<f64>>, Bound<'py, PyArray1<f64>>);

fn points(obj: &Bound<'_, PyAny>, arg: &str) -> PyResult<Vec<[f64; 3]>> {
    let array = f64_array(obj, arg)?;
    let view = array.as_array();
    points_n3(&view, arg)
}

/// The `k` nearest other points of every point of a cloud, exact (ties to the lower index).
///
/// ``cloud_knn(points, k, cell)``: ``points`` float64 ``(N, 3)``, ``1 <= k < N``, ``cell`` the
/// search grid's cell side in metres (any positive value gives the same result; the point
/// spacing is fastest). Returns ``(indices int64 (N, k + 1), distances float64 (N, k + 1))``,
/// column 0 each point itself at distance 0, then its neighbours by ascending distance: what
/// ``scipy.spatial.cKDTree(points).query(points, k + 1)`` returns for a cloud without
/// duplicate points. Runs with the GIL released.
#[pyfunction]
fn cloud_knn<'py>(
    py: Python<'py>,
    points: &Bound<'py, PyAny>,
    k: i64,
    cell: f64,
) -> PyResult<Knn<'py>> {
    let pts = self::points(points, "points")?;
    let k = usize::try_from(k)
        .map_err(|_| PyValueError::new_err(format!("k must be positive, got {k}")))?;
    let n = pts.len();
    let (idx, dist) = py
        .detach(|| knn_self(&pts, k, cell))
        .map_err(|e| PyValueError::new_err(e.to_string()))?;
    let idx: Vec<i64> = idx.into_iter().map(i64::from).collect();
    let shape = (n, k + 1);
    Ok((
        Array2::from_shape_vec(shape, idx)
            .expect("N x (k + 1) values by construction")
            .into_pyarray(py),
        Array2::from_shape_vec(shape, dist)
            .expect("N x (k + 1) values by construction")
            .into_pyarray(py),
    ))
}

/// Unit normals facing ``viewpoint`` and surface variation, by PCA of given neighbourhoods.
///
/// ``cloud_normals(points, neighbours, viewpoint)``: ``points`` float64 ``(N, 3)``,
/// ``neighbours`` int64 ``(N, m)`` with ``m >= 3`` (each point's neighbourhood, itself
/// included, e.g. ``cloud_knn``'s indices), ``viewpoint`` float64 ``(3,)``. Returns
/// ``(normals (N, 3), variation (N,))``: the smallest eigenvector of each neighbourhood's
/// covariance, and ``lambda_min / trace`` in ``[0, 1/3]``. Runs with the GIL released.
#[pyfunction]
fn cloud_normals<'py>(
    py: Python<'py>,
    points: &Bound<'py, PyAny>,
    neighbours: &Bound<'py, PyAny>,
    viewpoint: &Bound<'py, PyAny>,
) -> PyResult<Normals<'py>> {
    let pts = self::points(points, "points")?;
    let view = matrix::<3>(viewpoint, &[3], "viewpoint")?;
    if view.iter().any(|v| !v.is_finite()) {
        return Err(PyValueError::new_err("viewpoint must be finite"));
    }
    let (rows, m, flat) = indices(neighbours, "neighbours", None, 3, pts.len())?;
    if rows != pts.len() {
        return Err(PyValueError::new_err(format!(
            "neighbours must have shape ({}, m >= 3), got ({rows}, {m})",
            pts.len()
        )));
    }
    let (normals, variation) = py
        .detach(|| pca_normals(&pts, &flat, m, view))
        .map_err(|e| PyValueError::new_err(e.to_string()))?;
    let flat: Vec<f64> = normals.iter().flatten().copied().collect();
    Ok((
        Array2::from_shape_vec((rows, 3), flat)
            .expect("N x 3 values by construction")
            .into_pyarray(py),
        variation.into_pyarray(py),
    ))
}

/// Reads an int64 array of shape `(N, m)` (`m` given, or any `m >= min_m` when `None`) as
/// row-major `u32` indices below `bound`, or raises naming `arg`.
fn indices(
    obj: &Bound<'_, PyAny>,
    arg: &str,
    width: Option<usize>,
    min_width: usize,
    bound: usize,
) -> PyResult<(usize, usize, Vec<u32>)> {
    let Ok(array) = obj.cast::<numpy::PyArray2<i64>>() else {
        let what = match obj.cast::<PyUntypedArray>() {
            Ok(u) => format!(
                "an array of dtype {} and shape {}",
                u.dtype(),
                shape_str(u.shape())
            ),
            Err(_) => format!("{}", obj.get_type().name()?),
        };
        return Err(PyTypeError::new_err(format!(
            "{arg} must be an int64 numpy array of shape (N, m), got {what}"
        )));
    };
    let array = array.readonly();
    let view = array.as_array();
    let (rows, m) = view.dim();
    if width.is_some_and(|w| w != m) || m < min_width {
        let want = width.map_or(format!("m >= {min_width}"), |w| w.to_string());
        return Err(PyValueError::new_err(format!(
            "{arg} must have shape (N, {want}), got ({rows}, {m})"
        )));
    }
    let mut flat = Vec::with_capacity(rows * m);
    for &j in view.iter() {
        if j < 0 || j as usize >= bound {
            return Err(PyValueError::new_err(format!(
                "{arg} must hold indices in 0..{bound}, got {j}"
            )));
        }
        flat.push(j as u32);
    }
    Ok((rows, m, flat))
}

/// Connected component of each of ``n`` nodes over undirected ``edges`` (int64 ``(E, 2)``),
/// int64 ``(n,)``, numbered by their lowest node as
/// ``scipy.sparse.csgraph.connected_components`` numbers them. Runs with the GIL released.
#[pyfunction]
fn graph_components<'py>(
    py: Python<'py>,
    n: i64,
    edges: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyArray1<i64>>> {
    let n = usize::try_from(n)
        .map_err(|_| PyValueError::new_err(format!("n must be >= 0, got {n}")))?;
    let (_, _, flat) = indices(edges, "edges", Some(2), 2, n)?;
    let pairs: Vec<[u32; 2]> = flat.chunks_exact(2).map(|e| [e[0], e[1]]).collect();
    let labels = py
        .detach(|| components(n, &pairs))
        .map_err(|e| PyValueError::new_err(e.to_string()))?;
    Ok(labels
        .into_iter()
        .map(i64::from)
        .collect::<Vec<_>>()
        .into_pyarray(py))
}

/// Reads a float64 `(H, W)` image (any strides) row by row into a row-major copy: an IxDyn
/// iterator costs ~10x more than the row slices.
fn image(obj: &Bound<'_, PyAny>, arg: &str) -> PyResult<(usize, usize, Vec<f64>)> {
    let d = f64_array(obj, arg)?;
    let d = d.as_array();
    if d.ndim() != 2 {
        return Err(PyValueError::new_err(format!(
            "{arg} must have shape (H, W), got {}",
            shape_str(d.shape())
        )));
    }
    let d2 = d
        .into_dimensionality::<numpy::ndarray::Ix2>()
        .expect("two dimensions, checked above");
    let (h, w) = d2.dim();
    let mut out = Vec::with_capacity(h * w);
    for row in d2.rows() {
        match row.as_slice() {
            Some(r) => out.extend_from_slice(r),
            None => out.extend(row.iter().copied()),
        }
    }
    Ok((h, w, out))
}

/// Which segments ``start[i] -> end[i]`` (camera frame, float64 ``(E, 3)``) pass in front of
/// a farther surface or a hole of ``depth`` (float64 ``(H, W)``); see
/// ``artreg.perception.gaps.crosses_gap``, which checks the arguments and calls this.
/// Returns bool ``(E,)``. Runs with the GIL released.
#[pyfunction(name = "segment_gaps")]
fn segment_gaps_py<'py>(
    py: Python<'py>,
    start: &Bound<'py, PyAny>,
    end: &Bound<'py, PyAny>,
    depth: &Bound<'py, PyAny>,
    fx: f64,
    fy: f64,
    cx: f64,
    cy: f64,
    tolerance: f64,
    samples: usize,
) -> PyResult<Bound<'py, PyArray1<bool>>> {
    let a = self::points(start, "start")?;
    let b = self::points(end, "end")?;
    let (h, w, d) = image(depth, "depth")?;
    let camera = Pinhole { fx, fy, cx, cy };
    let gaps = py
        .detach(|| segment_gaps(&a, &b, &d, h, w, camera, tolerance, samples))
        .map_err(|e| PyValueError::new_err(e.to_string()))?;
    Ok(gaps.into_pyarray(py))
}

/// Boundary pixels of a depth image (see ``artreg.perception.gaps.boundary_pixels``, which
/// checks the arguments and calls this): ``depth`` float64 ``(H, W)`` (any strides), ``keep``
/// bool ``(H, W)``; returns bool ``(H, W)``. Runs with the GIL released.
#[pyfunction]
fn depth_boundaries<'py>(
    py: Python<'py>,
    depth: &Bound<'py, PyAny>,
    keep: &Bound<'py, PyAny>,
    fx: f64,
    fy: f64,
    cx: f64,
    cy: f64,
    jump_factor: f64,
    valley_depth: f64,
    valley_stencil: usize,
) -> PyResult<Bound<'py, PyArray2<bool>>> {
    let (h, w, depth) = image(depth, "depth")?;
    let Ok(k) = keep.cast::<numpy::PyArray2<bool>>() else {
        return Err(PyTypeError::new_err(
            "keep must be a bool numpy array of shape (H, W)",
        ));
    };
    let k = k.readonly();
    let k = k.as_array();
    if k.shape() != [h, w] {
        return Err(PyValueError::new_err(format!(
            "keep must have the shape of depth {}, got {}",
            shape_str(&[h, w]),
            shape_str(k.shape())
        )));
    }
    let mut keep = Vec::with_capacity(h * w);
    for row in k.rows() {
        match row.as_slice() {
            Some(r) => keep.extend_from_slice(r),
            None => keep.extend(row.iter().copied()),
        }
    }
    let camera = Pinhole { fx, fy, cx, cy };
    let mask = py
        .detach(|| {
            boundary_mask(
                &depth,
                &keep,
                h,
                w,
                camera,
                jump_factor,
                valley_depth,
                valley_stencil,
            )
        })
        .map_err(|e| PyValueError::new_err(e.to_string()))?;
    Ok(Array2::from_shape_vec((h, w), mask)
        .expect("H x W values by construction")
        .into_pyarray(py))
}

/// RANSAC scores: ``plane_inlier_counts(points (M, 3), normals (H, 3), offsets (H,),
/// threshold)`` -> int64 ``(H,)``, the number of points with ``|n . p + d| < threshold``
/// for each plane. Runs with the GIL released.
#[pyfunction(name = "plane_inlier_counts")]
fn plane_inlier_counts_py<'py>(
    py: Python<'py>,
    points: &Bound<'py, PyAny>,
    normals: &Bound<'py, PyAny>,
    offsets: &Bound<'py, PyAny>,
    threshold: f64,
) -> PyResult<Bound<'py, PyArray1<i64>>> {
    let pts = self::points(points, "points")?;
    let nrm = self::points(normals, "normals")?;
    let off = f64_array(offsets, "offsets")?;
    let off = off.as_array();
    if off.ndim() != 1 {
        return Err(PyValueError::new_err(format!(
            "offsets must have shape (H,), got {}",
            shape_str(off.shape())
        )));
    }
    let off: Vec<f64> = off.iter().copied().collect();
    let counts = py
        .detach(|| plane_inlier_counts(&pts, &nrm, &off, threshold))
        .map_err(|e| PyValueError::new_err(e.to_string()))?;
    Ok(counts
        .into_iter()
        .map(|c| c as i64)
        .collect::<Vec<_>>()
        .into_pyarray(py))
}

/// Adds `cloud_knn`, `cloud_normals`, `graph_components`, `depth_boundaries`,
/// `plane_inlier_counts` and `segment_gaps`.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(cloud_knn, m)?)?;
    m.add_function(wrap_pyfunction!(cloud_normals, m)?)?;
    m.add_function(wrap_pyfunction!(graph_components, m)?)?;
    m.add_function(wrap_pyfunction!(depth_boundaries, m)?)?;
    m.add_function(wrap_pyfunction!(plane_inlier_counts_py, m)?)?;
    m.add_function(wrap_pyfunction!(segment_gaps_py, m)?)
}
