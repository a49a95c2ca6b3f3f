//! Several objects or parts: one independent filter each (paper Sec. 3.3), fed by a point-level
//! assignment (docs/architecture.md, "Several objects / parts"): every scene point goes to the
//! single part whose predicted model is nearest, if within that part's gate. A segment that merges two
//! touching parts is therefore split between their filters, the number of segments need not
//! match the number of parts, and points no part claims are returned.
//!
//! Assignment and the per-part updates run in parallel (rayon).

use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::lie::LieGroup;
use crate::se3::SE3;
use crate::tracker::{check_points, PoseEstimate, Tracker};

/// The answer of [`MultiTracker::update`].
#[derive(Debug, Clone)]
pub struct MultiEstimate {
    /// One estimate per part, in the order of the trackers.
    pub estimates: Vec<PoseEstimate>,
    /// Scene points no part claimed.
    pub unclaimed: Vec<[f64; 3]>,
    /// Tactile points no part claimed.
    pub unclaimed_tactile: Vec<[f64; 3]>,
}

/// Independent trackers with a shared point assignment.
#[derive(Debug, Clone)]
pub struct MultiTracker {
    trackers: Vec<Tracker>,
}

/// Points of a frame assigned to each part.
type Assigned = (Vec<Vec<[f64; 3]>>, Vec<[f64; 3]>);

impl MultiTracker {
    /// Wraps the trackers (at least one).
    pub fn new(trackers: Vec<Tracker>) -> Result<Self> {
        if trackers.is_empty() {
            return Err(Error::Empty { arg: "trackers" });
        }
        Ok(Self { trackers })
    }

    /// The trackers, in order.
    pub fn trackers(&self) -> &[Tracker] {
        &self.trackers
    }

    /// Mutable access to the trackers (e.g. to reset one).
    pub fn trackers_mut(&mut self) -> &mut [Tracker] {
        &mut self.trackers
    }

    /// Gives the trackers back.
    pub fn into_trackers(self) -> Vec<Tracker> {
        self.trackers
    }

    /// See [`assign`].
    pub fn assign(&self, points: &[[f64; 3]], tactile: bool) -> Vec<Option<usize>> {
        assign(&self.trackers, points, tactile)
    }

    /// See [`update`].
    pub fn update(
        &mut self,
        segments: &[Vec<[f64; 3]>],
        tactile_points: &[[f64; 3]],
        increments: Option<&[Option<SE3>]>,
    ) -> Result<MultiEstimate> {
        update(&mut self.trackers, segments, tactile_points, increments)
    }
}

/// For each point, the part it goes to at the trackers' current (predicted) poses: the part
/// whose model is nearest, if within that part's gate (the tactile gate for tactile points).
pub fn assign(trackers: &[Tracker], points: &[[f64; 3]], tactile: bool) -> Vec<Option<usize>> {
    let inverses: Vec<SE3> = trackers.iter().map(|t| t.pose().inverse()).collect();
    let gates: Vec<f64> = trackers
        .iter()
        .map(|t| {
            if tactile {
                t.config().tactile_gate
            } else {
                t.config().gate
            }
        })
        .collect();
    points
        .par_iter()
        .with_min_len(256)
        .map(|p| {
            let mut best: Option<(usize, f64)> = None;
            for (k, t) in trackers.iter().enumerate() {
                if let Some(d) = t.distance_within(&inverses[k], p, gates[k]) {
                    if best.is_none_or(|(_, bd)| d < bd) {
                        best = Some((k, d));
                    }
                }
            }
            best.map(|(k, _)| k)
        })
        .collect()
}

fn split(trackers: &[Tracker], points: &[[f64; 3]], tactile: bool) -> Assigned {
    let owner = assign(trackers, points, tactile);
    let mut per_part = vec![Vec::new(); trackers.len()];
    let mut unclaimed = Vec::new();
    for (p, o) in points.iter().zip(owner) {
        match o {
            Some(k) => per_part[k].push(*p),
            None => unclaimed.push(*p),
        }
    }
    (per_part, unclaimed)
}

/// One filter step for every part: predict each (with its known increment, if any), assign the
/// points of all `segments` (and the tactile points) at the predicted poses, then update every
/// part with its points, in parallel.
pub fn update(
    trackers: &mut [Tracker],
    segments: &[Vec<[f64; 3]>],
    tactile_points: &[[f64; 3]],
    increments: Option<&[Option<SE3>]>,
) -> Result<MultiEstimate> {
    for s in segments {
        check_points(s, "segments")?;
    }
    check_points(tactile_points, "tactile_points")?;
    if let Some(inc) = increments {
        if inc.len() != trackers.len() {
            return Err(Error::Invalid {
                arg: "increments",
                message: format!(
                    "one per tracker: expected {}, got {}",
                    trackers.len(),
                    inc.len()
                ),
            });
        }
    }
    for (k, t) in trackers.iter_mut().enumerate() {
        t.predict(increments.and_then(|inc| inc[k].as_ref()));
    }
    let all: Vec<[f64; 3]> = segments.iter().flatten().copied().collect();
    let (scene, unclaimed) = split(trackers, &all, false);
    let (touch, unclaimed_tactile) = split(trackers, tactile_points, true);
    let estimates = trackers
        .par_iter_mut()
        .zip(scene.par_iter().zip(touch.par_iter()))
        .map(|(t, (s, c))| t.correct(s, c))
        .collect::<Result<Vec<_>>>()?;
    Ok(MultiEstimate {
        estimates,
        unclaimed,
        unclaimed_tactile,
    })
}
