//! The ArtReg tracker of one part: a UKF on SE(3) whose measurement model matches scene points
//! to their nearest model points (paper Sec. 3.3, eq. 12, Algorithm 1; docs/architecture.md,
//! "The tracker"), by default as distances from the model's local surfaces ([`MeasurementKind`]).
//!
//! * [`model`]: the part model and frame from a first-frame segment, with completion.
//! * [`multi`]: several parts at once, points assigned to the nearest predicted part.
//! * [`quadric`]: the model's local surfaces, the default measurement's.
//!
//! One filter step ([`Tracker::update`]) is a prediction (random walk plus an optional known
//! world-frame increment, `P- = P + Q` once per frame) and an iterated measurement update:
//! at each iterate the inlier set is fixed from `sigma_0` (points within the camera or tactile
//! gate of the model), every sigma point measures the same inliers, and the gain comes from
//! the push-through identity ([`crate::ukf::push_through_gain`]). The estimate carries the
//! update's information and its weakly constrained directions ([`PoseEstimate`]).

// `world_T_part` is the project-wide name of a pose (frames in the name, as in the maths).
#![allow(non_snake_case)]

pub mod model;
pub mod multi;
pub mod quadric;

use std::sync::Arc;

use nalgebra::{DMatrix, DVector, Matrix6, Vector3};

use crate::error::{Error, Result};
use crate::lie::LieGroup;
use crate::nn::{ModelIndex, SearchKind};
use crate::se3::SE3;
use crate::ukf::{self, iterated_update, SigmaPoints, SigmaWeights, UkfParams};

/// Settings of a tracker. Units: metres, radians, per frame.
#[derive(Debug, Clone, PartialEq)]
pub struct TrackerConfig {
    /// Unscented-transform scaling (default `alpha = 1, beta = 2, kappa = 0`).
    pub ukf: UkfParams,
    /// Process noise `Q` of the random walk, added once per frame (6x6, `(v, w)` order).
    pub process_noise: Matrix6<f64>,
    /// Standard deviation of a camera point (m), per coordinate.
    pub sensor_sigma: f64,
    /// Camera points farther than this from the model at `sigma_0` are outliers (m).
    pub gate: f64,
    /// Standard deviation of a tactile contact point (m), per coordinate.
    pub tactile_sigma: f64,
    /// Gate of tactile contact points (m).
    pub tactile_gate: f64,
    /// Most linearisations per measurement update, in `[1, MAX_ITERATIONS]`.
    pub iterations: usize,
    /// The update stops iterating once an iteration moved every model point by less than this
    /// (m, `>= 0`; 0 always runs `iterations`): the next linearisation would then be at the
    /// same place to well within the sensor's noise, and would not change the answer.
    pub step_tolerance: f64,
    /// With [`MeasurementKind::Quadric`] and more than one iteration, the first takes
    /// [`MeasurementKind::Point`]'s rows ([`Tracker::rows_at`]): it reaches motions of many model
    /// spacings a frame. It runs on at most [`POINT_FIRST_POINTS`] of the camera points (its
    /// estimate only starts the later iterations). Off by default: on the control trials'
    /// touching parts it sent pushes the wrong way (BENCHMARKS.md, "Speed: one update").
    pub point_first: bool,
    /// A frame whose inlier fraction is below this counts towards losing the track (`f_min`).
    pub min_inlier_fraction: f64,
    /// Consecutive low frames after which the track is lost (`k` >= 1).
    pub lost_after: usize,
    /// While lost, translation variances are capped at this (m^2) ...
    pub lost_translation_variance: f64,
    /// ... and rotation variances at this (rad^2).
    pub lost_rotation_variance: f64,
    /// Nearest-neighbour structure for the model.
    pub search: SearchKind,
    /// What each inlier measures: its distance from the model's local surface (1 row, the
    /// default), its position (3 rows, paper eq. 12) or its distance to a tangent plane (1 row).
    pub measurement: MeasurementKind,
}

/// The measurement each inlier contributes to the update.
///
/// With `q_i = sigma_i^-1 s` the scene point `s` in the model frame under sigma point `i` and
/// `m_{c_i}` its nearest model point:
///
/// * `Quadric` (the default): `h_i = height(q_i - m_c)`, the signed distance of the scene point
///   from the local quadric surface fitted around `sigma_0`'s match `c` ([`quadric`]), observed
///   as 0, 1 row per point, with no search at the other sigma points. Its information is what
///   the surface constrains: a point sliding along a face, or along a cylinder or sphere, does
///   not change it (to first order), so a slab seen through a window of its top face reports
///   its slide as unobserved, and a contact on its edge (a row along the edge's normal) fixes
///   it. Its variance is the sensor's plus the fit's error shared by the points matched to the
///   same model point, and a robust weight keeps outliers within the gate from outvoting the
///   surface ([`Tracker::quadric_rows`]). With [`TrackerConfig::point_first`] and more than one
///   iteration the first takes `Point`'s rows, which move the iterate only
///   ([`Tracker::rows_at`]). Chosen over the
///   others on the accuracy benchmark and on NEES (BENCHMARKS.md, "Covariance consistency").
///
/// * `Point` (paper eq. 12): `h_i = sigma_i m_{c_i}`, observed as `s`, 3 rows per point. The
///   matched point is a sample of the surface, so on a face sampled at spacing `s` the
///   residual carries a quantisation of about `s` in every direction; the filter averages it
///   out only as far as the scene samples the cells evenly (an error floor when the model is
///   coarser than the scene).
/// * `Plane`: the point-to-plane residual of ICP. `h_i = n . (m_{c_i} - q_i)`, observed as 0:
///   the signed distance of the scene point from the model's tangent plane at its match, 1
///   row per point. It equals `n . R_i^T (sigma_i m_{c_i} - s)`, eq. 12's residual taken into
///   the model frame and projected on the normal, so it drops the tangential components,
///   which on a face measure only where the model was sampled.
///
///   The normal `n` is the model normal of `sigma_0`'s match `c_0` (model frame,
///   [`ModelIndex::normals`]), the same for all 13 sigma points. Taking each sigma point's own
///   match's normal would mix normals of arbitrary sign (PCA has none) and of neighbouring
///   faces near an edge, so the spread of the scalar `h_i` would be garbage; one normal per
///   point keeps `h_i - h_0` the change of the residual along one fixed direction. Attached to
///   the model (not to the world), the normal turns with each sigma point's hypothesis, as
///   in ICP's point-to-plane error, so the rotation is observed through the tilt of a face.
///   The sign of `n` cancels: a row and its innovation flip together, and `G`, `g` and
///   `nu^T R^-1 nu` are products of the two.
///
/// * `Surface { neighbours, patch }`: the plane row of a surface match. Each model point
///   stands for a disc of its tangent plane, of radius `rho = patch` x the model's mean
///   spacing. Among the `neighbours` nearest model points of `sigma_0`'s query `q_0` the one
///   whose disc lies nearest is the match `c` (least `sqrt(p^2 + max(0, t - rho)^2)`, `p` the
///   distance from the plane and `t` along it; the nearest point on ties), and every sigma
///   point measures its distance from that one plane: `h_i = n_c . (m_c - q_i)`, observed as
///   0.
///   `Plane`'s nearest point is often across an edge from the scene point (on a face sampled
///   at spacing `s`, scene points within about `s / 2` of an edge), and its plane is then not
///   the one the point lies on: at the true pose those rows are off by up to `s / 2`, which
///   pushes a pose along the directions the view constrains weakly (a box top's in-plane
///   slide) and makes the cost bumpy there. A scene point on the surface has some of its
///   nearest model points on its own face, whose plane passes through it, so this picks the
///   face it lies on. The disc keeps a far neighbour's plane from being picked only because it
///   is tilted through the point (on a curved part, whose tangent planes fan out, an
///   unbounded plane would absorb an offset of about `t^2 / radius`). With one plane per
///   point fixed at `sigma_0`, `h_i` is linear in the scene point's model-frame position (no
///   search at the other sigma points). `neighbours` lies in `[1, MAX_SURFACE_NEIGHBOURS]`
///   and `patch` is at least 0; `neighbours = 1` or `patch = 0` is `Plane`'s match with a
///   fixed plane, and an infinite `patch` picks the plane passing nearest. With
///   `sigma_matches` each sigma point takes its own match by the same rule instead,
///   `h_i = n_c . (m_{c_i} - q_i)` along `sigma_0`'s normal, as `Plane` does with nearest
///   points (12 more searches per point).
///
/// The per-point variance is the same in `Point`, `Plane` and `Surface` (`point_variance`), and
/// tactile contacts get the surface's or plane's rows too in the modes that have them (a
/// contact point lies on the surface; where on the surface the model was sampled says nothing
/// about the pose). Gating, the inlier fraction and the mean residual use the point distance
/// in every mode.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum MeasurementKind {
    /// Point to local surface: 1 row per inlier, the distance from a quadric fitted to the
    /// match's neighbourhood.
    #[default]
    Quadric,
    /// Point to point: 3 rows per inlier (paper eq. 12).
    Point,
    /// Point to plane: 1 row per inlier, along the model normal.
    Plane,
    /// Point to the nearest patch of tangent plane among the `neighbours` nearest model
    /// points.
    Surface {
        /// Nearest model points whose patches are tried, in `[1, MAX_SURFACE_NEIGHBOURS]`.
        neighbours: usize,
        /// Radius of a model point's patch in model mean spacings, `>= 0` (`inf` allowed).
        patch: f64,
        /// Each sigma point matches by the same rule on its own (`h_i = n_c . (m_{c_i} -
        /// q_i)`, as `Plane` does with the nearest points) instead of keeping `c`.
        sigma_matches: bool,
    },
}

/// Largest `neighbours` of [`MeasurementKind::Surface`].
pub const MAX_SURFACE_NEIGHBOURS: usize = 64;

/// Degrees of freedom of the Student's t weight of [`MeasurementKind::Quadric`]'s rows: a row
/// at 1, 3 and 10 of its standard deviations keeps 1, 0.27 and 0.03 of its information (2 was
/// more accurate than 4 and 8 with 10-30 % outliers within the gate, BENCHMARKS.md).
pub const ROBUST_DOF: f64 = 2.0;

/// A direction of the last update whose posterior variance is above this fraction of its
/// predicted variance is reported as weakly constrained ([`PoseEstimate::weak_directions`]):
/// the frame's data removed less than half of what was not known before it.
pub const WEAK_VARIANCE_RATIO: f64 = 0.5;

impl Default for TrackerConfig {
    /// Tuned on the seeded partial-cloud benchmark (BENCHMARKS.md, "Tracker"): `Q` of 3 mm and
    /// 0.03 rad per frame, 1 mm sensor noise, 2 cm gate, tactile 1 mm / 1 cm, 3 iterations
    /// (on moving partial clouds 3 iterations cut the rotation error ~5x against 1), an exact
    /// grid of 5 mm cells (fastest for models of ~2000 points; 2-3 mm for ~20,000).
    fn default() -> Self {
        Self {
            ukf: UkfParams::default(),
            process_noise: diag6(0.003, 0.03),
            sensor_sigma: 0.001,
            gate: 0.02,
            tactile_sigma: 0.001,
            tactile_gate: 0.01,
            iterations: 3,
            step_tolerance: DEFAULT_STEP_TOLERANCE,
            point_first: false,
            min_inlier_fraction: 0.3,
            lost_after: 3,
            lost_translation_variance: 0.05 * 0.05,
            lost_rotation_variance: 0.5 * 0.5,
            search: SearchKind::Grid { cell: 0.005 },
            measurement: MeasurementKind::Quadric,
        }
    }
}

/// `diag(st^2 I3, sr^2 I3)`: translation std `st` (m), rotation std `sr` (rad).
pub fn diag6(st: f64, sr: f64) -> Matrix6<f64> {
    let (a, b) = (st * st, sr * sr);
    Matrix6::from_diagonal(&nalgebra::Vector6::new(a, a, a, b, b, b))
}

/// Largest variance (m^2 or rad^2) a covariance given to the tracker may hold: a 1 km
/// translation or 1000 rad rotation standard deviation, far beyond any use. Larger ones push
/// the sigma points so far that the residuals overflow (1e300 did), and refusing them here
/// names the argument instead of failing inside a later update.
pub const MAX_VARIANCE: f64 = 1e6;

/// [`TrackerConfig::step_tolerance`] by default: a tenth of the default sensor sigma, chosen
/// on the tracker accuracy benchmark's development seeds (BENCHMARKS.md, "Tracker").
pub const DEFAULT_STEP_TOLERANCE: f64 = 1e-4;

/// The camera points of [`TrackerConfig::point_first`]'s point-row iteration: every `k`-th of
/// the frame's, `k` the least stride that leaves at most this many.
pub const POINT_FIRST_POINTS: usize = 500;

/// Most linearisations per update ([`TrackerConfig::iterations`]): 3 is the default and more
/// than a few gain nothing (BENCHMARKS.md); a huge count would hang the caller.
pub const MAX_ITERATIONS: usize = 1000;

/// [`ukf::check_covariance`] (finite, symmetric, positive definite) and every entry at most
/// [`MAX_VARIANCE`] in magnitude.
pub fn check_covariance(p: &Matrix6<f64>, arg: &'static str) -> Result<()> {
    ukf::check_covariance(p, arg)?;
    let largest = p.amax();
    if largest > MAX_VARIANCE {
        return Err(Error::Invalid {
            arg,
            message: format!(
                "entries must be <= {MAX_VARIANCE:e} (m^2, rad^2) in magnitude (got {largest:e})"
            ),
        });
    }
    Ok(())
}

fn positive(arg: &'static str, v: f64) -> Result<()> {
    if !v.is_finite() {
        return Err(Error::NonFinite { arg });
    }
    if v <= 0.0 {
        return Err(Error::Invalid {
            arg,
            message: format!("must be > 0 (got {v})"),
        });
    }
    Ok(())
}

impl TrackerConfig {
    /// Checks every value; the error names the offending field.
    pub fn validate(&self) -> Result<()> {
        SigmaWeights::new(&self.ukf, 6)?;
        check_covariance(&self.process_noise, "process_noise")?;
        positive("sensor_sigma", self.sensor_sigma)?;
        positive("gate", self.gate)?;
        positive("tactile_sigma", self.tactile_sigma)?;
        positive("tactile_gate", self.tactile_gate)?;
        for (arg, v) in [
            ("lost_translation_variance", self.lost_translation_variance),
            ("lost_rotation_variance", self.lost_rotation_variance),
        ] {
            positive(arg, v)?;
            if v > MAX_VARIANCE {
                return Err(Error::Invalid {
                    arg,
                    message: format!("must be <= {MAX_VARIANCE:e} (got {v:e})"),
                });
            }
        }
        if !(1..=MAX_ITERATIONS).contains(&self.iterations) {
            return Err(Error::Invalid {
                arg: "iterations",
                message: format!("must be in [1, {MAX_ITERATIONS}] (got {})", self.iterations),
            });
        }
        if !(self.step_tolerance.is_finite() && self.step_tolerance >= 0.0) {
            return Err(Error::Invalid {
                arg: "step_tolerance",
                message: format!("must be finite and >= 0 (got {})", self.step_tolerance),
            });
        }
        if self.lost_after == 0 {
            return Err(Error::Invalid {
                arg: "lost_after",
                message: "must be >= 1".into(),
            });
        }
        if let MeasurementKind::Surface {
            neighbours, patch, ..
        } = self.measurement
        {
            if !(1..=MAX_SURFACE_NEIGHBOURS).contains(&neighbours) {
                return Err(Error::Invalid {
                    arg: "surface_neighbours",
                    message: format!("must be in [1, {MAX_SURFACE_NEIGHBOURS}] (got {neighbours})"),
                });
            }
            if patch.is_nan() || patch < 0.0 {
                return Err(Error::Invalid {
                    arg: "surface_patch",
                    message: format!("must be >= 0 (got {patch})"),
                });
            }
        }
        if !(0.0..=1.0).contains(&self.min_inlier_fraction) {
            return Err(Error::Invalid {
                arg: "min_inlier_fraction",
                message: format!("must be in [0, 1] (got {})", self.min_inlier_fraction),
            });
        }
        Ok(())
    }
}

/// The filter's answer after one frame.
#[derive(Debug, Clone, PartialEq)]
pub struct PoseEstimate {
    /// Posterior pose `world_T_part`.
    pub world_T_part: SE3,
    /// Posterior covariance (6x6, right tangent at the pose, `(v, w)` order).
    pub covariance: Matrix6<f64>,
    /// Inliers (camera and tactile) over all points given, at the last linearisation (0 if none).
    pub inlier_fraction: f64,
    /// Mean distance of the inliers to their matched model points at the last linearisation (m).
    pub mean_residual: f64,
    /// NIS over its dimension (3 rows per inlier in point mode, else 1) at the last
    /// linearisation; not a loss test.
    pub nis: f64,
    /// What the frame's measurements told the filter: `P+^-1 - P-^-1` (6x6, `(v, w)`, the
    /// information matrix of the update, as small_gicp's `H`); zero without an update.
    pub information: Matrix6<f64>,
    /// An orthonormal basis `x` (unit tangent directions, `(v, w)`, right tangent at the pose so
    /// `v` in the part frame) of the directions along which the frame's measurements removed
    /// less than half of the predicted variance of the component `x . xi` of the state
    /// ([`WEAK_VARIANCE_RATIO`]), weakest first: what this view (and touch) could not see, e.g.
    /// a slab's slide along its only visible face, or a cylinder's turn about its axis (see
    /// `degeneracy` in the source). All six axes when no update happened.
    pub weak_directions: Vec<nalgebra::Vector6<f64>>,
    /// The track is lost (its measurements are ignored until it is re-acquired).
    pub lost: bool,
    /// Camera points used.
    pub inliers: usize,
    /// Tactile points used.
    pub tactile_inliers: usize,
    /// Linearisations run (0 when no update happened).
    pub iterations: usize,
}

/// One part's tracker: model index (built once, model frame; trackers of one model may share
/// it, [`Tracker::with_index`]), state and track status.
#[derive(Debug, Clone)]
pub struct Tracker {
    index: Arc<ModelIndex>,
    /// Axis-aligned bounds of the model (model frame): a cheap outlier test before a search.
    lo: Vector3<f64>,
    hi: Vector3<f64>,
    /// Largest distance of a model point from the part's origin: a step `(v, w)` moves every
    /// model point by at most `|v| + |w| radius` (to first order).
    radius: f64,
    spacing: f64,
    config: TrackerConfig,
    weights: SigmaWeights,
    pose: SE3,
    covariance: Matrix6<f64>,
    lost: bool,
    low_frames: usize,
    last: Option<PoseEstimate>,
    /// Unit normals given with the model (plane mode, [`Tracker::with_normals`]); `None`: the
    /// index's PCA normals.
    normals: Option<Vec<[f64; 3]>>,
    /// The model's local surfaces, one per model point ([`MeasurementKind::Quadric`]; empty in
    /// the other modes).
    patches: Vec<quadric::Patch>,
}

/// Per-point measurement variance `r = sigma^2 + s^2 / 12` (docs/architecture.md, "Measurement
/// noise"): a nearest-neighbour residual is quantised by the model spacing `s` (the variance of
/// a uniform error over a cell of side `s`), whatever the sensor.
pub fn point_variance(sigma: f64, spacing: f64) -> f64 {
    sigma * sigma + spacing * spacing / 12.0
}

/// What the gating at one iterate found.
#[derive(Debug, Clone, Copy, Default)]
struct GateStats {
    camera: usize,
    tactile: usize,
    residual_sum: f64,
}

impl Tracker {
    /// A tracker for `model_points` (part frame) at `world_T_part`, initial covariance `P0`.
    pub fn new(
        model_points: &[[f64; 3]],
        world_T_part: SE3,
        covariance: Matrix6<f64>,
        config: TrackerConfig,
    ) -> Result<Self> {
        Self::build(model_points, None, world_T_part, covariance, config)
    }

    /// [`Tracker::new`] with checked unit `normals` (one per model point) or the PCA ones.
    fn build(
        model_points: &[[f64; 3]],
        normals: Option<Vec<[f64; 3]>>,
        world_T_part: SE3,
        covariance: Matrix6<f64>,
        config: TrackerConfig,
    ) -> Result<Self> {
        config.validate()?;
        check_covariance(&covariance, "covariance")?;
        if model_points.is_empty() {
            return Err(Error::Empty {
                arg: "model_points",
            });
        }
        if model_points.iter().flatten().any(|v| !v.is_finite()) {
            return Err(Error::NonFinite {
                arg: "model_points",
            });
        }
        // The grid reaches a gate beyond the model, where the sigma points' queries land.
        let margin = config.gate.max(config.tactile_gate);
        let index = ModelIndex::build_with_margin(model_points, &config.search, margin).map_err(
            |e| match e {
                Error::Invalid {
                    arg: "points",
                    message,
                } => Error::Invalid {
                    arg: "model_points",
                    message,
                },
                // Too large a grid: name the gate when it, not the cell, makes it so.
                Error::Invalid {
                    arg: "cell",
                    message,
                } if grid_fits_without_margin(model_points, &config.search) => Error::Invalid {
                    arg: if config.gate >= config.tactile_gate {
                        "gate"
                    } else {
                        "tactile_gate"
                    },
                    message: format!(
                        "{margin:e} m: the grid must reach one gate beyond the model (extent \
                         {:.3e} m): {message}; or use a smaller gate",
                        extent(model_points)
                    ),
                },
                other => other,
            },
        )?;
        Self::assemble(Arc::new(index), normals, world_T_part, covariance, config)
    }

    /// A tracker that searches `index`, an index of its model built once (e.g. shared by the
    /// trackers of one model's several settings, whose builds would otherwise repeat the same
    /// kd-tree, spacing and PCA normals); `normals` as [`Tracker::with_normals`]' (`None`: the
    /// index's PCA normals, computed once for all who share it). The same tracker as
    /// [`Tracker::new`] on the index's points, whose results it gives bit for bit.
    ///
    /// Errors: as [`Tracker::with_normals`], and an index of another [`SearchKind`] than
    /// `config.search` ([`Error::Invalid`] naming `index`). A grid index should reach the
    /// gates beyond the model (as [`Tracker::new`] builds it): one that does not is still
    /// exact, only slower.
    pub fn with_index(
        index: Arc<ModelIndex>,
        normals: Option<&[[f64; 3]]>,
        world_T_part: SE3,
        covariance: Matrix6<f64>,
        config: TrackerConfig,
    ) -> Result<Self> {
        config.validate()?;
        check_covariance(&covariance, "covariance")?;
        if index.kind() != config.search {
            return Err(Error::Invalid {
                arg: "index",
                message: format!(
                    "is a {:?} index, the config's search is {:?}",
                    index.kind(),
                    config.search
                ),
            });
        }
        let normals = normals
            .map(|n| model::unit_normals(n, index.points().len()))
            .transpose()?;
        Self::assemble(index, normals, world_T_part, covariance, config)
    }

    /// The tracker on a built `index` (checked settings and normals).
    fn assemble(
        index: Arc<ModelIndex>,
        normals: Option<Vec<[f64; 3]>>,
        world_T_part: SE3,
        covariance: Matrix6<f64>,
        config: TrackerConfig,
    ) -> Result<Self> {
        let mut lo = Vector3::repeat(f64::INFINITY);
        let mut hi = Vector3::repeat(f64::NEG_INFINITY);
        let mut radius: f64 = 0.0;
        for p in index.points() {
            let v = Vector3::new(p[0], p[1], p[2]);
            lo = lo.inf(&v);
            hi = hi.sup(&v);
            radius = radius.max(v.norm());
        }
        let spacing = index.mean_spacing();
        let patches = match config.measurement {
            MeasurementKind::Quadric => quadric::fit(&index, normals.as_deref()),
            _ => Vec::new(),
        };
        if matches!(
            config.measurement,
            MeasurementKind::Plane | MeasurementKind::Surface { .. }
        ) && normals.is_none()
        {
            // Once, here, rather than in the first update.
            index.normals();
        }
        let weights = SigmaWeights::new(&config.ukf, 6)?;
        Ok(Self {
            index,
            lo,
            hi,
            radius,
            spacing,
            config,
            weights,
            pose: world_T_part,
            covariance,
            lost: false,
            low_frames: 0,
            last: None,
            normals,
            patches,
        })
    }

    /// The current pose `world_T_part`.
    pub fn pose(&self) -> &SE3 {
        &self.pose
    }
    /// The current covariance.
    pub fn covariance(&self) -> &Matrix6<f64> {
        &self.covariance
    }
    /// Whether the track is lost.
    pub fn is_lost(&self) -> bool {
        self.lost
    }
    /// The settings.
    pub fn config(&self) -> &TrackerConfig {
        &self.config
    }
    /// The model points (part frame).
    pub fn model_points(&self) -> &[[f64; 3]] {
        self.index.points()
    }
    /// Mean nearest-neighbour spacing `s` of the model (m).
    pub fn spacing(&self) -> f64 {
        self.spacing
    }
    /// The estimate of the last frame (`None` before the first).
    pub fn last_estimate(&self) -> Option<&PoseEstimate> {
        self.last.as_ref()
    }

    /// Replaces the state (e.g. after an external re-initialisation); the track is found.
    pub fn reset(&mut self, world_T_part: SE3, covariance: Matrix6<f64>) -> Result<()> {
        check_covariance(&covariance, "covariance")?;
        self.pose = world_T_part;
        self.covariance = covariance;
        self.lost = false;
        self.low_frames = 0;
        Ok(())
    }

    /// Whether a model-frame query can be within `gate` of the model (bounding-box test).
    #[inline]
    fn near_box(&self, q: &[f64; 3], gate: f64) -> bool {
        (0..3).all(|k| q[k] >= self.lo[k] - gate && q[k] <= self.hi[k] + gate)
    }

    /// Distance from a world point to the model at `pose`, if within `gate` (else `None`).
    pub(crate) fn distance_within(&self, pose_inv: &SE3, p: &[f64; 3], gate: f64) -> Option<f64> {
        let q = pose_inv.act(&Vector3::new(p[0], p[1], p[2]));
        let q = [q.x, q.y, q.z];
        if !self.near_box(&q, gate) {
            return None;
        }
        self.index
            .nearest_within(&q, gate * gate)
            .map(|nn| nn.dist_sq.sqrt())
    }

    /// A frame with no measurement (occluded): time passes, `P` grows (paper eqs. 3-6).
    ///
    /// `X- = u X` for a known world-frame increment `u = world_T_world'`; the right-tangent
    /// covariance is unchanged by a left factor (`u X Exp(xi) = (u X) Exp(xi)`, the adjoint is
    /// the identity on this side), so `P- = P + Q` exactly. While lost, variances are capped.
    pub fn predict(&mut self, increment: Option<&SE3>) {
        if let Some(u) = increment {
            self.pose = u.compose(&self.pose);
        }
        self.covariance = ukf::symmetrise(&(self.covariance + self.config.process_noise));
        if self.lost {
            self.cap_covariance();
        }
    }

    /// Scales rows and columns whose variance exceeds the cap (keeps `P` positive definite).
    fn cap_covariance(&mut self) {
        let caps = [
            self.config.lost_translation_variance,
            self.config.lost_rotation_variance,
        ];
        let mut scale = [1.0; 6];
        for (i, s) in scale.iter_mut().enumerate() {
            let v = self.covariance[(i, i)];
            let cap = caps[i / 3];
            if v > cap {
                *s = (cap / v).sqrt();
            }
        }
        for i in 0..6 {
            for j in 0..6 {
                self.covariance[(i, j)] *= scale[i] * scale[j];
            }
        }
    }

    /// One whole filter step for a new frame: [`Tracker::predict`] then [`Tracker::correct`].
    pub fn update(
        &mut self,
        scene_points: &[[f64; 3]],
        tactile_points: &[[f64; 3]],
        increment: Option<&SE3>,
    ) -> Result<PoseEstimate> {
        check_points(scene_points, "scene_points")?;
        check_points(tactile_points, "tactile_points")?;
        self.predict(increment);
        self.correct_checked(scene_points, tactile_points)
    }

    /// The measurement update alone, on the current (predicted) state.
    pub fn correct(
        &mut self,
        scene_points: &[[f64; 3]],
        tactile_points: &[[f64; 3]],
    ) -> Result<PoseEstimate> {
        check_points(scene_points, "scene_points")?;
        check_points(tactile_points, "tactile_points")?;
        self.correct_checked(scene_points, tactile_points)
    }

    /// Lost and found (docs/architecture.md, "Lost and found"): a lost track only re-acquires when
    /// at least `f_min` of the points lie within the gate of its prediction; a found track is
    /// updated with whatever inliers it has and counts its low frames.
    fn correct_checked(
        &mut self,
        scene_points: &[[f64; 3]],
        tactile_points: &[[f64; 3]],
    ) -> Result<PoseEstimate> {
        let total = scene_points.len() + tactile_points.len();
        let f_min = self.config.min_inlier_fraction;
        if self.lost {
            let inv = self.pose.inverse();
            let near = scene_points
                .iter()
                .filter(|p| self.distance_within(&inv, p, self.config.gate).is_some())
                .count()
                + tactile_points
                    .iter()
                    .filter(|p| {
                        self.distance_within(&inv, p, self.config.tactile_gate)
                            .is_some()
                    })
                    .count();
            let fraction = if total == 0 {
                0.0
            } else {
                near as f64 / total as f64
            };
            if near == 0 || fraction < f_min {
                return Ok(self.record(fraction, 0.0, 0.0, GateStats::default(), 0));
            }
            self.lost = false;
            self.low_frames = 0;
        }
        let mut stats = GateStats::default();
        let predicted = self.covariance;
        let outcome = self.measurement_update(scene_points, tactile_points, &mut stats)?;
        let used = stats.camera + stats.tactile;
        let fraction = if total == 0 {
            0.0
        } else {
            used as f64 / total as f64
        };
        if outcome.iterations > 0 {
            self.pose = outcome.x;
            self.covariance = outcome.p;
        }
        if fraction < f_min {
            self.low_frames += 1;
            if self.low_frames >= self.config.lost_after {
                self.lost = true;
            }
        } else {
            self.low_frames = 0;
        }
        let mean_residual = if used == 0 {
            0.0
        } else {
            stats.residual_sum / used as f64
        };
        let nis = if outcome.dim == 0 {
            0.0
        } else {
            outcome.nis / outcome.dim as f64
        };
        let mut est = self.record(fraction, mean_residual, nis, stats, outcome.iterations);
        if outcome.iterations > 0 {
            (est.information, est.weak_directions) = degeneracy(&predicted, &outcome.p);
            self.last = Some(est.clone());
        }
        Ok(est)
    }

    /// The estimate of a frame without an update's information (every direction weak).
    fn record(
        &mut self,
        inlier_fraction: f64,
        mean_residual: f64,
        nis: f64,
        stats: GateStats,
        iterations: usize,
    ) -> PoseEstimate {
        let est = PoseEstimate {
            world_T_part: self.pose,
            covariance: self.covariance,
            inlier_fraction,
            mean_residual,
            nis,
            information: Matrix6::zeros(),
            weak_directions: (0..6)
                .map(nalgebra::Vector6::ith_axis)
                .map(|a| *a)
                .collect(),
            lost: self.lost,
            inliers: stats.camera,
            tactile_inliers: stats.tactile,
            iterations,
        };
        self.last = Some(est.clone());
        est
    }

    /// The iterated update with the correspondence measurement model (paper eq. 12).
    fn measurement_update(
        &self,
        scene_points: &[[f64; 3]],
        tactile_points: &[[f64; 3]],
        stats: &mut GateStats,
    ) -> Result<ukf::UpdateOutcome<SE3, 6>> {
        let mut iteration = 0;
        let mut coarse: Option<Vec<[f64; 3]>> = None;
        let mut inliers = Inliers::default();
        let (tolerance, radius) = (self.config.step_tolerance, self.radius);
        // The point rows of `point_first` only move the iterate: never the converged one.
        let mut tested = 0;
        let converged = |step: &nalgebra::Vector6<f64>| {
            tested += 1;
            let first_point = tested == 1 && self.rows_at(0) != self.config.measurement;
            !first_point
                && step.fixed_rows::<3>(0).norm() + step.fixed_rows::<3>(3).norm() * radius
                    < tolerance
        };
        iterated_update(
            &self.pose,
            &self.covariance,
            &self.weights,
            self.config.iterations,
            converged,
            |sp: &SigmaPoints<SE3, 6>| {
                let kind = self.rows_at(iteration);
                iteration += 1;
                // The surface rows' own share of the model's error comes with each row
                // (quadric_rows).
                let spacing = match kind {
                    MeasurementKind::Quadric => 0.0,
                    _ => self.spacing,
                };
                let r_camera = point_variance(self.config.sensor_sigma, spacing);
                let r_tactile = point_variance(self.config.tactile_sigma, spacing);
                // The point rows only bring the iterate within reach: a subsample does that.
                let scene = if kind == self.config.measurement {
                    scene_points
                } else {
                    coarse.get_or_insert_with(|| {
                        let stride = scene_points.len().div_ceil(POINT_FIRST_POINTS).max(1);
                        scene_points.iter().step_by(stride).copied().collect()
                    })
                };
                *stats = self.gate(
                    sp,
                    scene,
                    tactile_points,
                    [r_camera, r_tactile],
                    &mut inliers,
                );
                if inliers.points.is_empty() {
                    return Ok(None);
                }
                Ok(Some(self.innovation(sp, &inliers, kind)))
            },
        )
    }

    /// The rows of the update's linearisation `iteration` (from 0). With
    /// [`MeasurementKind::Quadric`], [`TrackerConfig::point_first`] and more than one
    /// iteration, the first takes
    /// [`MeasurementKind::Point`]'s rows, to move the iterate only: a quadric row is linear
    /// about its match at `sigma_0`, so the update sees a slide along a surface only as far as
    /// that match's patch reaches (about two spacings), while a point row re-matches at every
    /// sigma point and so sees the model's outline anywhere within the prior's spread. A knife's
    /// blade sliding 9 cm a frame out of its handle, its length in view, was otherwise left
    /// behind by 50-80 cm after ten frames. The quadric rows of the later iterations, at the
    /// iterate that the point rows found, give the estimate and its covariance (the iterated
    /// form uses the last linearisation alone, [`crate::ukf::iterated_update`]).
    fn rows_at(&self, iteration: usize) -> MeasurementKind {
        match self.config.measurement {
            MeasurementKind::Quadric
                if iteration == 0 && self.config.iterations > 1 && self.config.point_first =>
            {
                MeasurementKind::Point
            }
            kind => kind,
        }
    }

    /// The inlier set at one iterate, fixed from `sigma_0` (its current value): every sigma
    /// point then matches the same points, so all `h_i` have the same length.
    fn gate(
        &self,
        sp: &SigmaPoints<SE3, 6>,
        scene_points: &[[f64; 3]],
        tactile_points: &[[f64; 3]],
        variances: [f64; 2],
        out: &mut Inliers,
    ) -> GateStats {
        out.clear();
        let mut stats = GateStats::default();
        let inv0 = sp.points[0].inverse();
        let order = self.locality();
        let mut found = Vec::new();
        for (set, gate, r, is_tactile) in [
            (scene_points, self.config.gate, variances[0], false),
            (tactile_points, self.config.tactile_gate, variances[1], true),
        ] {
            for p in set {
                let q = inv0.act(&Vector3::new(p[0], p[1], p[2]));
                let q = [q.x, q.y, q.z];
                if !self.near_box(&q, gate) {
                    continue;
                }
                // The gated query stops early on outliers (no exact distance needed).
                if let Some(nn) = self.index.nearest_within(&q, gate * gate) {
                    stats.residual_sum += nn.dist_sq.sqrt();
                    out.points.push(*p);
                    out.variance.push(r);
                    out.matched0.push(match self.config.measurement {
                        MeasurementKind::Surface {
                            neighbours, patch, ..
                        } if neighbours > 1 && patch > 0.0 => {
                            self.surface_match(&q, neighbours, patch * self.spacing, &mut found)
                        }
                        _ => nn.index,
                    });
                    out.keys.push(order.key(&q));
                    if is_tactile {
                        stats.tactile += 1;
                    } else {
                        stats.camera += 1;
                    }
                }
            }
        }
        stats
    }

    /// [`MeasurementKind::Surface`]'s match of the model-frame query `q`: of its `k` nearest
    /// model points, the one whose disc of radius `rho` in its tangent plane lies nearest to
    /// `q` (the nearest point on ties). `found` is scratch space.
    fn surface_match(
        &self,
        q: &[f64; 3],
        k: usize,
        rho: f64,
        found: &mut Vec<(f64, u32)>,
    ) -> usize {
        self.index.k_nearest(q, k, found);
        let (model, normals) = (self.index.points(), self.plane_normals());
        let mut best = (f64::INFINITY, found[0].1 as usize);
        for &(dist_sq, c) in found.iter() {
            let (m, n) = (&model[c as usize], &normals[c as usize]);
            let p = n[0] * (q[0] - m[0]) + n[1] * (q[1] - m[1]) + n[2] * (q[2] - m[2]);
            // squared distance from the disc: across the plane, and along it beyond rho
            let along = (dist_sq - p * p).max(0.0).sqrt();
            let d = p * p + (along - rho).max(0.0).powi(2);
            if d < best.0 {
                best = (d, c as usize);
            }
        }
        best.1
    }

    /// The locality order of this model's queries (see [`Locality`]).
    fn locality(&self) -> Locality {
        let margin = self.config.gate.max(self.config.tactile_gate);
        let origin = self.lo - Vector3::repeat(margin);
        let side = (self.hi - self.lo).max() + 2.0 * margin;
        Locality {
            origin: [origin.x, origin.y, origin.z],
            scale: if side > 0.0 {
                LOCALITY_BLOCKS as f64 / side
            } else {
                0.0
            },
        }
    }

    /// The [`ukf::Innovation`] sums of the correspondence measurement at the sigma points,
    /// accumulated point by point: for each inlier its 13 matches (the one of `sigma_0` from
    /// the gating, 12 searches) and its rows of residuals `d_i = h_i - y`, whose moments give
    /// `G`, `g` and `nu^T R^-1 nu` ([`Sums`]). No n x 13 matrix is formed. The searches come
    /// first, point after point in the [`Locality`] order ([`Tracker::matches`]): the 12
    /// queries of a point, a few millimetres apart, and those of the points searched before it
    /// hit the same grid cells while they are in cache.
    ///
    /// [`MeasurementKind::Point`] (paper eq. 12): 3 rows per point, `d_i = sigma_i m_{c_i} - s`
    /// (world frame, centred on the scene point so no world-scale coordinate is subtracted from
    /// another). [`MeasurementKind::Plane`]: 1 row per point, see [`MeasurementKind`].
    fn innovation(
        &self,
        sp: &SigmaPoints<SE3, 6>,
        inliers: &Inliers,
        kind: MeasurementKind,
    ) -> ukf::Innovation {
        let model = self.index.points();
        // Each sigma point as (R, t) and its inverse (R^T, -R^T t), row-major arrays.
        let inv: Vec<Rigid> = sp.points.iter().map(|x| rigid(&x.inverse())).collect();
        let matches = match kind {
            // one fixed surface or plane per point: no search at the other sigma points
            MeasurementKind::Quadric
            | MeasurementKind::Surface {
                sigma_matches: false,
                ..
            } => Vec::new(),
            _ => self.matches(&inv, inliers, kind),
        };
        let mut acc = Sums::new();
        let inv_sd: Vec<f64> = inliers.variance.iter().map(|r| 1.0 / r.sqrt()).collect();
        let points = inliers
            .points
            .iter()
            .zip(&inv_sd)
            .zip(&inliers.matched0)
            .zip(matches.chunks_exact(S - 1));
        match kind {
            MeasurementKind::Quadric => self.quadric_rows(&inv, inliers, &mut acc),
            MeasurementKind::Point => {
                let fwd: Vec<Rigid> = sp.points.iter().map(rigid).collect();
                // d[k][i]: coordinate k of d_i.
                let mut d = [[0.0f64; S]; 3];
                for (((s, &w), &c0), found) in points {
                    for i in 0..S {
                        let c = if i == 0 { c0 } else { found[i - 1] as usize };
                        let h = apply(&fwd[i], &model[c]);
                        for k in 0..3 {
                            d[k][i] = h[k] - s[k];
                        }
                    }
                    for dk in &d {
                        acc.push(dk, w);
                    }
                }
            }
            MeasurementKind::Plane
            | MeasurementKind::Surface {
                sigma_matches: true,
                ..
            } => {
                let normals = self.plane_normals();
                let mut d = [0.0f64; S];
                for (((s, &w), &c0), found) in points {
                    let n = &normals[c0];
                    for (i, di) in d.iter_mut().enumerate() {
                        let q = apply(&inv[i], s);
                        let c = if i == 0 { c0 } else { found[i - 1] as usize };
                        let m = &model[c];
                        *di = n[0] * (m[0] - q[0]) + n[1] * (m[1] - q[1]) + n[2] * (m[2] - q[2]);
                    }
                    acc.push(&d, w);
                }
            }
            MeasurementKind::Surface {
                sigma_matches: false,
                ..
            } => {
                let normals = self.plane_normals();
                let mut d = [0.0f64; S];
                let rows = inliers.points.iter().zip(&inv_sd);
                for ((s, &w), &c) in rows.zip(&inliers.matched0) {
                    let (n, m) = (&normals[c], &model[c]);
                    for (di, x) in d.iter_mut().zip(&inv) {
                        let q = apply(x, s);
                        *di = n[0] * (m[0] - q[0]) + n[1] * (m[1] - q[1]) + n[2] * (m[2] - q[2]);
                    }
                    acc.push(&d, w);
                }
            }
        }
        acc.finish(&self.weights.wm)
    }

    /// [`MeasurementKind::Quadric`]'s rows, one per inlier: `d_i = h(sigma_i^-1 s)`, the signed
    /// distance from the local surface of the point's match at `sigma_0` ([`quadric::Patch`]),
    /// observed as 0. The row's variance is `r + g v + e^2`: the sensor's `r`, the patch's
    /// shared error `v` times the `g` inliers matched to the same model point (they share it,
    /// see [`quadric`]), and the square of how far `e` the point lies beyond the patch's
    /// support ([`quadric::Patch::beyond`]: a one-view model's edge with the face it lacks in
    /// view). A robust weight then divides it: Student's t with [`ROBUST_DOF`] degrees of
    /// freedom at the residual `d_0` of the iterate, `min(1, (nu + 1) / (nu + d_0^2 / r'))`, so
    /// that an outlier within the gate (clutter, a point of another part) moves the pose by its
    /// few sigma rather than by its distance (the iterations make this iteratively reweighted
    /// least squares).
    ///
    /// A point matched on the boundary of the model's sampled surface (a one-view model's open
    /// edge, [`quadric::Patch::outward`]) adds a second row, `o . (sigma_i^-1 s - m_c)` along
    /// the outward tangent `o`, observed as 0: where the surface ends is where the scene's
    /// surface ends, which a surface row cannot say (with only one face of a one-view model in
    /// view, it alone holds the slide along that face). Its variance is `r + (1 + g) s^2 / 12`:
    /// the point's place in its match's cell of the spacing `s`, and the match's own place
    /// short of the true edge, shared by the `g` points matched to it. A complete model has no
    /// such boundary.
    fn quadric_rows(&self, inv: &[Rigid], inliers: &Inliers, acc: &mut Sums) {
        let model = self.index.points();
        // A boundary row's match is one of the model's samples of the edge: `s^2 / 12` for where
        // the scene point falls in its cell, and the same for where the sample falls short of
        // the true edge, shared by the `g` points matched to it.
        let quantum = self.spacing * self.spacing / 12.0;
        let mut shared = vec![0u32; model.len()];
        for &c in &inliers.matched0 {
            shared[c] += 1;
        }
        let lanes = Lanes::new(inv);
        // The loop in the widest vector instructions this CPU has (AVX2 and FMA where present;
        // the wheel is built for baseline x86-64), with the same results.
        pulp::Arch::new().dispatch(QuadricRows {
            patches: &self.patches,
            model,
            lanes: &lanes,
            inliers,
            shared: &shared,
            quantum,
            acc,
        });
    }

    /// Each inlier's matches at the sigma points `1..S` (`S - 1` model indices per inlier, in
    /// inlier order), searched in the inliers' [`Locality`] order: consecutive points' queries
    /// then fall in the grid cells (or kd-tree leaves) the previous ones left in L1, while
    /// [`Tracker::innovation`] still sums the rows in inlier order (the same sums, bit for bit,
    /// whatever the order of the searches).
    fn matches(&self, inv: &[Rigid], inliers: &Inliers, kind: MeasurementKind) -> Vec<u32> {
        let mut out = vec![0u32; inliers.points.len() * (S - 1)];
        let surface = match kind {
            MeasurementKind::Surface {
                neighbours, patch, ..
            } if neighbours > 1 && patch > 0.0 => Some((neighbours, patch * self.spacing)),
            _ => None,
        };
        let mut found = Vec::new();
        for j in inliers.locality_order() {
            let j = j as usize;
            let s = &inliers.points[j];
            let row = &mut out[j * (S - 1)..(j + 1) * (S - 1)];
            for (m, x) in row.iter_mut().zip(&inv[1..]) {
                // Model indices fit a u32 (`ModelIndex::build` refuses more points).
                let q = apply(x, s);
                *m = match surface {
                    Some((k, rho)) => self.surface_match(&q, k, rho, &mut found) as u32,
                    None => self.index.nearest(&q).index as u32,
                };
            }
        }
        out
    }
}

/// The information `P+^-1 - P-^-1` of an update from the predicted covariance `P-` and the
/// posterior `P+`, and its weak directions ([`PoseEstimate::weak_directions`]).
///
/// With `P- = L L^T`, `S = L^-1 P+ L^-T` is the posterior in the prior's whitened coordinates:
/// its eigenvalues `lambda` are the posterior-to-prior variance ratios of the components
/// `x . xi` of the state along `x = L^-T u` (`u` its eigenvectors), which solve
/// `P+ x = lambda P- x`; unit-free, so translation and rotation are compared by what was known
/// of each. Those with `lambda` above [`WEAK_VARIANCE_RATIO`] span the weak subspace: every
/// direction in it has a ratio above it too (a weighted mean of theirs). The subspace's
/// basis is made canonical ([`axis_basis`]), so that equally unseen directions (a slab's two
/// slides and its turn) come out as the axes they are rather than as some mix of them. The
/// information is `L^-T (S^-1 - I) L^-1`, symmetric by construction.
fn degeneracy(
    predicted: &Matrix6<f64>,
    posterior: &Matrix6<f64>,
) -> (Matrix6<f64>, Vec<nalgebra::Vector6<f64>>) {
    let Some(chol) = ukf::symmetrise(predicted).cholesky() else {
        return (Matrix6::zeros(), Vec::new());
    };
    let Some(l_inv) = chol.l().try_inverse() else {
        return (Matrix6::zeros(), Vec::new());
    };
    let whitened = ukf::symmetrise(&(l_inv * posterior * l_inv.transpose()));
    let eig = nalgebra::SymmetricEigen::new(whitened);
    let mut weak = Vec::new();
    let mut gain = Matrix6::zeros();
    for k in 0..6 {
        let (ratio, u) = (eig.eigenvalues[k], eig.eigenvectors.column(k).into_owned());
        // 1 / ratio - 1 >= 0: a posterior never above the prior (the push-through form).
        gain += u * u.transpose() * (1.0 / ratio.max(f64::MIN_POSITIVE) - 1.0).max(0.0);
        if ratio > WEAK_VARIANCE_RATIO {
            weak.push(l_inv.transpose() * u);
        }
    }
    let information = ukf::symmetrise(&(l_inv.transpose() * gain * l_inv));
    let ratio = |x: &nalgebra::Vector6<f64>| {
        (x.transpose() * posterior * x)[0] / (x.transpose() * predicted * x)[0]
    };
    let mut basis = axis_basis(&weak);
    basis.sort_by(|a, b| ratio(b).total_cmp(&ratio(a)));
    (information, basis)
}

/// An orthonormal basis of the span of `vectors` (linearly independent), chosen axis by axis:
/// each next vector is the unit projection onto what is left of the span of the coordinate
/// axis the span holds most of (the lowest such axis on ties). A span that contains axes
/// returns them.
fn axis_basis(vectors: &[nalgebra::Vector6<f64>]) -> Vec<nalgebra::Vector6<f64>> {
    // The span's projector, from a Gram-Schmidt basis.
    let mut onb: Vec<nalgebra::Vector6<f64>> = Vec::new();
    for v in vectors {
        let mut w = v / v.norm();
        for b in &onb {
            w -= b * b.dot(&w);
        }
        let n = w.norm();
        if n > 1e-9 {
            onb.push(w / n);
        }
    }
    let mut projector: Matrix6<f64> = onb.iter().map(|b| b * b.transpose()).sum();
    let mut out = Vec::with_capacity(onb.len());
    for _ in 0..onb.len() {
        // the axis with the largest share in what is left (projector diagonal), lowest first
        let i = (0..6).fold(0, |best, i| {
            if projector[(i, i)] > projector[(best, best)] + 1e-12 {
                i
            } else {
                best
            }
        });
        let v = projector.column(i).into_owned();
        let v = v / v.norm();
        projector -= v * v.transpose();
        out.push(v);
    }
    out
}

/// `sqrt(w / r)`: the whitening of a row of variance `r` and residual `d0` at the iterate,
/// with the Student's t weight `w = min(1, (nu + 1) / (nu + d0^2 / r))` ([`ROBUST_DOF`]).
#[inline]
fn robust_inv_sd(d0: f64, r: f64) -> f64 {
    let w = ((ROBUST_DOF + 1.0) / (ROBUST_DOF + d0 * d0 / r)).min(1.0);
    (w / r).sqrt()
}

/// Sigma points of the SE(3) tracker (`2M + 1`, `M = 6`).
const S: usize = 13;

/// A pose as a row-major rotation and a translation.
type Rigid = ([[f64; 3]; 3], [f64; 3]);

/// The [`ukf::Innovation`] sums from the rows of the measurement, through their raw second
/// moments.
///
/// A row holds `d_i = h_i - y` at the 13 sigma points and its weight `w = r^-1/2`. Its row of
/// `Z` is `d - (Wm . d) 1 = C d` with the fixed `C = I - 1 Wm^T`, and its innovation is
/// `nu = y - y_hat = -Wm . d`. So with the moment matrix `D = sum w^2 d d^T` (13 x 13):
///
/// ```text
/// G = Z^T R^-1 Z = C D C^T,   g = Z^T R^-1 nu = -C D Wm,   nu^T R^-1 nu = Wm^T D Wm.
/// ```
///
/// Rows are only scaled and stored (no per-row mean, no centring), in blocks whose `D` share is
/// one matrix product (nalgebra hands it to `matrixmultiply`, SIMD kernels chosen at run time).
/// The `d_i` are residuals (millimetres, centred on the scene point), never world coordinates,
/// so forming `D` before centring loses nothing measurable (the tests hold `G` to 1e-9 of the
/// matrix form).
struct Sums {
    /// `BLOCK_ROWS` rows of `w d`, each 13 values and zero padding to `LANES`.
    block: [f64; LANES * BLOCK_ROWS],
    rows: usize,
    dim: usize,
    moments: DMatrix<f64>,
}

impl Sums {
    fn new() -> Self {
        Self {
            block: [0.0; LANES * BLOCK_ROWS],
            rows: 0,
            dim: 0,
            moments: DMatrix::zeros(LANES, LANES),
        }
    }

    /// One measurement row: `d_i = h_i - y` at each sigma point, `w = r^-1/2`.
    #[inline(always)]
    fn push(&mut self, d: &[f64; S], w: f64) {
        let row = &mut self.block[self.rows * LANES..self.rows * LANES + S];
        for (o, x) in row.iter_mut().zip(d) {
            *o = x * w;
        }
        self.rows += 1;
        self.dim += 1;
        if self.rows == BLOCK_ROWS {
            self.flush();
        }
    }

    /// One measurement row given as [`LANES`] values, the `S` of `d_i` and padding (ignored):
    /// `w = r^-1/2`.
    #[inline(always)]
    fn push_lanes(&mut self, d: &[f64; LANES], w: f64) {
        let row = &mut self.block[self.rows * LANES..(self.rows + 1) * LANES];
        for (i, (o, x)) in row.iter_mut().zip(d).enumerate() {
            *o = if i < S { x * w } else { 0.0 };
        }
        self.rows += 1;
        self.dim += 1;
        if self.rows == BLOCK_ROWS {
            self.flush();
        }
    }

    /// `D += B B^T` for the block `B` (`LANES` x rows, column-major: one column per row).
    fn flush(&mut self) {
        let n = self.rows;
        let data = &self.block[..n * LANES];
        let b = nalgebra::DMatrixView::from_slice(data, LANES, n);
        let bt = nalgebra::DMatrixView::from_slice_with_strides(data, n, LANES, LANES, 1);
        self.moments.gemm(1.0, &b, &bt, 1.0);
        self.rows = 0;
    }

    fn finish(mut self, wm: &[f64]) -> ukf::Innovation {
        if self.rows > 0 {
            self.flush();
        }
        let wm = DVector::from_column_slice(wm);
        let d = self.moments.view((0, 0), (S, S));
        let d_wm = d * &wm;
        // C = I - 1 Wm^T.
        let c = DMatrix::<f64>::identity(S, S) - DMatrix::from_element(S, 1, 1.0) * wm.transpose();
        let gram = &c * d * c.transpose();
        ukf::Innovation {
            // Symmetric in exact arithmetic; made so in rounding.
            gram: (&gram + gram.transpose()) * 0.5,
            proj: -(&c * &d_wm),
            nu_r_nu: wm.dot(&d_wm),
            dim: self.dim,
        }
    }
}

/// [`Tracker::quadric_rows`]'s loop over the inliers, as a [`pulp::WithSimd`] so that it is
/// compiled once per instruction set and the widest one present runs.
struct QuadricRows<'a> {
    patches: &'a [quadric::Patch],
    model: &'a [[f64; 3]],
    lanes: &'a Lanes,
    inliers: &'a Inliers,
    shared: &'a [u32],
    quantum: f64,
    acc: &'a mut Sums,
}

impl pulp::WithSimd for QuadricRows<'_> {
    type Output = ();

    #[inline(always)]
    fn with_simd<V: pulp::Simd>(self, _: V) {
        let Self {
            patches,
            model,
            lanes,
            inliers,
            shared,
            quantum,
            acc,
        } = self;
        let rows = inliers.points.iter().zip(&inliers.variance);
        for ((s, &r), &c) in rows.zip(&inliers.matched0) {
            let (patch, m) = (&patches[c], &model[c]);
            // q_i - m at every sigma point, a lane each (SIMD across the lanes).
            let q = lanes.offsets(s, m);
            let f = &patch.frame;
            let k = &patch.coef;
            let mut h = [0.0f64; LANES];
            for i in 0..LANES {
                let (x, y, z) = (q[0][i], q[1][i], q[2][i]);
                let a = f[0][0] * x + f[0][1] * y + f[0][2] * z;
                let b = f[1][0] * x + f[1][1] * y + f[1][2] * z;
                let n = f[2][0] * x + f[2][1] * y + f[2][2] * z;
                h[i] = k[0] + a * (k[1] + k[3] * a + k[4] * b) + b * (k[2] + k[5] * b) - n;
            }
            let beyond = patch.beyond(&[q[0][0], q[1][0], q[2][0]]);
            let g = f64::from(shared[c]);
            let r_height = r + g * patch.variance + beyond * beyond;
            acc.push_lanes(&h, robust_inv_sd(h[0], r_height));
            let o = &patch.outward;
            if o[0] != 0.0 || o[1] != 0.0 || o[2] != 0.0 {
                for (i, hi) in h.iter_mut().enumerate() {
                    *hi = o[0] * q[0][i] + o[1] * q[1][i] + o[2] * q[2][i];
                }
                acc.push_lanes(&h, robust_inv_sd(h[0], r + (1.0 + g) * quantum));
            }
        }
    }
}

/// The `S` inverse sigma poses of an iterate, structure of arrays: lane `i` of each rotation
/// entry and translation coordinate is sigma point `i`'s (lanes past `S` are zero), so that a
/// point's `S` transforms are a few vector operations across the lanes.
struct Lanes {
    r: [[[f64; LANES]; 3]; 3],
    t: [[f64; LANES]; 3],
}

impl Lanes {
    fn new(inv: &[Rigid]) -> Self {
        let mut out = Self {
            r: [[[0.0; LANES]; 3]; 3],
            t: [[0.0; LANES]; 3],
        };
        for (i, (r, t)) in inv.iter().enumerate() {
            for ((lanes, row), (lane_t, tk)) in out.r.iter_mut().zip(r).zip(out.t.iter_mut().zip(t))
            {
                for (lane, v) in lanes.iter_mut().zip(row) {
                    lane[i] = *v;
                }
                lane_t[i] = *tk;
            }
        }
        out
    }

    /// `sigma_i^-1 s - m`, coordinate `k` in row `k`, sigma point `i` in lane `i` (the same
    /// arithmetic, in the same order, as [`apply`] then the difference).
    #[inline(always)]
    fn offsets(&self, s: &[f64; 3], m: &[f64; 3]) -> [[f64; LANES]; 3] {
        let mut out = [[0.0; LANES]; 3];
        for (k, row) in out.iter_mut().enumerate() {
            let (r, t) = (&self.r[k], &self.t[k]);
            for i in 0..LANES {
                row[i] = (r[0][i] * s[0] + r[1][i] * s[1] + r[2][i] * s[2] + t[i]) - m[k];
            }
        }
        out
    }
}

/// Rows per block of [`Sums`] (32 KiB).
const BLOCK_ROWS: usize = 256;

/// Row width in [`Sums`]: 13 padded to a multiple of the 8 x 4 tiles of `matrixmultiply`'s
/// f64 kernel, which then needs no masked (edge) tiles: fewer instructions despite the padding.
const LANES: usize = 16;

/// The inliers of one iterate: world points, their variance `r` (the sensor's; plus the model
/// spacing's outside [`MeasurementKind::Quadric`]), their match at `sigma_0` and their
/// [`Locality`] key.
#[derive(Debug, Default)]
struct Inliers {
    points: Vec<[f64; 3]>,
    variance: Vec<f64>,
    matched0: Vec<usize>,
    keys: Vec<u16>,
}

impl Inliers {
    fn clear(&mut self) {
        self.points.clear();
        self.variance.clear();
        self.matched0.clear();
        self.keys.clear();
    }

    /// The inliers' positions sorted by key (a stable LSD radix sort, two passes of 8 bits).
    fn locality_order(&self) -> Vec<u32> {
        let n = self.keys.len();
        let mut order: Vec<u32> = (0..n as u32).collect();
        let mut next = vec![0u32; n];
        for shift in [0, 8] {
            let digit = |i: u32| usize::from(self.keys[i as usize] >> shift) & 0xFF;
            let mut start = [0usize; 256];
            for &i in &order {
                start[digit(i)] += 1;
            }
            let mut sum = 0;
            for c in start.iter_mut() {
                let k = *c;
                *c = sum;
                sum += k;
            }
            for &i in &order {
                let b = digit(i);
                next[start[b]] = i;
                start[b] += 1;
            }
            std::mem::swap(&mut order, &mut next);
        }
        order
    }
}

/// Blocks per axis of the [`Locality`] order (5 bits per axis: 15-bit Morton keys).
const LOCALITY_BLOCKS: usize = 32;

/// An order of model-frame queries in which consecutive ones are near each other: the Morton
/// (Z-order) code of the query's block in a 32^3 lattice over the model's bounding box plus a
/// gate. The inliers are matched in this order, so one point's 12 searches at the sigma points
/// find the grid cells (or kd-tree leaves) its predecessors just loaded, in L1 rather than L2.
#[derive(Debug, Clone, Copy)]
struct Locality {
    origin: [f64; 3],
    /// Blocks per metre.
    scale: f64,
}

impl Locality {
    #[inline]
    fn key(&self, q: &[f64; 3]) -> u16 {
        let mut key = 0u16;
        for (k, (&x, &o)) in q.iter().zip(&self.origin).enumerate() {
            // Saturating casts: outside the lattice (the tactile gate) goes to its border.
            let b = (((x - o) * self.scale) as usize).min(LOCALITY_BLOCKS - 1);
            key |= SPREAD[b] << k;
        }
        key
    }
}

/// `SPREAD[b]`: the 5 bits of `b` moved to bits 0, 3, 6, 9 and 12 (a Morton code's share).
const SPREAD: [u16; LOCALITY_BLOCKS] = {
    let mut t = [0u16; LOCALITY_BLOCKS];
    let mut b = 0;
    while b < LOCALITY_BLOCKS {
        let mut bit = 0;
        while bit < 5 {
            t[b] |= (((b >> bit) & 1) as u16) << (3 * bit);
            bit += 1;
        }
        b += 1;
    }
    t
};

/// A pose as a row-major rotation and a translation.
fn rigid(x: &SE3) -> Rigid {
    let r = x.rotation().matrix();
    let t = x.translation();
    (
        [
            [r[(0, 0)], r[(0, 1)], r[(0, 2)]],
            [r[(1, 0)], r[(1, 1)], r[(1, 2)]],
            [r[(2, 0)], r[(2, 1)], r[(2, 2)]],
        ],
        [t.x, t.y, t.z],
    )
}

#[inline(always)]
fn apply((r, t): &Rigid, p: &[f64; 3]) -> [f64; 3] {
    let f = |k: usize| r[k][0] * p[0] + r[k][1] * p[1] + r[k][2] * p[2] + t[k];
    [f(0), f(1), f(2)]
}

/// Whether the grid of `search` over `points` would fit the memory cap with its own margin
/// (3 cells or 5% of the extent, `nn::MARGIN_CELLS` / `MARGIN_FRACTION`), i.e. without the
/// tracker's gate: then a grid that does not fit is the gate's doing.
fn grid_fits_without_margin(points: &[[f64; 3]], search: &SearchKind) -> bool {
    let SearchKind::Grid { cell } = *search else {
        return false;
    };
    if !(cell.is_finite() && cell > 0.0) {
        return false;
    }
    let sides = sides(points);
    let ext = extent(points);
    let margin = (crate::nn::MARGIN_CELLS * cell).max(crate::nn::MARGIN_FRACTION * ext);
    let cells: f64 = sides
        .iter()
        .map(|side| ((side + 2.0 * margin) / cell).ceil().max(1.0))
        .product();
    cells * 8.0 <= crate::nn::MEMORY_CAP_BYTES as f64
}

/// The sides of the bounding box of `points` (m).
fn sides(points: &[[f64; 3]]) -> [f64; 3] {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for p in points {
        for k in 0..3 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    [hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]]
}

/// The largest side of the bounding box of `points` (m).
fn extent(points: &[[f64; 3]]) -> f64 {
    sides(points).iter().fold(0.0, |a: f64, &b| a.max(b))
}

/// Rejects non-finite coordinates (an empty cloud is a valid, empty frame).
pub fn check_points(points: &[[f64; 3]], arg: &'static str) -> Result<()> {
    if points.iter().flatten().any(|v| !v.is_finite()) {
        return Err(Error::NonFinite { arg });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ukf::{innovation_from_matrix, sigma_points};
    use nalgebra::Vector6;

    /// `G`, `g` and `nu^T R^-1 nu` agree to 1e-9 relative (to the largest entry).
    /// `model` carried by `pose`, each point moved by a deterministic offset of up to
    /// `amp / 2` (a golden-ratio sequence), so that no scene point sits on a model point.
    fn jittered(model: &[[f64; 3]], pose: &SE3, amp: f64) -> Vec<[f64; 3]> {
        model
            .iter()
            .enumerate()
            .map(|(k, p)| {
                let e = amp * ((k as f64 * 0.618).fract() - 0.5);
                let w = pose.act(&Vector3::new(p[0] + e, p[1] - e, p[2] + 0.5 * e));
                [w.x, w.y, w.z]
            })
            .collect()
    }

    fn assert_sums_equal(fused: &ukf::Innovation, want: &ukf::Innovation, search: SearchKind) {
        assert_eq!(fused.dim, want.dim);
        let rel = |a: f64, b: f64, scale: f64| (a - b).abs() / scale;
        let gs = want.gram.amax();
        for (a, b) in fused.gram.iter().zip(want.gram.iter()) {
            assert!(rel(*a, *b, gs) < 1e-9, "{search:?}: G {a} vs {b}");
        }
        let ps = want.proj.amax();
        for (a, b) in fused.proj.iter().zip(want.proj.iter()) {
            assert!(rel(*a, *b, ps) < 1e-9, "{search:?}: g {a} vs {b}");
        }
        assert!(rel(fused.nu_r_nu, want.nu_r_nu, want.nu_r_nu) < 1e-9);
    }

    /// The gain, posterior and NIS of the push-through identity from the sums `fused` equal the
    /// naive n x n solve (`K = P_xy P_yy^-1`, paper eqs. 8-10) of the measurement `h` (n x 13,
    /// observed as 0) with the per-row variances `r`, to 1e-9 relative.
    fn assert_gain_equals_the_naive_solve(
        trk: &Tracker,
        sp: &SigmaPoints<SE3, 6>,
        fused: &ukf::Innovation,
        h: &DMatrix<f64>,
        r: &[f64],
        p_prior: &Matrix6<f64>,
    ) {
        use nalgebra::SVector;
        let gain = ukf::gain_from_innovation(&sp.xi, &trk.weights, fused, None).unwrap();
        let wm = DVector::from_column_slice(&trk.weights.wm);
        let y_hat = h * &wm;
        let mut z = h.clone();
        for mut c in z.column_iter_mut() {
            c -= &y_hat;
        }
        let wc = DMatrix::from_diagonal(&DVector::from_column_slice(&trk.weights.wc));
        let p_yy =
            &z * &wc * z.transpose() + DMatrix::from_diagonal(&DVector::from_column_slice(r));
        let xi = DMatrix::from_fn(6, 13, |i, j| sp.xi[j][i]);
        let p_xy = &xi * &wc * z.transpose();
        let p_yy_inv = p_yy.clone().cholesky().unwrap().inverse();
        let k = &p_xy * &p_yy_inv;
        let nu = -y_hat;
        let k_nu: SVector<f64, 6> = SVector::from_iterator((&k * &nu).iter().copied());
        let kpk = &k * &p_yy * k.transpose();
        let p_minus = &xi * &wc * xi.transpose();
        let post = Matrix6::from_fn(|i, j| p_minus[(i, j)] - kpk[(i, j)]);
        let nis = (nu.transpose() * &p_yy_inv * &nu)[(0, 0)];
        assert!(
            (gain.correction - k_nu).norm() < 1e-9 * k_nu.norm(),
            "K nu {} vs {}",
            gain.correction,
            k_nu
        );
        assert!(
            (gain.posterior - post).norm() < 1e-9 * p_prior.norm(),
            "P+ {:e}",
            (gain.posterior - post).norm() / p_prior.norm()
        );
        assert!(
            (gain.nis - nis).abs() < 1e-9 * nis,
            "NIS {} vs {nis}",
            gain.nis
        );
    }

    /// The sums accumulated point by point ([`Tracker::innovation`]) equal those of the 3Q x 13
    /// matrix of the measurement model built column by column (`h_i = sigma_i p_c`, matches by
    /// `nearest_many`), as the tracker formed it before, for both search structures.
    #[test]
    fn innovation_sums_equal_the_matrix_form() {
        // A 12 x 8 x 5 cm box surface (lattice), the scene its points moved and jittered.
        let mut model = Vec::new();
        for i in 0..=24 {
            for j in 0..=16 {
                let (x, y) = (-0.06 + 0.005 * i as f64, -0.04 + 0.005 * j as f64);
                model.push([x, y, 0.025]);
                model.push([x, y, -0.025]);
            }
        }
        let pose = SE3::exp(&Vector6::new(0.3, -0.1, 0.5, 0.2, 0.1, -0.4));
        let mut scene = jittered(&model, &pose, 0.002);
        scene.push([9.0, 9.0, 9.0]);
        for search in [SearchKind::KdTree, SearchKind::Grid { cell: 0.005 }] {
            let cfg = TrackerConfig {
                search,
                measurement: MeasurementKind::Point,
                ..TrackerConfig::default()
            };
            let trk = Tracker::new(&model, pose, diag6(0.004, 0.04), cfg).unwrap();
            let sp = sigma_points(&pose, &diag6(0.004, 0.04), &trk.weights).unwrap();
            let mut inl = Inliers::default();
            let stats = trk.gate(&sp, &scene, &[], [1e-6, 1e-6], &mut inl);
            assert_eq!(stats.camera, scene.len() - 1);
            let fused = trk.innovation(&sp, &inl, trk.config.measurement);

            let n = inl.points.len();
            let mut h = DMatrix::<f64>::zeros(3 * n, 13);
            let mut queries = vec![[0.0; 3]; n];
            let mut found = vec![crate::nn::Nearest::default(); n];
            for (col, sigma) in sp.points.iter().enumerate() {
                sigma.inverse().act_many(&inl.points, &mut queries);
                trk.index.nearest_many(&queries, &mut found);
                for (j, f) in found.iter().enumerate() {
                    let m = trk.index.points()[f.index];
                    let w = sigma.act(&Vector3::new(m[0], m[1], m[2]));
                    h[(3 * j, col)] = w.x;
                    h[(3 * j + 1, col)] = w.y;
                    h[(3 * j + 2, col)] = w.z;
                }
            }
            let y: Vec<f64> = inl.points.iter().flatten().copied().collect();
            let r = vec![1e-6; 3 * n];
            let (want, _) = innovation_from_matrix(&trk.weights, h, &y, &r);
            assert_sums_equal(&fused, &want, search);
        }
    }

    /// Plane mode: the sums accumulated point by point equal those of the Q x 13 matrix of
    /// `h_i = n_c0 . (m_{c_i} - sigma_i^-1 s)` built column by column, and the gain, posterior
    /// and NIS of the push-through identity equal the naive Q x Q solve
    /// (`K = P_xy P_yy^-1`, paper eqs. 8-10) to 1e-9 relative.
    #[test]
    fn plane_rows_and_gain_equal_the_naive_solve() {
        // 150 random model points on the two large faces of a 12 x 8 x 5 cm box, the scene 90
        // other random points of those faces (a different sampling), moved and jittered.
        let mut state = 7u64;
        let mut next = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut face = |n: usize| -> Vec<[f64; 3]> {
            (0..n)
                .map(|k| {
                    let z = if k % 2 == 0 { 0.025 } else { -0.025 };
                    [0.12 * next() - 0.06, 0.08 * next() - 0.04, z]
                })
                .collect()
        };
        let model = face(150);
        let pose = SE3::exp(&Vector6::new(0.3, -0.1, 0.5, 0.2, 0.1, -0.4));
        let truth = pose.plus(&Vector6::new(0.002, -0.001, 0.001, 0.01, -0.02, 0.005));
        let scene: Vec<[f64; 3]> = face(90)
            .iter()
            .enumerate()
            .map(|(k, p)| {
                let e = 0.001 * ((k as f64 * 0.618).fract() - 0.5);
                let w = truth.act(&Vector3::new(p[0], p[1], p[2] + e));
                [w.x, w.y, w.z]
            })
            .collect();
        let p_prior = diag6(0.004, 0.04);
        for search in [SearchKind::KdTree, SearchKind::Grid { cell: 0.005 }] {
            let cfg = TrackerConfig {
                search,
                measurement: MeasurementKind::Plane,
                ..TrackerConfig::default()
            };
            let trk = Tracker::new(&model, pose, p_prior, cfg).unwrap();
            let sp = sigma_points(&pose, &p_prior, &trk.weights).unwrap();
            let mut inl = Inliers::default();
            let r0 = 1.3e-6;
            let stats = trk.gate(&sp, &scene, &[], [r0, r0], &mut inl);
            let n = inl.points.len();
            assert_eq!(stats.camera, n);
            assert!(n > 80, "{n} inliers");
            let fused = trk.innovation(&sp, &inl, trk.config.measurement);

            let normals = trk.index.normals();
            let mut h = DMatrix::<f64>::zeros(n, 13);
            let mut queries = vec![[0.0; 3]; n];
            let mut found = vec![crate::nn::Nearest::default(); n];
            for (col, sigma) in sp.points.iter().enumerate() {
                sigma.inverse().act_many(&inl.points, &mut queries);
                trk.index.nearest_many(&queries, &mut found);
                for j in 0..n {
                    let nrm = Vector3::from(normals[inl.matched0[j]]);
                    let m = Vector3::from(trk.index.points()[found[j].index]);
                    h[(j, col)] = nrm.dot(&(m - Vector3::from(queries[j])));
                }
            }
            let r = vec![r0; n];
            let (want, _) = innovation_from_matrix(&trk.weights, h.clone(), &vec![0.0; n], &r);
            assert_sums_equal(&fused, &want, search);
            assert_gain_equals_the_naive_solve(&trk, &sp, &fused, &h, &r, &p_prior);
            // The data are informative: the posterior is well inside the prior.
            let gain = ukf::gain_from_innovation(&sp.xi, &trk.weights, &fused, None).unwrap();
            assert!(gain.posterior.trace() < 0.5 * p_prior.trace());
        }
    }

    /// The surface rows accumulated point by point equal the matrix form built from a brute
    /// force: each inlier's `k` nearest model points by sorting all distances, the one whose
    /// disc (radius `patch` x spacing) lies nearest to it at `sigma_0`, and
    /// `h_i = n . (m - sigma_i^-1 s)` at every sigma point (with `sigma_matches`, `m` each sigma
    /// point's own such match, `n` still the mean's); for a finite and an infinite patch.
    #[test]
    fn surface_sums_equal_a_brute_force_matrix_form() {
        // Two faces of a slab meeting at an edge (lattice), the scene jittered off them.
        let mut model = Vec::new();
        for i in 0..=20 {
            for j in 0..=12 {
                let (a, b) = (0.006 * i as f64, -0.036 + 0.006 * j as f64);
                model.push([a, b, 0.0]);
                model.push([0.0, b, -a]);
            }
        }
        let pose = SE3::exp(&Vector6::new(0.3, -0.1, 0.5, 0.2, 0.1, -0.4));
        let scene = jittered(&model, &pose, 0.003);
        let p_prior = diag6(0.004, 0.04);
        let k = 5;
        for (patch, sigma_matches) in [(1.5, false), (f64::INFINITY, false), (2.0, true)] {
            let cfg = TrackerConfig {
                search: SearchKind::KdTree,
                measurement: MeasurementKind::Surface {
                    neighbours: k,
                    patch,
                    sigma_matches,
                },
                ..TrackerConfig::default()
            };
            let trk = Tracker::new(&model, pose, p_prior, cfg).unwrap();
            let sp = sigma_points(&pose, &p_prior, &trk.weights).unwrap();
            let mut inl = Inliers::default();
            let r0 = 1.3e-6;
            trk.gate(&sp, &scene, &[], [r0, r0], &mut inl);
            let n = inl.points.len();
            assert!(n > 400, "{n} inliers");
            let fused = trk.innovation(&sp, &inl, trk.config.measurement);

            let (pts, normals) = (trk.index.points(), trk.index.normals());
            let plane = |c: usize, q: &Vector3<f64>| {
                Vector3::from(normals[c]).dot(&(Vector3::from(pts[c]) - q))
            };
            let rho = patch * trk.spacing;
            // the brute-force match of a model-frame query: sort every model point by distance
            let choose = |q: &Vector3<f64>| {
                let mut order: Vec<usize> = (0..pts.len()).collect();
                order.sort_by(|&a, &b| {
                    let da = (Vector3::from(pts[a]) - q).norm_squared();
                    let db = (Vector3::from(pts[b]) - q).norm_squared();
                    da.total_cmp(&db)
                });
                let disc = |c: usize| {
                    let (p, v) = (plane(c, q), Vector3::from(pts[c]) - q);
                    let nc = Vector3::from(normals[c]);
                    p.hypot(((v - nc * v.dot(&nc)).norm() - rho).max(0.0))
                };
                let c = *order[..k]
                    .iter()
                    .min_by(|&&a, &&b| disc(a).total_cmp(&disc(b)))
                    .unwrap();
                (c, order[0])
            };
            let mut h = DMatrix::<f64>::zeros(n, 13);
            let mut differs = 0;
            for (j, s) in inl.points.iter().enumerate() {
                let s = Vector3::from(*s);
                let (c0, nearest) = choose(&sp.points[0].inverse().act(&s));
                differs += usize::from(c0 != nearest);
                for (col, sigma) in sp.points.iter().enumerate() {
                    let q = sigma.inverse().act(&s);
                    // the row is along c0's normal; the point is c0's or the sigma point's own
                    let c = if sigma_matches { choose(&q).0 } else { c0 };
                    h[(j, col)] = Vector3::from(normals[c0]).dot(&(Vector3::from(pts[c]) - q));
                }
            }
            // The jitter moves points off their face, so the choice is not always the nearest.
            assert!(
                differs > 5,
                "patch {patch}: {differs} points not matched to their nearest"
            );
            let (want, _) = innovation_from_matrix(&trk.weights, h, &vec![0.0; n], &vec![r0; n]);
            assert_sums_equal(&fused, &want, SearchKind::KdTree);
        }
    }

    /// Quadric mode: the rows accumulated point by point equal the matrix of
    /// `h_i = height(sigma_i^-1 s - m_c0)` built column by column (and of `o . (sigma_i^-1 s -
    /// m_c0)` for the points matched on the model's boundary), with each height row's variance
    /// `r + g v + e^2` (the inliers `g` sharing its model point counted here by a map, `e` how
    /// far it lies beyond its patch) divided by its Student's t weight at `h_0`; and the push-through gain of those sums equals the naive
    /// Q x Q solve. A curved model (a cylinder's half) and a moved, noisy scene, so that rows,
    /// shares and weights all differ.
    #[test]
    fn quadric_rows_and_gain_equal_the_naive_solve() {
        use std::collections::HashMap;
        let mut model = Vec::new();
        for i in 0..40 {
            for j in 0..15 {
                let phi = std::f64::consts::PI * i as f64 / 39.0;
                model.push([
                    0.04 * phi.cos(),
                    0.04 * phi.sin(),
                    -0.035 + 0.005 * j as f64,
                ]);
            }
        }
        let pose = SE3::exp(&Vector6::new(0.3, -0.1, 0.5, 0.2, 0.1, -0.4));
        let truth = pose.plus(&Vector6::new(0.002, -0.001, 0.001, 0.01, -0.02, 0.005));
        // The scene: every other model point, moved off the surface by up to 1.5 mm; a few
        // within the gate but far off the surface (the weights' business); and a few past the
        // model's end along the surface (beyond their patches, matched on its boundary).
        let mut scene = jittered(&model, &truth, 0.003);
        scene.retain({
            let mut k = 0;
            move |_| {
                k += 1;
                k % 2 == 0
            }
        });
        for k in 0..10 {
            let off = Vector3::new(0.0, 0.052 + 0.0005 * k as f64, -0.02 + 0.004 * k as f64);
            let past = Vector3::new(
                0.04 * (0.3 * k as f64).cos(),
                0.04 * (0.3 * k as f64).sin(),
                0.045,
            );
            for p in [truth.act(&off), truth.act(&past)] {
                scene.push([p.x, p.y, p.z]);
            }
        }
        let p_prior = diag6(0.004, 0.04);
        let cfg = TrackerConfig {
            search: SearchKind::KdTree,
            ..TrackerConfig::default()
        };
        assert_eq!(cfg.measurement, MeasurementKind::Quadric);
        let trk = Tracker::new(&model, pose, p_prior, cfg).unwrap();
        let sp = sigma_points(&pose, &p_prior, &trk.weights).unwrap();
        let mut inl = Inliers::default();
        let r0 = 1.3e-6;
        trk.gate(&sp, &scene, &[], [r0, r0], &mut inl);
        let n = inl.points.len();
        assert!(n > 200, "{n} inliers");
        let fused = trk.innovation(&sp, &inl, trk.config.measurement);

        let mut shared: HashMap<usize, f64> = HashMap::new();
        for &c in &inl.matched0 {
            *shared.entry(c).or_default() += 1.0;
        }
        // Rows as (13 values, variance before the weight): the height rows, then the boundary
        // rows (the sums do not depend on the order).
        let mut rows: Vec<([f64; 13], f64)> = Vec::new();
        let mut boundary = Vec::new();
        let mut beyond = 0;
        let quantum = trk.spacing * trk.spacing / 12.0;
        for j in 0..n {
            let c = inl.matched0[j];
            let (patch, m) = (&trk.patches[c], Vector3::from(trk.index.points()[c]));
            let o = Vector3::from(patch.outward);
            let (mut height, mut along) = ([0.0; 13], [0.0; 13]);
            for (col, sigma) in sp.points.iter().enumerate() {
                let d = sigma.inverse().act(&Vector3::from(inl.points[j])) - m;
                height[col] = patch.height(&[d.x, d.y, d.z]);
                along[col] = o.dot(&d);
            }
            let d0 = sp.points[0].inverse().act(&Vector3::from(inl.points[j])) - m;
            let e = patch.beyond(&[d0.x, d0.y, d0.z]);
            beyond += usize::from(e > 0.0);
            rows.push((height, r0 + shared[&c] * patch.variance + e * e));
            if o != Vector3::zeros() {
                boundary.push((along, r0 + (1.0 + shared[&c]) * quantum));
            }
        }
        let n_boundary = boundary.len();
        rows.extend(boundary);
        let mut h = DMatrix::<f64>::zeros(rows.len(), 13);
        let mut r = vec![0.0; rows.len()];
        let mut downweighted = 0;
        for (j, (values, var)) in rows.iter().enumerate() {
            for (col, v) in values.iter().enumerate() {
                h[(j, col)] = *v;
            }
            let w = ((ROBUST_DOF + 1.0) / (ROBUST_DOF + values[0].powi(2) / var)).min(1.0);
            downweighted += usize::from(w < 1.0);
            r[j] = var / w;
        }
        assert!(
            shared.values().any(|&g| g > 1.0),
            "no model point is shared"
        );
        assert!(downweighted > 5, "{downweighted} rows downweighted");
        assert!(beyond > 5, "{beyond} rows beyond their patch");
        assert!(n_boundary > 5, "{n_boundary} boundary rows");
        let (want, _) = innovation_from_matrix(&trk.weights, h.clone(), &vec![0.0; rows.len()], &r);
        assert_sums_equal(&fused, &want, SearchKind::KdTree);
        assert_gain_equals_the_naive_solve(&trk, &sp, &fused, &h, &r, &p_prior);
    }
}
