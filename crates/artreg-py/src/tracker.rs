//! `artreg._core.Tracker` / `artreg._core.multi_update`: the ArtReg tracker on numpy arrays.
//!
//! A thin layer over `artreg_core::tracker`: arrays are checked and copied here (float64,
//! `(N, 3)`, finite; the caller's arrays are never written), the settings arrive as a dict
//! whose keys are the fields of `artreg.TrackerConfig`, filter steps run with the GIL
//! released, and every core error becomes a `ValueError` naming the argument. The Python
//! facade is `artreg.tracking`.

use artreg_core::nn::SearchKind;
use artreg_core::tracker::model::{model_from_segment, Completion};
use artreg_core::tracker::{
    multi, MeasurementKind, PoseEstimate, Tracker, TrackerConfig, MAX_ITERATIONS,
};
use artreg_core::ukf::UkfParams;
use artreg_core::{Error, SE3};
use nalgebra::{Matrix4, Matrix6};
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray2};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use crate::arrays::{f64_array, matrix, points_n3, translation_within};
use crate::nn::PyModelIndex;

/// A core error as `ValueError`; the index's `cell` is the config's `grid_cell` here.
fn value_error(e: Error) -> PyErr {
    match e {
        Error::Invalid {
            arg: "cell",
            message,
        } => PyValueError::new_err(format!("grid_cell: {message}")),
        other => PyValueError::new_err(other.to_string()),
    }
}

fn points(obj: &Bound<'_, PyAny>, arg: &str) -> PyResult<Vec<[f64; 3]>> {
    let array = f64_array(obj, arg)?;
    let view = array.as_array();
    points_n3(&view, arg)
}

fn optional_points(obj: Option<&Bound<'_, PyAny>>, arg: &str) -> PyResult<Vec<[f64; 3]>> {
    match obj {
        Some(o) if !o.is_none() => points(o, arg),
        _ => Ok(Vec::new()),
    }
}

fn pose(obj: &Bound<'_, PyAny>, arg: &'static str) -> PyResult<SE3> {
    let m = matrix::<16>(obj, &[4, 4], arg)?;
    let t = SE3::from_matrix(&Matrix4::from_row_slice(&m), arg).map_err(value_error)?;
    translation_within(&m, arg)?;
    Ok(t)
}

fn optional_pose(obj: Option<&Bound<'_, PyAny>>, arg: &'static str) -> PyResult<Option<SE3>> {
    match obj {
        Some(o) if !o.is_none() => pose(o, arg).map(Some),
        _ => Ok(None),
    }
}

fn mat6(obj: &Bound<'_, PyAny>, arg: &str) -> PyResult<Matrix6<f64>> {
    Ok(Matrix6::from_row_slice(&matrix::<36>(obj, &[6, 6], arg)?))
}

fn array_out<'py, const R: usize, const C: usize>(
    py: Python<'py>,
    m: &nalgebra::SMatrix<f64, R, C>,
) -> Bound<'py, PyArray2<f64>> {
    Array2::from_shape_fn((R, C), |(i, j)| m[(i, j)]).into_pyarray(py)
}

fn points_out<'py>(py: Python<'py>, pts: &[[f64; 3]]) -> Bound<'py, PyArray2<f64>> {
    let flat: Vec<f64> = pts.iter().flatten().copied().collect();
    Array2::from_shape_vec((pts.len(), 3), flat)
        .expect("N x 3 values by construction")
        .into_pyarray(py)
}

/// The settings from a dict of `artreg.TrackerConfig` fields (every key required, none extra).
fn config_from(dict: &Bound<'_, PyDict>) -> PyResult<TrackerConfig> {
    let get = |key: &str| -> PyResult<Bound<'_, PyAny>> {
        dict.get_item(key)?
            .ok_or_else(|| PyTypeError::new_err(format!("config is missing {key:?}")))
    };
    let f = |key: &str| -> PyResult<f64> {
        get(key)?
            .extract::<f64>()
            .map_err(|_| PyTypeError::new_err(format!("{key} must be a number")))
    };
    // `range` states what the core accepts (it checks the bounds; this is the type).
    let u = |key: &str, range: &str| -> PyResult<usize> {
        get(key)?
            .extract::<usize>()
            .map_err(|_| PyValueError::new_err(format!("{key} must be an integer in {range}")))
    };
    const KEYS: [&str; 21] = [
        "process_noise",
        "sensor_sigma",
        "gate",
        "tactile_sigma",
        "tactile_gate",
        "iterations",
        "step_tolerance",
        "point_first",
        "min_inlier_fraction",
        "lost_after",
        "lost_translation_variance",
        "lost_rotation_variance",
        "alpha",
        "beta",
        "kappa",
        "search",
        "grid_cell",
        "measurement",
        "surface_neighbours",
        "surface_patch",
        "surface_sigma_matches",
    ];
    for key in dict.keys() {
        let k: String = key.extract()?;
        if !KEYS.contains(&k.as_str()) {
            return Err(PyTypeError::new_err(format!("unknown config field {k:?}")));
        }
    }
    let search: String = get("search")?
        .extract()
        .map_err(|_| PyTypeError::new_err("search must be a str"))?;
    let search = match search.as_str() {
        "kdtree" => SearchKind::KdTree,
        "grid" => SearchKind::Grid {
            cell: f("grid_cell")?,
        },
        other => {
            return Err(PyValueError::new_err(format!(
                "search must be 'grid' or 'kdtree', got {other:?}"
            )))
        }
    };
    let measurement: String = get("measurement")?
        .extract()
        .map_err(|_| PyTypeError::new_err("measurement must be a str"))?;
    let measurement = match measurement.as_str() {
        "quadric" => MeasurementKind::Quadric,
        "point" => MeasurementKind::Point,
        "plane" => MeasurementKind::Plane,
        "surface" => MeasurementKind::Surface {
            neighbours: u(
                "surface_neighbours",
                &format!("[1, {}]", artreg_core::tracker::MAX_SURFACE_NEIGHBOURS),
            )?,
            patch: f("surface_patch")?,
            sigma_matches: get("surface_sigma_matches")?
                .extract::<bool>()
                .map_err(|_| PyTypeError::new_err("surface_sigma_matches must be a bool"))?,
        },
        other => {
            return Err(PyValueError::new_err(format!(
                "measurement must be 'quadric', 'point', 'plane' or 'surface', got {other:?}"
            )))
        }
    };
    let cfg = TrackerConfig {
        ukf: UkfParams {
            alpha: f("alpha")?,
            beta: f("beta")?,
            kappa: f("kappa")?,
        },
        process_noise: mat6(&get("process_noise")?, "process_noise")?,
        sensor_sigma: f("sensor_sigma")?,
        gate: f("gate")?,
        tactile_sigma: f("tactile_sigma")?,
        tactile_gate: f("tactile_gate")?,
        iterations: u("iterations", &format!("[1, {MAX_ITERATIONS}]"))?,
        step_tolerance: f("step_tolerance")?,
        point_first: get("point_first")?
            .extract::<bool>()
            .map_err(|_| PyTypeError::new_err("point_first must be a bool"))?,
        min_inlier_fraction: f("min_inlier_fraction")?,
        lost_after: u("lost_after", &format!("[1, {}]", usize::MAX))?,
        lost_translation_variance: f("lost_translation_variance")?,
        lost_rotation_variance: f("lost_rotation_variance")?,
        search,
        measurement,
    };
    cfg.validate().map_err(value_error)?;
    Ok(cfg)
}

/// `(world_T_part, covariance, inlier_fraction, mean_residual, nis, lost, inliers,
/// tactile_inliers, iterations, information, weak_directions)`, the fields of
/// `artreg.PoseEstimate` in order.
type EstimateTuple<'py> = (
    Bound<'py, PyArray2<f64>>,
    Bound<'py, PyArray2<f64>>,
    f64,
    f64,
    f64,
    bool,
    usize,
    usize,
    usize,
    Bound<'py, PyArray2<f64>>,
    Bound<'py, PyArray2<f64>>,
);

fn estimate_out<'py>(py: Python<'py>, e: &PoseEstimate) -> EstimateTuple<'py> {
    let weak = Array2::from_shape_fn((e.weak_directions.len(), 6), |(i, j)| {
        e.weak_directions[i][j]
    });
    (
        array_out(py, &e.world_T_part.to_matrix()),
        array_out(py, &e.covariance),
        e.inlier_fraction,
        e.mean_residual,
        e.nis,
        e.lost,
        e.inliers,
        e.tactile_inliers,
        e.iterations,
        array_out(py, &e.information),
        weak.into_pyarray(py),
    )
}

/// A new tracker's pose, covariance, settings and optional model normals, checked.
type Start = (SE3, Matrix6<f64>, TrackerConfig, Option<Vec<[f64; 3]>>);

fn start(
    world_T_part: &Bound<'_, PyAny>,
    covariance: &Bound<'_, PyAny>,
    config: &Bound<'_, PyDict>,
    model_normals: Option<&Bound<'_, PyAny>>,
) -> PyResult<Start> {
    Ok((
        pose(world_T_part, "world_T_part")?,
        mat6(covariance, "covariance")?,
        config_from(config)?,
        model_normals
            .map(|n| points(n, "model_normals"))
            .transpose()?,
    ))
}

/// One part's tracker (the native half of `artreg.Tracker`).
///
/// ``Tracker(model_points, world_T_part, covariance, config, model_normals=None)``: model points
/// float64 ``(N, 3)`` in the part frame, pose ``(4, 4)``, initial covariance ``(6, 6)`` SPD,
/// ``config`` a dict of the ``artreg.TrackerConfig`` fields, ``model_normals`` the model's unit
/// normals ``(N, 3)`` for the plane measurement (default: PCA normals of the points).
#[pyclass(name = "Tracker", module = "artreg._core")]
pub struct PyTracker {
    /// `None` only while a multi-part update holds it (never seen from Python).
    inner: Option<Tracker>,
}

impl PyTracker {
    fn get(&self) -> PyResult<&Tracker> {
        self.inner
            .as_ref()
            .ok_or_else(|| PyValueError::new_err("tracker is in use by a multi-part update"))
    }
    fn get_mut(&mut self) -> PyResult<&mut Tracker> {
        self.inner
            .as_mut()
            .ok_or_else(|| PyValueError::new_err("tracker is in use by a multi-part update"))
    }
}

#[pymethods]
impl PyTracker {
    #[new]
    #[pyo3(signature = (model_points, world_T_part, covariance, config, model_normals=None))]
    fn new(
        py: Python<'_>,
        model_points: &Bound<'_, PyAny>,
        world_T_part: &Bound<'_, PyAny>,
        covariance: &Bound<'_, PyAny>,
        config: &Bound<'_, PyDict>,
        model_normals: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let model = points(model_points, "model_points")?;
        if model.is_empty() {
            return Err(PyValueError::new_err("model_points must not be empty"));
        }
        let (pose, cov, cfg, normals) = start(world_T_part, covariance, config, model_normals)?;
        let inner = py
            .detach(|| match &normals {
                Some(n) => Tracker::with_normals(&model, n, pose, cov, cfg),
                None => Tracker::new(&model, pose, cov, cfg),
            })
            .map_err(value_error)?;
        Ok(Self { inner: Some(inner) })
    }

    /// ``Tracker.from_index(index, world_T_part, covariance, config, model_normals=None)``: a
    /// tracker whose model is a `ModelIndex`'s points, searched in that index (shared, not
    /// copied: its spacing and PCA normals are computed once for every tracker on it); the
    /// index's kind must be ``config``'s ``search``. The same tracker as ``Tracker(index.points,
    /// ...)``.
    #[staticmethod]
    #[pyo3(signature = (index, world_T_part, covariance, config, model_normals=None))]
    fn from_index(
        py: Python<'_>,
        index: &Bound<'_, PyAny>,
        world_T_part: &Bound<'_, PyAny>,
        covariance: &Bound<'_, PyAny>,
        config: &Bound<'_, PyDict>,
        model_normals: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let index = index
            .cast::<PyModelIndex>()
            .map_err(|_| PyTypeError::new_err("index must be a ModelIndex"))?
            .get()
            .shared();
        let (pose, cov, cfg, normals) = start(world_T_part, covariance, config, model_normals)?;
        let inner = py
            .detach(|| Tracker::with_index(index, normals.as_deref(), pose, cov, cfg))
            .map_err(value_error)?;
        Ok(Self { inner: Some(inner) })
    }

    /// ``Tracker.from_segment(points, up, complete, support, covariance, config)``: the model
    /// is the segment in its part frame (centroid, principal axes, ``Vz . up >= 0``), completed
    /// by extruding its outline down to the plane ``up . p = support`` when ``complete``
    /// (``support=None``: through the lowest point).
    #[staticmethod]
    #[pyo3(signature = (points, up, complete, support, covariance, config))]
    fn from_segment(
        py: Python<'_>,
        points: &Bound<'_, PyAny>,
        up: &Bound<'_, PyAny>,
        complete: bool,
        support: Option<f64>,
        covariance: &Bound<'_, PyAny>,
        config: &Bound<'_, PyDict>,
    ) -> PyResult<Self> {
        let seg = self::points(points, "points")?;
        if seg.len() < 3 {
            return Err(PyValueError::new_err(format!(
                "points must hold at least 3 points (got {})",
                seg.len()
            )));
        }
        let up = matrix::<3>(up, &[3], "up")?;
        let cov = mat6(covariance, "covariance")?;
        let cfg = config_from(config)?;
        let completion = if complete {
            Completion::Extrude { support }
        } else {
            Completion::None
        };
        let inner = py
            .detach(|| {
                let m = model_from_segment(&seg, &up, completion)?;
                Tracker::new(&m.model_points, m.world_T_part, cov, cfg)
            })
            .map_err(value_error)?;
        Ok(Self { inner: Some(inner) })
    }

    /// One filter step: predict (``increment`` a known world-frame ``(4, 4)`` motion or None),
    /// then the measurement update with ``scene_points`` and ``tactile_points`` (``(N, 3)``,
    /// either may be empty). Returns the `artreg.PoseEstimate` fields as a tuple.
    #[pyo3(signature = (scene_points, tactile_points=None, increment=None))]
    fn update<'py>(
        &mut self,
        py: Python<'py>,
        scene_points: &Bound<'py, PyAny>,
        tactile_points: Option<&Bound<'py, PyAny>>,
        increment: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<EstimateTuple<'py>> {
        let scene = points(scene_points, "scene_points")?;
        let touch = optional_points(tactile_points, "tactile_points")?;
        let inc = optional_pose(increment, "increment")?;
        let trk = self.get_mut()?;
        let est = py
            .detach(|| trk.update(&scene, &touch, inc.as_ref()))
            .map_err(value_error)?;
        Ok(estimate_out(py, &est))
    }

    /// A frame without measurement: ``X- = increment @ X``, ``P- = P + Q``.
    #[pyo3(signature = (increment=None))]
    fn predict(&mut self, increment: Option<&Bound<'_, PyAny>>) -> PyResult<()> {
        let inc = optional_pose(increment, "increment")?;
        self.get_mut()?.predict(inc.as_ref());
        Ok(())
    }

    /// Replaces the state; the track is found again.
    fn reset(
        &mut self,
        world_T_part: &Bound<'_, PyAny>,
        covariance: &Bound<'_, PyAny>,
    ) -> PyResult<()> {
        let pose = pose(world_T_part, "world_T_part")?;
        let cov = mat6(covariance, "covariance")?;
        self.get_mut()?.reset(pose, cov).map_err(value_error)
    }

    /// The current pose, float64 ``(4, 4)``.
    #[getter]
    fn world_T_part<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        Ok(array_out(py, &self.get()?.pose().to_matrix()))
    }

    /// The current covariance, float64 ``(6, 6)``.
    #[getter]
    fn covariance<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        Ok(array_out(py, self.get()?.covariance()))
    }

    /// Whether the track is lost.
    #[getter]
    fn lost(&self) -> PyResult<bool> {
        Ok(self.get()?.is_lost())
    }

    /// The model points (part frame), a float64 ``(N, 3)`` copy.
    #[getter]
    fn model_points<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        Ok(points_out(py, self.get()?.model_points()))
    }

    /// Mean nearest-neighbour spacing of the model (m).
    #[getter]
    fn spacing(&self) -> PyResult<f64> {
        Ok(self.get()?.spacing())
    }
}

/// The unclaimed scene and tactile points of a multi-part update, float64 ``(M, 3)`` each.
type Unclaimed<'py> = (Bound<'py, PyArray2<f64>>, Bound<'py, PyArray2<f64>>);

/// ``tracker_multi_update(trackers, segments, tactile_points=None, increments=None)``: one
/// filter step of several trackers at once (points assigned to the nearest predicted part
/// within its gate; parts updated in parallel with the GIL released). Returns
/// ``(estimate tuples, unclaimed scene points, unclaimed tactile points)``.
#[pyfunction]
#[pyo3(signature = (trackers, segments, tactile_points=None, increments=None))]
fn tracker_multi_update<'py>(
    py: Python<'py>,
    trackers: &Bound<'py, PyList>,
    segments: &Bound<'py, PyList>,
    tactile_points: Option<&Bound<'py, PyAny>>,
    increments: Option<&Bound<'py, PyList>>,
) -> PyResult<(Vec<EstimateTuple<'py>>, Unclaimed<'py>)> {
    if trackers.is_empty() {
        return Err(PyValueError::new_err("trackers must not be empty"));
    }
    let mut segs = Vec::with_capacity(segments.len());
    for (i, s) in segments.iter().enumerate() {
        segs.push(points(&s, &format!("segments[{i}]"))?);
    }
    let touch = optional_points(tactile_points, "tactile_points")?;
    let incs: Option<Vec<Option<SE3>>> = match increments {
        None => None,
        Some(list) => {
            let mut v = Vec::with_capacity(list.len());
            for item in list.iter() {
                v.push(optional_pose(Some(&item), "increments")?);
            }
            Some(v)
        }
    };
    let mut refs: Vec<PyRefMut<'py, PyTracker>> = Vec::with_capacity(trackers.len());
    for (i, t) in trackers.iter().enumerate() {
        let t = t
            .cast::<PyTracker>()
            .map_err(|_| PyTypeError::new_err(format!("trackers[{i}] must be a Tracker")))?;
        let r = t.try_borrow_mut().map_err(|_| {
            PyValueError::new_err(format!("trackers[{i}] appears twice (or is in use)"))
        })?;
        refs.push(r);
    }
    let mut owned: Vec<Tracker> = Vec::with_capacity(refs.len());
    for r in refs.iter_mut() {
        owned.push(r.inner.take().expect("held only during this call"));
    }
    let result = py.detach(|| multi::update(&mut owned, &segs, &touch, incs.as_deref()));
    for (r, t) in refs.iter_mut().zip(owned) {
        r.inner = Some(t);
    }
    let out = result.map_err(value_error)?;
    let ests = out.estimates.iter().map(|e| estimate_out(py, e)).collect();
    Ok((
        ests,
        (
            points_out(py, &out.unclaimed),
            points_out(py, &out.unclaimed_tactile),
        ),
    ))
}

/// The Rust defaults of the settings, as a dict of `artreg.TrackerConfig` fields (a test checks
/// that the Python defaults agree).
#[pyfunction]
fn tracker_default_config<'py>(py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
    let c = TrackerConfig::default();
    let d = PyDict::new(py);
    d.set_item("process_noise", array_out(py, &c.process_noise))?;
    d.set_item("sensor_sigma", c.sensor_sigma)?;
    d.set_item("gate", c.gate)?;
    d.set_item("tactile_sigma", c.tactile_sigma)?;
    d.set_item("tactile_gate", c.tactile_gate)?;
    d.set_item("iterations", c.iterations)?;
    d.set_item("step_tolerance", c.step_tolerance)?;
    d.set_item("point_first", c.point_first)?;
    d.set_item("min_inlier_fraction", c.min_inlier_fraction)?;
    d.set_item("lost_after", c.lost_after)?;
    d.set_item("lost_translation_variance", c.lost_translation_variance)?;
    d.set_item("lost_rotation_variance", c.lost_rotation_variance)?;
    d.set_item("alpha", c.ukf.alpha)?;
    d.set_item("beta", c.ukf.beta)?;
    d.set_item("kappa", c.ukf.kappa)?;
    let (search, cell) = match c.search {
        SearchKind::KdTree => ("kdtree", 0.005),
        SearchKind::Grid { cell } => ("grid", cell),
    };
    d.set_item("search", search)?;
    d.set_item("grid_cell", cell)?;
    let (measurement, neighbours, patch, sigma_matches) = match c.measurement {
        MeasurementKind::Quadric => ("quadric", 8, 1.0, false),
        MeasurementKind::Point => ("point", 8, 1.0, false),
        MeasurementKind::Plane => ("plane", 8, 1.0, false),
        MeasurementKind::Surface {
            neighbours,
            patch,
            sigma_matches,
        } => ("surface", neighbours, patch, sigma_matches),
    };
    d.set_item("measurement", measurement)?;
    d.set_item("surface_neighbours", neighbours)?;
    d.set_item("surface_patch", patch)?;
    d.set_item("surface_sigma_matches", sigma_matches)?;
    Ok(d)
}

/// Adds the tracker's names to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyTracker>()?;
    m.add_function(wrap_pyfunction!(tracker_multi_update, m)?)?;
    m.add_function(wrap_pyfunction!(tracker_default_config, m)?)?;
    Ok(())
}
