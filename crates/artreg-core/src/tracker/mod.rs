//! The ArtReg tracker of one part: a UKF on SE(3) whose measurement model matches scene points
//! to their nearest model points (paper Sec. 3.3, eq. 12, Algorithm 1; ARCHITECTURE.md, "The
//! tracker").
//!
//! * [`model`]: the part model and frame from a first-frame segment, with completion.
//! * [`multi`]: several parts at once, points assigned to the nearest predicted part.
//!
//! One filter step ([`Tracker::update`]) is a prediction (random walk plus an optional known
//! world-frame increment, `P- = P + Q` once per frame) and an iterated measurement update:
//! at each iterate the inlier set is fixed from `sigma_0` (points within the camera or tactile
//! gate of the model), every sigma point matches the same inliers, and the gain comes from the
//! push-through identity ([`crate::ukf::push_through_gain`]).

// `world_T_part` is the project-wide name of a pose (frames in the name, as in the maths).
#![allow(non_snake_case)]

pub mod model;
pub mod multi;

use nalgebra::{DMatrix, Matrix6, Vector3};

use crate::error::{Error, Result};
use crate::lie::LieGroup;
use crate::nn::{ModelIndex, Nearest, SearchKind};
use crate::se3::SE3;
use crate::ukf::{self, iterated_update, Measurement, SigmaPoints, SigmaWeights, UkfParams};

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
    /// Linearisations per measurement update (>= 1).
    pub iterations: usize,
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
}

impl Default for TrackerConfig {
    /// Tuned on the seeded partial-cloud benchmark (BENCHMARKS.md, "Tracker"): `Q` of 3 mm and
    /// 0.03 rad per frame, 1 mm sensor noise, 2 cm gate, tactile 1 mm / 1 cm, 3 iterations
    /// (on moving partial clouds 3 iterations cut the rotation error ~5x against 1).
    fn default() -> Self {
        Self {
            ukf: UkfParams::default(),
            process_noise: diag6(0.003, 0.03),
            sensor_sigma: 0.001,
            gate: 0.02,
            tactile_sigma: 0.001,
            tactile_gate: 0.01,
            iterations: 3,
            min_inlier_fraction: 0.3,
            lost_after: 3,
            lost_translation_variance: 0.05 * 0.05,
            lost_rotation_variance: 0.5 * 0.5,
            search: SearchKind::Grid { cell: 0.002 },
        }
    }
}

/// `diag(st^2 I3, sr^2 I3)`: translation std `st` (m), rotation std `sr` (rad).
pub fn diag6(st: f64, sr: f64) -> Matrix6<f64> {
    let (a, b) = (st * st, sr * sr);
    Matrix6::from_diagonal(&nalgebra::Vector6::new(a, a, a, b, b, b))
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
        ukf::check_covariance(&self.process_noise, "process_noise")?;
        positive("sensor_sigma", self.sensor_sigma)?;
        positive("gate", self.gate)?;
        positive("tactile_sigma", self.tactile_sigma)?;
        positive("tactile_gate", self.tactile_gate)?;
        positive("lost_translation_variance", self.lost_translation_variance)?;
        positive("lost_rotation_variance", self.lost_rotation_variance)?;
        if self.iterations == 0 {
            return Err(Error::Invalid {
                arg: "iterations",
                message: "must be >= 1".into(),
            });
        }
        if self.lost_after == 0 {
            return Err(Error::Invalid {
                arg: "lost_after",
                message: "must be >= 1".into(),
            });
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
    /// NIS / 3Q of the last linearisation (overconfident by design: not a loss test).
    pub nis: f64,
    /// The track is lost (its measurements are ignored until it is re-acquired).
    pub lost: bool,
    /// Camera points used.
    pub inliers: usize,
    /// Tactile points used.
    pub tactile_inliers: usize,
    /// Linearisations run (0 when no update happened).
    pub iterations: usize,
}

/// One part's tracker: model index (built once, model frame), state and track status.
#[derive(Debug, Clone)]
pub struct Tracker {
    index: ModelIndex,
    /// Axis-aligned bounds of the model (model frame): a cheap outlier test before a search.
    lo: Vector3<f64>,
    hi: Vector3<f64>,
    spacing: f64,
    config: TrackerConfig,
    weights: SigmaWeights,
    pose: SE3,
    covariance: Matrix6<f64>,
    lost: bool,
    low_frames: usize,
    last: Option<PoseEstimate>,
}

/// Per-point measurement variance `r = sigma^2 + s^2 / 12` (ARCHITECTURE.md, "Measurement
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
        config.validate()?;
        ukf::check_covariance(&covariance, "covariance")?;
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
        let index = ModelIndex::build(model_points, &config.search).map_err(|e| match e {
            Error::Invalid {
                arg: "points",
                message,
            } => Error::Invalid {
                arg: "model_points",
                message,
            },
            other => other,
        })?;
        let mut lo = Vector3::repeat(f64::INFINITY);
        let mut hi = Vector3::repeat(f64::NEG_INFINITY);
        for p in model_points {
            let v = Vector3::new(p[0], p[1], p[2]);
            lo = lo.inf(&v);
            hi = hi.sup(&v);
        }
        let spacing = index.mean_spacing();
        let weights = SigmaWeights::new(&config.ukf, 6)?;
        Ok(Self {
            index,
            lo,
            hi,
            spacing,
            config,
            weights,
            pose: world_T_part,
            covariance,
            lost: false,
            low_frames: 0,
            last: None,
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
        ukf::check_covariance(&covariance, "covariance")?;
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

    /// Lost and found (ARCHITECTURE.md, "Lost and found"): a lost track only re-acquires when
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
        Ok(self.record(fraction, mean_residual, nis, stats, outcome.iterations))
    }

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
        let r_camera = point_variance(self.config.sensor_sigma, self.spacing);
        let r_tactile = point_variance(self.config.tactile_sigma, self.spacing);
        let mut points: Vec<[f64; 3]> =
            Vec::with_capacity(scene_points.len() + tactile_points.len());
        let mut variances: Vec<f64> = Vec::with_capacity(points.capacity());
        let mut queries: Vec<[f64; 3]> = Vec::new();
        let mut found: Vec<Nearest> = Vec::new();
        iterated_update(
            &self.pose,
            &self.covariance,
            &self.weights,
            self.config.iterations,
            |sp: &SigmaPoints<SE3, 6>| {
                // Gate once at sigma_0 (the current iterate): every sigma point then matches the
                // same points, so all h_i have the same length.
                points.clear();
                variances.clear();
                *stats = GateStats::default();
                let inv0 = sp.points[0].inverse();
                let mut matched0: Vec<usize> = Vec::new();
                for (set, gate, r, is_tactile) in [
                    (scene_points, self.config.gate, r_camera, false),
                    (tactile_points, self.config.tactile_gate, r_tactile, true),
                ] {
                    for p in set {
                        let q = inv0.act(&Vector3::new(p[0], p[1], p[2]));
                        let q = [q.x, q.y, q.z];
                        if !self.near_box(&q, gate) {
                            continue;
                        }
                        // The gated query stops early on outliers (no exact distance needed).
                        if let Some(nn) = self.index.nearest_within(&q, gate * gate) {
                            let d = nn.dist_sq.sqrt();
                            points.push(*p);
                            variances.push(r);
                            matched0.push(nn.index);
                            stats.residual_sum += d;
                            if is_tactile {
                                stats.tactile += 1;
                            } else {
                                stats.camera += 1;
                            }
                        }
                    }
                }
                let n = points.len();
                if n == 0 {
                    return Ok(None);
                }
                let model = self.index.points();
                let mut h = DMatrix::<f64>::zeros(3 * n, sp.points.len());
                queries.resize(n, [0.0; 3]);
                found.resize(n, Nearest::default());
                for (col, sigma) in sp.points.iter().enumerate() {
                    if col > 0 {
                        sigma.inverse().act_many(&points, &mut queries);
                        self.index.nearest_many(&queries, &mut found);
                    }
                    let r = sigma.rotation().matrix();
                    let t = sigma.translation();
                    let mut c = h.column_mut(col);
                    for j in 0..n {
                        let k = if col == 0 {
                            matched0[j]
                        } else {
                            found[j].index
                        };
                        let m = model[k];
                        let w = r * Vector3::new(m[0], m[1], m[2]) + t;
                        c[3 * j] = w.x;
                        c[3 * j + 1] = w.y;
                        c[3 * j + 2] = w.z;
                    }
                }
                let y: Vec<f64> = points.iter().flatten().copied().collect();
                let r: Vec<f64> = variances.iter().flat_map(|&v| [v, v, v]).collect();
                Ok(Some(Measurement { h, y, r }))
            },
        )
    }
}

/// Rejects non-finite coordinates (an empty cloud is a valid, empty frame).
pub fn check_points(points: &[[f64; 3]], arg: &'static str) -> Result<()> {
    if points.iter().flatten().any(|v| !v.is_finite()) {
        return Err(Error::NonFinite { arg });
    }
    Ok(())
}
