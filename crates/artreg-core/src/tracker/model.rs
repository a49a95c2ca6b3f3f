//! The part model from a first-frame segment (docs/architecture.md, "The object model"): model
//! points in the part frame, whose origin is the segment's centroid and whose axes are its
//! principal axes (major `Vx`, middle `Vy`, minor `Vz`), made right-handed with `Vz` pointing
//! away from the support plane; the initial pose is that frame.
//!
//! A one-view segment has no back or side faces, so tactile contacts on those faces would find
//! no correspondence. [`complete_by_extrusion`] extrudes the segment's outline (seen along the
//! support normal) down to the support plane, which adds the side walls of box-like parts.

use std::collections::HashMap;

use nalgebra::{Matrix3, Matrix6, SymmetricEigen, Vector3};

use crate::error::{Error, Result};
use crate::lie::LieGroup;
use crate::nn::{ModelIndex, SearchKind};
use crate::se3::SE3;
use crate::so3::SO3;

use super::{Tracker, TrackerConfig};

/// Most points [`complete_by_extrusion`] may add, at most 16 per segment point (and never
/// fewer than 4096): a support plane far below the segment, or a spacing made tiny by
/// duplicated points, is refused rather than filling memory (and slowing every search). A
/// 2000-point tabletop segment adds a few thousand.
pub const MAX_COMPLETION_POINTS: usize = 1 << 18;

/// An extruded point (below the first of its line) within this many segment spacings of a
/// segment point is left out ([`complete_by_extrusion`]): the segment shows the surface
/// there. Not a whole number: a line's points lie whole spacings from its top.
pub const SEEN_SIDE: f64 = 1.5;

/// Largest outline grid [`complete_by_extrusion`] may use (cells of three spacings): a
/// segment spread over a huge area at a fine spacing is refused rather than flooding it (a
/// 1 m x 1 m footprint at 1 mm spacing needs ~1.1e5).
pub const MAX_OUTLINE_CELLS: f64 = (1u64 << 20) as f64;

/// A model built from a segment.
#[derive(Debug, Clone)]
pub struct SegmentModel {
    /// Model points in the part frame (the segment, then any completion points).
    pub model_points: Vec<[f64; 3]>,
    /// The part frame in the world: the initial pose.
    pub world_T_part: SE3,
    /// How many of `model_points` were added by completion (they come last).
    pub completed: usize,
}

/// How to complete a one-view segment.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Completion {
    /// Use the segment as it is.
    None,
    /// Extrude the outline down to the support plane `{p : up . p = support}`; with
    /// `support = None` the plane passes through the segment's lowest point.
    Extrude {
        /// Height of the support plane along `up` (m).
        support: Option<f64>,
    },
}

fn unit_up(up: &[f64; 3]) -> Result<Vector3<f64>> {
    let u = Vector3::new(up[0], up[1], up[2]);
    if u.iter().any(|v| !v.is_finite()) {
        return Err(Error::NonFinite { arg: "up" });
    }
    let n = u.norm();
    if n < 1e-12 {
        return Err(Error::ZeroNorm { arg: "up", norm: n });
    }
    Ok(u / n)
}

/// Smallest ratio of the middle to the largest principal variance of a segment: below it the
/// points lie on a line (to 1e-6 of their length) and `Vy`, `Vz` are undefined.
pub const MIN_SPREAD_RATIO: f64 = 1e-12;

/// Refuses a segment whose frame is undefined: every point in one place, or all on a line
/// (which is also what fewer than three distinct points are). `largest` and `middle` are the
/// principal variances, `scale` the largest centroid coordinate (rounding in the centroid
/// leaves variances of ~(1e-16 scale)^2 on coincident points).
fn check_spread(largest: f64, middle: f64, scale: f64, n: usize) -> Result<()> {
    if largest.sqrt() <= 1e-12 * scale.max(1.0) {
        return Err(Error::Invalid {
            arg: "points",
            message: format!(
                "the segment is degenerate: all {n} points are in one place, so it has no \
                 principal axes (a part frame needs points spread over an area)"
            ),
        });
    }
    if middle <= MIN_SPREAD_RATIO * largest {
        return Err(Error::Invalid {
            arg: "points",
            message: format!(
                "the segment is degenerate: its {n} points lie on a line (spread {:.3e} m \
                 across it against {:.3e} m along it), so the part frame's Vy and Vz are \
                 undefined (a part frame needs points spread over an area)",
                middle.max(0.0).sqrt(),
                largest.sqrt()
            ),
        });
    }
    Ok(())
}

/// The part frame of a segment: centroid and principal axes, right-handed, `Vz . up >= 0`.
///
/// A segment whose points are all in one place or on a line (fewer than three distinct points
/// among them) is refused: its frame would be undefined.
pub fn part_frame(points: &[[f64; 3]], up: &[f64; 3]) -> Result<SE3> {
    if points.len() < 3 {
        return Err(Error::Invalid {
            arg: "points",
            message: format!("a segment needs at least 3 points (got {})", points.len()),
        });
    }
    if points.iter().flatten().any(|v| !v.is_finite()) {
        return Err(Error::NonFinite { arg: "points" });
    }
    let up = unit_up(up)?;
    let n = points.len() as f64;
    let c = points.iter().fold(Vector3::zeros(), |acc, p| {
        acc + Vector3::new(p[0], p[1], p[2])
    }) / n;
    let mut cov = Matrix3::zeros();
    for p in points {
        let d = Vector3::new(p[0], p[1], p[2]) - c;
        cov += d * d.transpose();
    }
    let cov = cov / n;
    if cov.iter().any(|v| !v.is_finite()) {
        // Coordinates near f64::MAX overflow the moments (and would stall the eigen solver).
        return Err(Error::Invalid {
            arg: "points",
            message: "coordinates are too large for a principal-axes frame (moments overflow)"
                .into(),
        });
    }
    let eig = SymmetricEigen::new(cov);
    let mut order = [0usize, 1, 2];
    order.sort_by(|&a, &b| eig.eigenvalues[b].total_cmp(&eig.eigenvalues[a]));
    check_spread(
        eig.eigenvalues[order[0]],
        eig.eigenvalues[order[1]],
        c.amax(),
        points.len(),
    )?;
    let mut vx: Vector3<f64> = eig.eigenvectors.column(order[0]).into_owned();
    let mut vz: Vector3<f64> = eig.eigenvectors.column(order[2]).into_owned();
    if vz.dot(&up) < 0.0 {
        vz = -vz;
    }
    // The sign of Vx is free; fix it so the frame is a deterministic function of the segment.
    let k = vx.iamax();
    if vx[k] < 0.0 {
        vx = -vx;
    }
    let vy = vz.cross(&vx);
    let r = Matrix3::from_columns(&[vx, vy, vz]);
    Ok(SE3::new(SO3::from_matrix_unchecked(r), c))
}

/// Points that extrude the segment's outline (as seen along `up`) down to the support plane
/// `up . p = support`, in the segment's (world) frame, at the segment's mean spacing `s`.
///
/// The outline is read off a 2-D occupancy grid of cell `3 s` in the plane: an occupied cell
/// next to an empty cell that connects to the outside is on the outline, and a vertical line of
/// points at spacing `s` runs from its outermost segment point down to the plane, less the
/// points below the first within [`SEEN_SIDE`] spacings of a segment point: where the view saw
/// the side, the
/// line would be a second sheet beside it (the line is vertical, the side seen may slant or
/// be noisy), and a local surface fitted across the two sheets lies between them (the quadric
/// measurement's bias: a still part tracked 1.35 mm off across such a side, 0.34 mm without).
pub fn complete_by_extrusion(
    points: &[[f64; 3]],
    up: &[f64; 3],
    support: f64,
) -> Result<Vec<[f64; 3]>> {
    let up = unit_up(up)?;
    let index = ModelIndex::build(points, &SearchKind::KdTree)?;
    let s = index.mean_spacing();
    if s <= 0.0 {
        return Ok(Vec::new());
    }
    let helper = if up.x.abs() < 0.9 {
        Vector3::x()
    } else {
        Vector3::y()
    };
    let e1 = up.cross(&helper).normalize();
    let e2 = up.cross(&e1);
    let cell = 3.0 * s;
    // Cell keys count from the footprint's corner, so they stay small whatever the coordinates;
    // a footprint too large for the grid is an error (it would not fit in memory).
    let (mut a0, mut b0, mut a1, mut b1) = (f64::MAX, f64::MAX, f64::MIN, f64::MIN);
    for p in points {
        let v = Vector3::new(p[0], p[1], p[2]);
        let (a, b) = (v.dot(&e1) / cell, v.dot(&e2) / cell);
        (a0, b0, a1, b1) = (a0.min(a), b0.min(b), a1.max(a), b1.max(b));
    }
    let cells_needed = (a1 - a0 + 3.0) * (b1 - b0 + 3.0);
    if cells_needed.is_nan() || cells_needed > MAX_OUTLINE_CELLS {
        return Err(Error::Invalid {
            arg: "points",
            message: format!(
                "the segment's footprint spans {cells_needed:.3e} outline cells of {cell:.3e} m \
                 (at most {MAX_OUTLINE_CELLS:.0e}): too spread out for completion"
            ),
        });
    }
    let (a0, b0) = (a0.floor(), b0.floor());
    let key_of = |v: &Vector3<f64>| {
        (
            (v.dot(&e1) / cell - a0).floor() as i64,
            (v.dot(&e2) / cell - b0).floor() as i64,
        )
    };
    let mut cells: HashMap<(i64, i64), Vec<Vector3<f64>>> = HashMap::new();
    for p in points {
        let v = Vector3::new(p[0], p[1], p[2]);
        cells.entry(key_of(&v)).or_default().push(v);
    }
    // Cells outside the footprint: flood the empty cells from a one-cell frame around it
    // (4-connected), so holes inside the footprint (empty by chance) are not mistaken for outline.
    let (mut i0, mut j0, mut i1, mut j1) = (i64::MAX, i64::MAX, i64::MIN, i64::MIN);
    for &(i, j) in cells.keys() {
        (i0, j0, i1, j1) = (i0.min(i), j0.min(j), i1.max(i), j1.max(j));
    }
    let (i0, j0, i1, j1) = (i0 - 1, j0 - 1, i1 + 1, j1 + 1);
    let (w, hgt) = ((i1 - i0 + 1) as usize, (j1 - j0 + 1) as usize);
    let mut outside = vec![false; w * hgt];
    let at = |i: i64, j: i64| (i - i0) as usize * hgt + (j - j0) as usize;
    let mut stack = vec![(i0, j0)];
    outside[at(i0, j0)] = true;
    while let Some((i, j)) = stack.pop() {
        for (di, dj) in [(1, 0), (-1, 0), (0, 1), (0, -1)] {
            let (a, b) = (i + di, j + dj);
            if a < i0
                || a > i1
                || b < j0
                || b > j1
                || outside[at(a, b)]
                || cells.contains_key(&(a, b))
            {
                continue;
            }
            outside[at(a, b)] = true;
            stack.push((a, b));
        }
    }
    let mut keys: Vec<_> = cells.keys().copied().collect();
    keys.sort_unstable();
    let cap = MAX_COMPLETION_POINTS.min((16 * points.len()).max(4096));
    let mut out = Vec::new();
    for (i, j) in keys {
        // Towards the outside neighbours; the cell's outermost point lies on the outline.
        let (mut di_sum, mut dj_sum) = (0.0, 0.0);
        for (di, dj) in [(1, 0), (-1, 0), (0, 1), (0, -1)] {
            if outside[at(i + di, j + dj)] {
                di_sum += di as f64;
                dj_sum += dj as f64;
            }
        }
        if di_sum == 0.0 && dj_sum == 0.0 {
            // Not on the outline, or outside on two opposite sides (a one-cell-thin strip).
            if ![(1, 0), (-1, 0), (0, 1), (0, -1)]
                .iter()
                .any(|(a, b)| outside[at(i + a, j + b)])
            {
                continue;
            }
        }
        let dir = e1 * di_sum + e2 * dj_sum;
        let v = *cells[&(i, j)]
            .iter()
            .max_by(|a, b| {
                a.dot(&dir)
                    .total_cmp(&b.dot(&dir))
                    .then(b.dot(&up).total_cmp(&a.dot(&up)))
            })
            .expect("cells are non-empty");
        let h = v.dot(&up);
        let mut k = 1.0;
        while h - k * s > support + 0.25 * s {
            if out.len() >= cap {
                return Err(Error::Invalid {
                    arg: "support",
                    message: format!(
                        "the support plane is {:.3e} m below the segment (spacing {s:.3e} m): \
                         completion would add more than {cap} points",
                        h - support
                    ),
                });
            }
            let q = v - up * (k * s);
            let q = [q.x, q.y, q.z];
            // The first point, one spacing below the outline's, is always near the segment.
            let reach = SEEN_SIDE * s;
            if k == 1.0 || index.nearest_within(&q, reach * reach).is_none() {
                out.push(q);
            }
            k += 1.0;
        }
    }
    Ok(out)
}

/// The model and initial pose from a first-frame segment (world frame), completed as asked.
pub fn model_from_segment(
    points: &[[f64; 3]],
    up: &[f64; 3],
    completion: Completion,
) -> Result<SegmentModel> {
    let frame = part_frame(points, up)?;
    let mut world: Vec<[f64; 3]> = points.to_vec();
    let mut completed = 0;
    if let Completion::Extrude { support } = completion {
        let u = unit_up(up)?;
        let support = match support {
            Some(h) if !h.is_finite() => return Err(Error::NonFinite { arg: "support" }),
            Some(h) => h,
            None => points
                .iter()
                .map(|p| u.dot(&Vector3::new(p[0], p[1], p[2])))
                .fold(f64::INFINITY, f64::min),
        };
        let extra = complete_by_extrusion(points, up, support)?;
        completed = extra.len();
        world.extend(extra);
    }
    let inv = frame.inverse();
    let mut model = vec![[0.0; 3]; world.len()];
    inv.act_many(&world, &mut model);
    Ok(SegmentModel {
        model_points: model,
        world_T_part: frame,
        completed,
    })
}

/// Smallest length a given model normal may have before it is normalised: a zero (or
/// denormal) vector has no direction.
const MIN_NORMAL_NORM: f64 = 1e-9;

/// Given model normals, one per model point (`points` of them), checked and normalised.
pub(crate) fn unit_normals(normals: &[[f64; 3]], points: usize) -> Result<Vec<[f64; 3]>> {
    if normals.len() != points {
        return Err(Error::Invalid {
            arg: "model_normals",
            message: format!(
                "must hold one normal per model point ({}), got {}",
                points,
                normals.len()
            ),
        });
    }
    if normals.iter().flatten().any(|v| !v.is_finite()) {
        return Err(Error::NonFinite {
            arg: "model_normals",
        });
    }
    let mut unit = Vec::with_capacity(normals.len());
    for (i, n) in normals.iter().enumerate() {
        let v = Vector3::new(n[0], n[1], n[2]);
        let norm = v.norm();
        if norm < MIN_NORMAL_NORM {
            return Err(Error::Invalid {
                arg: "model_normals",
                message: format!("normal {i} has length {norm:e}: it has no direction"),
            });
        }
        let u = v / norm;
        unit.push([u.x, u.y, u.z]);
    }
    Ok(unit)
}

impl Tracker {
    /// [`Tracker::new`] with the model's own unit surface normals, one per model point (part
    /// frame, same order; the sign is free), for the point-to-plane measurement instead of the
    /// PCA normals of [`ModelIndex::normals`]. A model sampled from a mesh has exact normals,
    /// which PCA of a few neighbours blurs at edges and thin features (a blade's tip), where
    /// the slide along the blade is observed. Normals are normalised here; in point mode they
    /// are kept but unused.
    ///
    /// Errors: as [`Tracker::new`], and `normals` of another length than `model_points`,
    /// non-finite, or (near) zero ([`Error`] naming `model_normals`).
    pub fn with_normals(
        model_points: &[[f64; 3]],
        normals: &[[f64; 3]],
        world_T_part: SE3,
        covariance: Matrix6<f64>,
        config: TrackerConfig,
    ) -> Result<Tracker> {
        let unit = unit_normals(normals, model_points.len())?;
        Tracker::build(model_points, Some(unit), world_T_part, covariance, config)
    }

    /// The normals of the point-to-plane rows: the given ones, else the index's PCA normals.
    pub(crate) fn plane_normals(&self) -> &[[f64; 3]] {
        match &self.normals {
            Some(n) => n,
            None => self.index.normals(),
        }
    }
}

#[cfg(test)]
mod normals_tests {
    use nalgebra::Vector6;

    use super::*;
    use crate::tracker::MeasurementKind;

    /// Points on the two large faces of a 12 x 8 x 5 cm box (deterministic), their exact
    /// normals, and a scene of other points of those faces at a moved pose.
    type Points = Vec<[f64; 3]>;

    fn faces() -> (Points, Points, SE3, Points) {
        let grid = |n: usize, off: f64| -> Vec<[f64; 3]> {
            (0..n)
                .map(|k| {
                    let z = if k % 2 == 0 { 0.025 } else { -0.025 };
                    let a = ((k as f64 + off) * 0.618_034).fract();
                    let b = ((k as f64 + off) * 0.414_214).fract();
                    [0.12 * a - 0.06, 0.08 * b - 0.04, z]
                })
                .collect()
        };
        let model = grid(400, 0.0);
        let normals = model.iter().map(|p| [0.0, 0.0, p[2].signum()]).collect();
        let truth = SE3::exp(&Vector6::new(0.004, -0.003, 0.002, 0.02, -0.01, 0.03));
        let scene = grid(200, 0.5)
            .iter()
            .map(|p| {
                let w = truth.act(&Vector3::new(p[0], p[1], p[2]));
                [w.x, w.y, w.z]
            })
            .collect();
        (model, normals, truth, scene)
    }

    fn plane_config() -> TrackerConfig {
        TrackerConfig {
            measurement: MeasurementKind::Plane,
            ..TrackerConfig::default()
        }
    }

    /// Given the index's own PCA normals, the tracker computes exactly what it does with
    /// none; given other normals (tilted 60 degrees), it computes something else: the plane
    /// rows use the given normals.
    #[test]
    fn given_normals_are_the_ones_used() {
        let (model, _, _, scene) = faces();
        let p0 = Matrix6::from_diagonal(&Vector6::new(1e-4, 1e-4, 1e-4, 1e-2, 1e-2, 1e-2));
        let mut plain = Tracker::new(&model, SE3::identity(), p0, plane_config()).unwrap();
        let pca = ModelIndex::build(&model, &SearchKind::KdTree)
            .unwrap()
            .normals()
            .to_vec();
        let mut same =
            Tracker::with_normals(&model, &pca, SE3::identity(), p0, plane_config()).unwrap();
        let tilted: Vec<[f64; 3]> = pca.iter().map(|n| [0.866, 0.0, 0.5 * n[2]]).collect();
        let mut other =
            Tracker::with_normals(&model, &tilted, SE3::identity(), p0, plane_config()).unwrap();
        let (a, b, c) = (
            plain.update(&scene, &[], None).unwrap(),
            same.update(&scene, &[], None).unwrap(),
            other.update(&scene, &[], None).unwrap(),
        );
        assert_eq!(a.world_T_part.log(), b.world_T_part.log());
        assert!((a.world_T_part.log() - c.world_T_part.log()).norm() > 1e-4);
    }

    /// With the exact face normals, repeated plane updates reach the true pose's out-of-plane
    /// components (z, tilt about x and y), which is all two parallel faces observe.
    #[test]
    fn exact_normals_find_the_observed_components() {
        let (model, normals, truth, scene) = faces();
        let p0 = Matrix6::from_diagonal(&Vector6::new(1e-4, 1e-4, 1e-4, 1e-2, 1e-2, 1e-2));
        let mut trk =
            Tracker::with_normals(&model, &normals, SE3::identity(), p0, plane_config()).unwrap();
        for _ in 0..10 {
            trk.update(&scene, &[], None).unwrap();
        }
        let est = trk.pose();
        let err = truth.inverse().compose(est);
        // The scene's faces z = +-0.025 seen from the estimate: the plane distance of every
        // scene point from its face must be below 0.1 mm.
        for p in &scene {
            let q = est.inverse().act(&Vector3::new(p[0], p[1], p[2]));
            assert!(
                (q.z.abs() - 0.025).abs() < 1e-4,
                "{q:?} (error {:?})",
                err.log()
            );
        }
    }

    #[test]
    fn bad_normals_are_refused_by_name() {
        let (model, normals, _, _) = faces();
        let cfg = plane_config();
        let p0 = Matrix6::identity() * 1e-3;
        let short = &normals[..10];
        let mut zero = normals.clone();
        zero[3] = [0.0, 0.0, 0.0];
        let mut nan = normals.clone();
        nan[5] = [f64::NAN, 0.0, 1.0];
        for bad in [short.to_vec(), zero, nan] {
            let e =
                Tracker::with_normals(&model, &bad, SE3::identity(), p0, cfg.clone()).unwrap_err();
            assert!(e.to_string().contains("model_normals"), "{e}");
        }
    }
}
