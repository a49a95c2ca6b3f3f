//! `artreg._core.cloud_knn`, `cloud_knn_within`, `cloud_pairs`, `cloud_normals`,
//! `graph_components`, `spread_labels`, `depth_boundaries`, `plane_inlier_counts`,
//! `segment_gaps`, `frame_split`, `frame_points`, `voxel_means`, `region_graph`: perception's
//! neighbour searches, normals, graph work, image tests, RANSAC scores, the frame's first
//! split by the support plane, noise-scaled voxels and the region-growing graph.
//!
//! Thin wrappers over `artreg_core::perception`: arrays are checked here (float64 `(N, 3)`,
//! finite, within `arrays::MAX_COORDINATE`; int64 neighbour indices), the work runs with the
//! GIL released, and every error is a `ValueError`/`TypeError` naming the argument. The
//! Python caller is `artreg.perception.segment`.

use artreg_core::perception::{
    back_project, boundary_mask, components, knn_self, knn_within, pairs_within, pca_normals,
    plane_inlier_counts, region_graph, segment_gaps, split_frame, spread_labels, voxel_means,
    DepthView, GraphParams, NoiseScaled, Pinhole, RangeNoise, SplitParams,
};
use numpy::ndarray::Array2;
use numpy::{
    IntoPyArray, PyArray1, PyArray2, PyArrayMethods, PyUntypedArray, PyUntypedArrayMethods,
};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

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
    Ok(knn_out(py, (n, k + 1), idx, dist))
}

/// Neighbour indices and distances, row-major ``shape``, as numpy arrays.
fn knn_out<'py>(py: Python<'py>, shape: (usize, usize), idx: Vec<i64>, dist: Vec<f64>) -> Knn<'py> {
    (
        Array2::from_shape_vec(shape, idx)
            .expect("rows x columns values by construction")
            .into_pyarray(py),
        Array2::from_shape_vec(shape, dist)
            .expect("rows x columns values by construction")
            .into_pyarray(py),
    )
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

/// A noise-scaled length from Python: ``floor`` and ``(factor, a, b)``, or an error naming
/// `arg` when a value is negative or not finite.
fn noise_scaled(floor: f64, noise: (f64, f64, f64), arg: &str) -> PyResult<NoiseScaled> {
    let (factor, a, b) = noise;
    if [floor, factor, a, b]
        .iter()
        .any(|v| !(v.is_finite() && *v >= 0.0))
    {
        return Err(PyValueError::new_err(format!(
            "{arg}: the floor and (factor, a, b) must be finite and >= 0, got {floor}, \
             ({factor}, {a}, {b})"
        )));
    }
    Ok(NoiseScaled {
        floor,
        factor,
        noise: RangeNoise { a, b },
    })
}

/// Which segments ``start[i] -> end[i]`` (camera frame, float64 ``(E, 3)``) pass in front of
/// a farther surface or a hole of ``depth`` (float64 ``(H, W)``); see
/// ``artreg.perception.gaps.crosses_gap``, which checks the arguments and calls this. The
/// tolerance at a sample of depth z is ``max(tolerance, factor * (a + b z^2))`` with
/// ``tolerance_noise = (factor, a, b)``. Returns bool ``(E,)``. Runs with the GIL released.
#[pyfunction(name = "segment_gaps")]
#[pyo3(signature = (start, end, depth, fx, fy, cx, cy, tolerance, samples, tolerance_noise = (0.0, 0.0, 0.0)))]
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
    tolerance_noise: (f64, f64, f64),
) -> PyResult<Bound<'py, PyArray1<bool>>> {
    let tolerance = noise_scaled(tolerance, tolerance_noise, "tolerance")?;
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
/// bool ``(H, W)``; the valley threshold at a pixel of depth z is
/// ``max(valley_depth, factor * (a + b z^2))`` with ``valley_noise = (factor, a, b)``. Returns
/// bool ``(H, W)``. Runs with the GIL released.
#[pyfunction]
#[pyo3(signature = (depth, keep, fx, fy, cx, cy, jump_factor, valley_depth, valley_stencil, valley_noise = (0.0, 0.0, 0.0)))]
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
    valley_noise: (f64, f64, f64),
) -> PyResult<Bound<'py, PyArray2<bool>>> {
    let valley = noise_scaled(valley_depth, valley_noise, "valley_depth")?;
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
                valley,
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

/// Reads a 1-D int64 array, or raises naming `arg`.
fn int_vector(obj: &Bound<'_, PyAny>, arg: &str) -> PyResult<Vec<i64>> {
    let Ok(array) = obj.cast::<numpy::PyArray1<i64>>() else {
        return Err(PyTypeError::new_err(format!(
            "{arg} must be an int64 numpy array of shape (N,)"
        )));
    };
    Ok(array.readonly().as_array().iter().copied().collect())
}

/// Reads a 1-D float64 array of `n` finite values, or raises naming `arg`.
fn vector(obj: &Bound<'_, PyAny>, arg: &str, n: usize) -> PyResult<Vec<f64>> {
    let array = f64_array(obj, arg)?;
    let view = array.as_array();
    if view.shape() != [n] {
        return Err(PyValueError::new_err(format!(
            "{arg} must have shape ({n},), got {}",
            shape_str(view.shape())
        )));
    }
    let out: Vec<f64> = view.iter().copied().collect();
    if out.iter().any(|v| !v.is_finite()) {
        return Err(PyValueError::new_err(format!("{arg} must be finite")));
    }
    Ok(out)
}

fn rows_out<'py>(py: Python<'py>, rows: &[[f64; 3]]) -> Bound<'py, PyArray2<f64>> {
    let flat: Vec<f64> = rows.iter().flatten().copied().collect();
    Array2::from_shape_vec((rows.len(), 3), flat)
        .expect("N x 3 values by construction")
        .into_pyarray(py)
}

fn pairs_out<'py>(py: Python<'py>, pairs: &[[u32; 2]]) -> Bound<'py, PyArray2<i64>> {
    let flat: Vec<i64> = pairs.iter().flatten().map(|&v| i64::from(v)).collect();
    Array2::from_shape_vec((pairs.len(), 2), flat)
        .expect("P x 2 values by construction")
        .into_pyarray(py)
}

/// The ``k`` nearest points of ``reference`` (float64 ``(N, 3)``) closer than ``radius`` to
/// each of ``queries`` (float64 ``(Q, 3)``), exact, ties to the lower index: what
/// ``scipy.spatial.cKDTree(reference).query(queries, k, distance_upper_bound=radius)`` gives,
/// but with -1 (not N) for the slots beyond the points in reach. ``cell`` (default ``radius``)
/// is the search grid's cell: any positive value gives the same answer, about twice the
/// reference's spacing is fastest. Returns ``(indices int64 (Q, k), distances float64 (Q,
/// k))``, infinite where -1. Runs with the GIL released.
#[pyfunction]
#[pyo3(signature = (reference, queries, k, radius, cell = None))]
fn cloud_knn_within<'py>(
    py: Python<'py>,
    reference: &Bound<'py, PyAny>,
    queries: &Bound<'py, PyAny>,
    k: i64,
    radius: f64,
    cell: Option<f64>,
) -> PyResult<Knn<'py>> {
    let reference = self::points(reference, "reference")?;
    let queries = self::points(queries, "queries")?;
    let k = usize::try_from(k)
        .map_err(|_| PyValueError::new_err(format!("k must be positive, got {k}")))?;
    let (idx, dist) = py
        .detach(|| knn_within(&reference, &queries, k, radius, cell))
        .map_err(|e| PyValueError::new_err(e.to_string()))?;
    let idx: Vec<i64> = idx
        .into_iter()
        .map(|j| if j == u32::MAX { -1 } else { i64::from(j) })
        .collect();
    Ok(knn_out(py, (queries.len(), k), idx, dist))
}

/// Every pair ``(i, j)``, ``i < j``, of ``points`` (float64 ``(N, 3)``) at most ``radius``
/// apart, sorted: int64 ``(P, 2)`` (``cKDTree.query_pairs(radius, output_type="ndarray")``
/// in order). Runs with the GIL released.
#[pyfunction]
fn cloud_pairs<'py>(
    py: Python<'py>,
    points: &Bound<'py, PyAny>,
    radius: f64,
) -> PyResult<Bound<'py, PyArray2<i64>>> {
    let pts = self::points(points, "points")?;
    let pairs = py
        .detach(|| pairs_within(&pts, radius))
        .map_err(|e| PyValueError::new_err(e.to_string()))?;
    Ok(pairs_out(py, &pairs))
}

/// Labels (int64 ``(N,)``, -1: none) spread into unlabelled nodes along ``edges`` (int64
/// ``(E, 2)``), one hop per step, for at most ``steps`` steps
/// (``artreg.perception.regions.propagate`` documents the order). Returns a new int64
/// ``(N,)`` array; the input is not changed.
#[pyfunction(name = "spread_labels")]
fn spread_labels_py<'py>(
    py: Python<'py>,
    labels: &Bound<'py, PyAny>,
    edges: &Bound<'py, PyAny>,
    steps: usize,
) -> PyResult<Bound<'py, PyArray1<i64>>> {
    let mut out = int_vector(labels, "labels")?;
    let (_, _, flat) = indices(edges, "edges", Some(2), 2, out.len())?;
    let pairs: Vec<[u32; 2]> = flat.chunks_exact(2).map(|e| [e[0], e[1]]).collect();
    py.detach(|| spread_labels(&mut out, &pairs, steps))
        .map_err(|e| PyValueError::new_err(e.to_string()))?;
    Ok(out.into_pyarray(py))
}

/// Sorts a frame's pixels by their height above the support plane (``normal . x + offset =
/// 0`` in the camera frame, ``normal`` towards the camera), with the table's depth noise
/// measured on the pixels within ``plane_distance`` (``artreg.perception.noise``). ``depth``
/// float64 ``(H, W)``. Returns a dict: ``table`` bool ``(H, W)``, ``kept`` and ``foot``
/// int64 row-major pixel indices, ``pixel_noise`` and ``block_noise`` ``(a, b)`` (sigma = a +
/// b z^2 of one pixel and of a 3 x 3 mean; without a measurement ``(fallback_sigma, 0)`` and
/// ``(0, 0)``) and ``measured``. Runs with the GIL released.
#[pyfunction]
#[allow(clippy::too_many_arguments)]
fn frame_split<'py>(
    py: Python<'py>,
    depth: &Bound<'py, PyAny>,
    fx: f64,
    fy: f64,
    cx: f64,
    cy: f64,
    normal: &Bound<'py, PyAny>,
    offset: f64,
    plane_distance: f64,
    table_sigmas: f64,
    min_band: f64,
    foot_sigmas: f64,
    max_height: f64,
    stride: usize,
    bins: usize,
    min_samples: usize,
    fallback_sigma: f64,
) -> PyResult<Bound<'py, PyDict>> {
    let (h, w, d) = image(depth, "depth")?;
    let normal = matrix::<3>(normal, &[3], "normal")?;
    let params = SplitParams {
        plane_distance,
        table_sigmas,
        min_band,
        foot_sigmas,
        max_height,
        stride,
        bins,
        min_samples,
        fallback_sigma,
    };
    let camera = Pinhole { fx, fy, cx, cy };
    let split = py
        .detach(|| split_frame(&d, h, w, camera, normal, offset, params))
        .map_err(|e| PyValueError::new_err(e.to_string()))?;
    let out = PyDict::new(py);
    out.set_item(
        "table",
        Array2::from_shape_vec((h, w), split.table)
            .expect("H x W values by construction")
            .into_pyarray(py),
    )?;
    let ids = |v: Vec<u32>| v.into_iter().map(i64::from).collect::<Vec<_>>();
    out.set_item("kept", ids(split.kept).into_pyarray(py))?;
    out.set_item("foot", ids(split.foot).into_pyarray(py))?;
    let (pixel, block) = split.noise;
    out.set_item("pixel_noise", (pixel.a, pixel.b))?;
    out.set_item("block_noise", (block.a, block.b))?;
    out.set_item("measured", split.measured)?;
    Ok(out)
}

/// World points (float64 ``(N, 3)``) of the row-major ``pixels`` (int64 ``(N,)``) of
/// ``depth`` (float64 ``(H, W)``), through the pinhole and ``world_T_camera`` (float64
/// ``(4, 4)``). Runs with the GIL released.
#[pyfunction]
#[allow(clippy::too_many_arguments)]
fn frame_points<'py>(
    py: Python<'py>,
    depth: &Bound<'py, PyAny>,
    fx: f64,
    fy: f64,
    cx: f64,
    cy: f64,
    world_t_camera: &Bound<'py, PyAny>,
    pixels: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let (_, w, d) = image(depth, "depth")?;
    let m = matrix::<16>(world_t_camera, &[4, 4], "world_T_camera")?;
    let rot = [[m[0], m[1], m[2]], [m[4], m[5], m[6]], [m[8], m[9], m[10]]];
    let trans = [m[3], m[7], m[11]];
    let ids = int_vector(pixels, "pixels")?;
    if ids.iter().any(|&v| v < 0 || v > i64::from(u32::MAX)) {
        return Err(PyValueError::new_err(
            "pixels must be row-major indices >= 0",
        ));
    }
    let ids: Vec<u32> = ids.into_iter().map(|v| v as u32).collect();
    let camera = Pinhole { fx, fy, cx, cy };
    let pts = py
        .detach(|| back_project(&d, w, camera, rot, trans, &ids))
        .map_err(|e| PyValueError::new_err(e.to_string()))?;
    Ok(rows_out(py, &pts))
}

/// Voxel means of ``points`` and ``colors`` (float64 ``(N, 3)``) with voxels whose edge grows
/// with the depth noise: a point at depth ``depth[i]`` (float64 ``(N,)``) goes to level
/// ``l``, edge ``voxel_size * sqrt(2)^l``, the least reaching ``max(voxel_size, factor * (a +
/// b z^2))`` with ``edge_noise = (factor, a, b)``. Returns ``(group int64 (N,), level int64
/// (M,), points float64 (M, 3), colors float64 (M, 3))``, voxels in key order. Runs with the
/// GIL released.
#[pyfunction(name = "voxel_means")]
#[pyo3(signature = (points, colors, depth, voxel_size, edge_noise = (0.0, 0.0, 0.0)))]
fn voxel_means_py<'py>(
    py: Python<'py>,
    points: &Bound<'py, PyAny>,
    colors: &Bound<'py, PyAny>,
    depth: &Bound<'py, PyAny>,
    voxel_size: f64,
    edge_noise: (f64, f64, f64),
) -> PyResult<VoxelsOut<'py>> {
    let pts = self::points(points, "points")?;
    let cols = self::points(colors, "colors")?;
    let z = vector(depth, "depth", pts.len())?;
    let edge = noise_scaled(voxel_size, edge_noise, "voxel_size")?;
    let v = py
        .detach(|| voxel_means(&pts, &cols, &z, voxel_size, edge))
        .map_err(|e| PyValueError::new_err(e.to_string()))?;
    Ok((
        v.group
            .into_iter()
            .map(i64::from)
            .collect::<Vec<_>>()
            .into_pyarray(py),
        v.level
            .into_iter()
            .map(i64::from)
            .collect::<Vec<_>>()
            .into_pyarray(py),
        rows_out(py, &v.points),
        rows_out(py, &v.colours),
    ))
}

type VoxelsOut<'py> = (
    Bound<'py, PyArray1<i64>>,
    Bound<'py, PyArray1<i64>>,
    Bound<'py, PyArray2<f64>>,
    Bound<'py, PyArray2<f64>>,
);

/// The region-growing graph of a downsampled cloud (``artreg.perception.segment`` calls it):
/// k nearest neighbours, statistical outliers, PCA normals, and per edge the geometry, colour
/// and (with ``depth``, the crop's pinhole and ``camera_T_world``) free-space tests; see
/// ``artreg_core::perception::region_graph``. Returns a dict of numpy arrays: ``edges`` int64
/// ``(E, 2)``, ``geometric``, ``coloured``, ``free`` bool ``(E,)``, ``convexity`` float64
/// ``(E,)``, ``keep``, ``grows`` bool ``(N,)``. Runs with the GIL released.
#[pyfunction(name = "region_graph")]
#[pyo3(signature = (
    points, colors, scale, viewpoint, *, k, cell, max_edge, outlier_std_ratio,
    min_normal_cos, max_tangent_offset, convex_margin, concave_tolerance, colour_threshold,
    brightness_weight, min_facing, depth = None, fx = 0.0, fy = 0.0, cx = 0.0, cy = 0.0,
    camera_t_world = None, gap_tolerance = 0.0, gap_noise = (0.0, 0.0, 0.0), samples = 5
))]
#[allow(clippy::too_many_arguments)]
fn region_graph_py<'py>(
    py: Python<'py>,
    points: &Bound<'py, PyAny>,
    colors: &Bound<'py, PyAny>,
    scale: &Bound<'py, PyAny>,
    viewpoint: &Bound<'py, PyAny>,
    k: usize,
    cell: f64,
    max_edge: f64,
    outlier_std_ratio: f64,
    min_normal_cos: f64,
    max_tangent_offset: f64,
    convex_margin: f64,
    concave_tolerance: f64,
    colour_threshold: f64,
    brightness_weight: f64,
    min_facing: f64,
    depth: Option<&Bound<'py, PyAny>>,
    fx: f64,
    fy: f64,
    cx: f64,
    cy: f64,
    camera_t_world: Option<&Bound<'py, PyAny>>,
    gap_tolerance: f64,
    gap_noise: (f64, f64, f64),
    samples: usize,
) -> PyResult<Bound<'py, PyDict>> {
    let pts = self::points(points, "points")?;
    let cols = self::points(colors, "colors")?;
    let scale = vector(scale, "scale", pts.len())?;
    let view = matrix::<3>(viewpoint, &[3], "viewpoint")?;
    if view.iter().any(|v| !v.is_finite()) {
        return Err(PyValueError::new_err("viewpoint must be finite"));
    }
    let params = GraphParams {
        k,
        cell,
        max_edge,
        outlier_std_ratio,
        min_normal_cos,
        max_tangent_offset,
        convex_margin,
        concave_tolerance,
        colour_threshold,
        brightness_weight,
        min_facing,
    };
    let image_view = match (depth, camera_t_world) {
        (Some(d), Some(t)) => {
            let (h, w, d) = image(d, "depth")?;
            let m = matrix::<16>(t, &[4, 4], "camera_T_world")?;
            Some((h, w, d, m))
        }
        (None, None) => None,
        _ => {
            return Err(PyValueError::new_err(
                "depth and camera_T_world go together",
            ))
        }
    };
    let tolerance = noise_scaled(gap_tolerance, gap_noise, "gap_tolerance")?;
    let graph = py
        .detach(|| {
            let dv = image_view.as_ref().map(|(h, w, d, m)| DepthView {
                depth: d,
                h: *h,
                w: *w,
                camera: Pinhole { fx, fy, cx, cy },
                rot: [[m[0], m[1], m[2]], [m[4], m[5], m[6]], [m[8], m[9], m[10]]],
                trans: [m[3], m[7], m[11]],
                tolerance,
                samples,
            });
            region_graph(&pts, &cols, &scale, view, params, dv.as_ref())
        })
        .map_err(|e| PyValueError::new_err(e.to_string()))?;
    let out = PyDict::new(py);
    out.set_item("edges", pairs_out(py, &graph.edges))?;
    out.set_item("geometric", graph.geometric.into_pyarray(py))?;
    out.set_item("coloured", graph.coloured.into_pyarray(py))?;
    out.set_item("free", graph.free.into_pyarray(py))?;
    out.set_item("convexity", graph.convexity.into_pyarray(py))?;
    out.set_item("keep", graph.keep.into_pyarray(py))?;
    out.set_item("grows", graph.grows.into_pyarray(py))?;
    Ok(out)
}

/// Adds the perception functions to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(cloud_knn_within, m)?)?;
    m.add_function(wrap_pyfunction!(cloud_pairs, m)?)?;
    m.add_function(wrap_pyfunction!(spread_labels_py, m)?)?;
    m.add_function(wrap_pyfunction!(frame_split, m)?)?;
    m.add_function(wrap_pyfunction!(frame_points, m)?)?;
    m.add_function(wrap_pyfunction!(voxel_means_py, m)?)?;
    m.add_function(wrap_pyfunction!(region_graph_py, m)?)?;
    m.add_function(wrap_pyfunction!(cloud_knn, m)?)?;
    m.add_function(wrap_pyfunction!(cloud_normals, m)?)?;
    m.add_function(wrap_pyfunction!(graph_components, m)?)?;
    m.add_function(wrap_pyfunction!(depth_boundaries, m)?)?;
    m.add_function(wrap_pyfunction!(plane_inlier_counts_py, m)?)?;
    m.add_function(wrap_pyfunction!(segment_gaps_py, m)?)
}
