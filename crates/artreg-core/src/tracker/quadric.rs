//! The model's local surfaces for [`MeasurementKind::Quadric`](super::MeasurementKind): at
//! every model point, a quadric height field fitted to its [`NEIGHBOURS`] nearest model points
//! on its own side of the surface ([`one_side`]: not the far face of a thin sheet), and how
//! well it fits them.
//!
//! With `m` the model point, `n` its unit normal and `t1`, `t2` a tangent basis, a point `q`
//! of the model frame has local coordinates `(a, b, z) = (t1, t2, n) . (q - m)`. The fit is
//!
//! ```text
//! z = c0 + c1 a + c2 b + c3 a^2 + c4 a b + c5 b^2
//! ```
//!
//! by least squares over the neighbourhood, and [`Patch::height`] is the signed distance of `q`
//! from that surface along `n`, `c0 + c1 a + ... + c5 b^2 - z`, observed as 0. To first order
//! it is the distance from the surface's tangent plane at the foot of `q`, not at `m`: it does
//! not change when `q` slides along the surface, which a plane through `m` does on a curved
//! face (on a cylinder of radius `R`, a point `u` along the surface from its match moves the
//! plane row by `u / R` per unit of slide, which measures the unobservable turn about the
//! axis). The linear terms absorb the tilt of a normal taken at the neighbourhood's centroid.
//!
//! [`Patch::variance`] is the fit's error that the rows share: the residual variance `v` of the
//! fit (`RSS / (k - p)`, `p` its parameters) times `p`. A row's prediction of the surface is
//! off by about `v p / k` near the middle of the fit, and about `k g` scene points share that
//! fit's error when the scene is `g` times as dense as the model; so each of them carries
//! `v p g` of error common to them all, which the tracker adds to the row's variance with `g`
//! the count of points matched to that model point (docs/architecture.md, "Measurement noise"). On
//! an exact flat face `v = 0`; at an edge, where no quadric fits two faces, and on a noisy
//! model, `v` is large and the rows count for less.

use nalgebra::{Matrix3, SMatrix, SVector, Vector3};
use rayon::prelude::*;

use crate::nn::{pca_normal, ModelIndex};

/// Model points (the point itself included) in the fit of one [`Patch`]: enough for the six
/// parameters of a quadric with a margin against noise (14 degrees of freedom), few enough to
/// stay within about two spacings of the point.
pub const NEIGHBOURS: usize = 20;

/// Least leading diagonal of the Cholesky factor of the fit's normal equations, per root of a
/// neighbour, in coordinates scaled to the neighbourhood's radius: below it the neighbourhood
/// does not span the quadric's terms (points on a line or a curve) and fewer are fitted.
const MIN_PIVOT: f64 = 1e-3;

/// The ridge on the fit's curvature terms, per neighbour, in coordinates scaled to the
/// neighbourhood's radius (their squares average ~0.1-0.2 there): it shrinks a well-spanned
/// curvature by about 0.1 %. (1e-3 shrank it by 1-2 %: a cylinder's patches were then no
/// longer cylinders, and a turn about the axis of a flat cylinder seen on its round side was
/// measured, its variance 30 % below the prediction's.)
const RIDGE: f64 = 1e-4;

/// One model point's local surface (model frame).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Patch {
    /// Rows `t1`, `t2`, `n`: the tangent basis and the unit normal.
    pub frame: [[f64; 3]; 3],
    /// `c0 .. c5` of the height field (metres, per metre, per metre squared).
    pub coef: [f64; 6],
    /// The fit's shared error, `p x RSS / (k - p)` (m^2).
    pub variance: f64,
    /// Where the fit's points lie in the tangent plane: the disc of centre `(a, b)` =
    /// `support[0..2]` (their mean) and radius `support[2]` (the farthest of them from it).
    pub support: [f64; 3],
    /// At the boundary of the sampled surface (the edge of a one-view model), the unit tangent
    /// pointing out of it (model frame); zero inside. A point is on the boundary when, seen
    /// from it in the tangent plane, its neighbours leave a gap wider than [`BOUNDARY_GAP`]
    /// (PCL's boundary test); the direction is the gap's middle.
    pub outward: [f64; 3],
}

/// The widest angle between consecutive neighbours of a boundary point around it, in the
/// tangent plane: a straight edge leaves 180 degrees at its outermost points, a corner more;
/// inside a face 19 random neighbours leave about 65 degrees (99 % below 125, on a sphere of
/// 4000 random points).
pub const BOUNDARY_GAP: f64 = 0.85 * std::f64::consts::PI;

impl Patch {
    /// Signed distance of `q - m` (model frame, `m` the patch's model point) from the fitted
    /// surface along the normal.
    #[inline(always)]
    pub fn height(&self, d: &[f64; 3]) -> f64 {
        let f = &self.frame;
        let a = f[0][0] * d[0] + f[0][1] * d[1] + f[0][2] * d[2];
        let b = f[1][0] * d[0] + f[1][1] * d[1] + f[1][2] * d[2];
        let z = f[2][0] * d[0] + f[2][1] * d[1] + f[2][2] * d[2];
        let c = &self.coef;
        c[0] + a * (c[1] + c[3] * a + c[4] * b) + b * (c[2] + c[5] * b) - z
    }

    /// How far `q - m` lies beyond the patch's support disc along the tangent plane (m; 0
    /// inside): the surface there is extrapolated. Beyond the model's sampled surface (the
    /// edge of a one-view model, with the face it lacks in view) it may turn by any angle, so
    /// the height `e` beyond is known to about `e`, which the tracker adds as `e^2` to the
    /// row's variance.
    #[inline]
    pub fn beyond(&self, d: &[f64; 3]) -> f64 {
        let f = &self.frame;
        let a = f[0][0] * d[0] + f[0][1] * d[1] + f[0][2] * d[2] - self.support[0];
        let b = f[1][0] * d[0] + f[1][1] * d[1] + f[1][2] * d[2] - self.support[1];
        // Not `hypot`: its overflow guard costs a tenth of an update, and these are metres.
        ((a * a + b * b).sqrt() - self.support[2]).max(0.0)
    }
}

/// The patches of every model point of `index`, in order, each fitted to its neighbourhood on
/// its own side of the surface ([`one_side`]); `normals` (unit, one per point, any sign)
/// replace the PCA normal of each point's [`NEIGHBOURS`] nearest points.
pub fn fit(index: &ModelIndex, normals: Option<&[[f64; 3]]>) -> Vec<Patch> {
    let points = index.points();
    let k = NEIGHBOURS.min(points.len());
    // Every point's neighbourhood and fit is its own: the passes run in parallel (rayon),
    // each task with its own search buffer, collected in the points' order.
    let scratch = || Vec::with_capacity(2 * k);
    // Every point's normal first: the side test of a neighbourhood reads its points' normals.
    let normals: Vec<Vector3<f64>> = match normals {
        Some(n) => n.iter().map(|v| Vector3::from(*v).normalize()).collect(),
        None => {
            let pca = |found: &[(f64, u32)]| {
                Vector3::from(pca_normal(found.iter().map(|&(_, j)| points[j as usize])))
            };
            let rough: Vec<Vector3<f64>> = points
                .par_iter()
                .with_min_len(FIT_BLOCK)
                .map_init(scratch, |found, p| {
                    neighbourhood(index, p, (2 * k).min(points.len()), found);
                    pca(found)
                })
                .collect();
            // Rough normals over twice the neighbourhood, for the side test only: over the 20
            // nearest points of a sheet about as thick as they are wide, both faces tilt the
            // PCA normal (13 degrees median on a 2 mm sheet sampled every 2 mm per face).
            // Then the normal over the side they leave: the face's. Where the side is the
            // whole neighbourhood, the normal is that of the 20 nearest.
            (0..points.len())
                .into_par_iter()
                .with_min_len(FIT_BLOCK)
                .map_init(scratch, |found, i| {
                    one_side(index, &rough, i, k, found);
                    pca(found)
                })
                .collect()
        }
    };
    let (hoods, mut patches): (Vec<Vec<u32>>, Vec<Patch>) = points
        .par_iter()
        .enumerate()
        .with_min_len(FIT_BLOCK)
        .map_init(scratch, |found, (i, p)| {
            one_side(index, &normals, i, k, found);
            let hood: Vec<[f64; 3]> = found.iter().map(|&(_, j)| points[j as usize]).collect();
            (
                found.iter().map(|&(_, j)| j).collect::<Vec<u32>>(),
                fit_one(p, &normals[i], &hood),
            )
        })
        .unzip();
    // A boundary runs along the edge: a few gaps together (random sampling leaves one in a
    // few hundred points inside a face, now and then side by side) are no boundary, and on a
    // sphere or a cylinder their rows would measure the turn nothing else sees. Boundary
    // points are linked to their neighbours pointing the same way (within 60 degrees); the
    // runs of fewer than BOUNDARY_RUN are dropped.
    let outward: Vec<Vector3<f64>> = patches.iter().map(|p| Vector3::from(p.outward)).collect();
    let mut root: Vec<usize> = (0..patches.len()).collect();
    fn find(root: &mut [usize], mut i: usize) -> usize {
        while root[i] != i {
            root[i] = root[root[i]];
            i = root[i];
        }
        i
    }
    for (i, hood) in hoods.iter().enumerate() {
        if outward[i] == Vector3::zeros() {
            continue;
        }
        for &j in hood {
            let j = j as usize;
            if outward[j].dot(&outward[i]) > 0.5 {
                let (a, b) = (find(&mut root, i), find(&mut root, j));
                root[a] = b;
            }
        }
    }
    let mut size = vec![0usize; patches.len()];
    for (i, o) in outward.iter().enumerate() {
        if *o != Vector3::zeros() {
            let r = find(&mut root, i);
            size[r] += 1;
        }
    }
    for (i, patch) in patches.iter_mut().enumerate() {
        if outward[i] != Vector3::zeros() && size[find(&mut root, i)] < BOUNDARY_RUN {
            patch.outward = [0.0; 3];
        }
    }
    patches
}

/// Model points per parallel task of [`fit`].
const FIT_BLOCK: usize = 64;

/// Points within this relative difference of squared distance from the `k`-th neighbour are
/// tied with it ([`neighbourhood`]): far above the rounding of the model's coordinates
/// (~1e-15 relative at a few spacings from a point of a decimetre-sized part), far below any
/// real difference in distance.
const TIE: f64 = 1e-9;

/// The `k` nearest model points to `p` (itself included) and every point tied with the `k`-th,
/// nearest first, in `found`. A lattice-like model (a completed or a rendered face) has many
/// points at exactly the `k`-th distance; which of them a search keeps is decided by the last
/// bit of their coordinates, and a patch fitted to an arbitrary subset of a symmetric ring is
/// tilted and its boundary test swayed: the tracked pose then moved by 1e-5 m when the first
/// frame's camera pose moved by 1e-16 (a bag's quaternion round trip). Keeping the whole ring
/// makes the patch the same whichever way the rounding falls.
fn neighbourhood(index: &ModelIndex, p: &[f64; 3], k: usize, found: &mut Vec<(f64, u32)>) {
    let n = index.points().len();
    let mut want = k;
    loop {
        index.k_nearest(p, (want + 1).min(n), found);
        if found.len() <= k {
            return;
        }
        let edge = found[k - 1].0 * (1.0 + TIE);
        if found[found.len() - 1].0 > edge || found.len() == n {
            let keep = found.partition_point(|e| e.0 <= edge);
            found.truncate(keep.max(k));
            return;
        }
        want *= 2;
    }
}

/// A neighbour whose normal is within this cosine of the point's (either sign: a model's normals
/// may point either way) is on the point's surface or on a face parallel to it ([`one_side`]).
const PARALLEL: f64 = 0.866; // cos 30 degrees

/// A parallel neighbour steeper than this off the point's tangent plane, `|z| > SIDE_SLOPE rho`
/// (`z` along the normal, `rho` across it), lies on the other side of a thin sheet
/// ([`one_side`]). A smooth surface of curvature `kappa` rises `kappa rho^2 / 2` within the
/// neighbourhood, a slope `kappa rho / 2` below it while `rho < 0.54 / kappa` (a 20-point
/// neighbourhood spans about two spacings, well inside that on any surface the model samples
/// finely enough to fit); the other face of a sheet of thickness `t` is steeper while
/// `rho < 3.7 t`.
const SIDE_SLOPE: f64 = 0.268; // tan 15 degrees

/// The neighbourhood of model point `i` on its own side of the surface, in `found`: of its
/// `2k` nearest (and the points tied with the last), those not on the other face of a thin
/// sheet (a parallel neighbour off the tangent plane by more than [`SIDE_SLOPE`] of its
/// distance along it), the `k` nearest of them and every point tied with the `k`-th. A
/// neighbourhood wider than a sheet's thickness (a knife's blade, a door panel, the two
/// sides of a wall) would otherwise hold both faces, and its quadric would lie between them,
/// off both by half the thickness, its variance that of the thickness. Elsewhere the
/// neighbourhood is the `k` nearest points, as [`neighbourhood`] finds them.
fn one_side(
    index: &ModelIndex,
    normals: &[Vector3<f64>],
    i: usize,
    k: usize,
    found: &mut Vec<(f64, u32)>,
) {
    let points = index.points();
    let (p, n) = (Vector3::from(points[i]), &normals[i]);
    neighbourhood(index, &points[i], (2 * k).min(points.len()), found);
    found.retain(|&(dist_sq, j)| {
        let j = j as usize;
        let z = n.dot(&(Vector3::from(points[j]) - p));
        let rho = (dist_sq - z * z).max(0.0).sqrt();
        normals[j].dot(n).abs() < PARALLEL || z.abs() <= SIDE_SLOPE * rho
    });
    if found.len() > k {
        let edge = found[k - 1].0 * (1.0 + TIE);
        let keep = found.partition_point(|e| e.0 <= edge);
        found.truncate(keep);
    }
}

/// Fewest boundary points in a run ([`fit`]): an open edge of a one-view model has dozens.
pub const BOUNDARY_RUN: usize = 8;

/// The patch of the model point `m` with normal `n` over its neighbourhood `hood`.
fn fit_one(m: &[f64; 3], n: &Vector3<f64>, hood: &[[f64; 3]]) -> Patch {
    let n = n.normalize();
    // A tangent basis from the axis least aligned with n.
    let axis = if n.x.abs() < 0.9 {
        Vector3::x()
    } else {
        Vector3::y()
    };
    let t1 = n.cross(&axis).normalize();
    let t2 = n.cross(&t1);
    let frame = Matrix3::from_rows(&[t1.transpose(), t2.transpose(), n.transpose()]);
    let local: Vec<Vector3<f64>> = hood
        .iter()
        .map(|p| frame * (Vector3::from(*p) - Vector3::from(*m)))
        .collect();
    let radius = local
        .iter()
        .map(|v| v.x.hypot(v.y))
        .fold(0.0, f64::max)
        .max(f64::MIN_POSITIVE);
    // The quadric, else a plane, else a constant height: the most terms the points span,
    // keeping at least 2 degrees of freedom for the residual.
    let k = local.len();
    let (coef, params, rss) = [6usize, 3, 1]
        .into_iter()
        .filter(|&p| k >= p + 2 || p == 1)
        .find_map(|p| solve(&local, radius, p))
        .unwrap_or(([0.0; 6], 1, 0.0));
    let dof = k.saturating_sub(params).max(1);
    let centre = local
        .iter()
        .fold((0.0, 0.0), |(a, b), v| (a + v.x, b + v.y));
    let centre = (centre.0 / k as f64, centre.1 / k as f64);
    let reach = local
        .iter()
        .map(|v| (v.x - centre.0).hypot(v.y - centre.1))
        .fold(0.0, f64::max);
    let outward = match widest_gap(&local) {
        Some((gap, middle)) if gap > BOUNDARY_GAP => t1 * middle.cos() + t2 * middle.sin(),
        _ => Vector3::zeros(),
    };
    let r = frame;
    Patch {
        frame: [
            [r[(0, 0)], r[(0, 1)], r[(0, 2)]],
            [r[(1, 0)], r[(1, 1)], r[(1, 2)]],
            [r[(2, 0)], r[(2, 1)], r[(2, 2)]],
        ],
        coef,
        variance: params as f64 * rss / dof as f64,
        support: [centre.0, centre.1, reach],
        outward: [outward.x, outward.y, outward.z],
    }
}

/// The widest angle between consecutive neighbours around the patch's point in the tangent
/// plane (`local`: tangent coordinates, the point itself at the origin and skipped) and the
/// angle of its middle; `None` with fewer than two neighbours off the point.
fn widest_gap(local: &[Vector3<f64>]) -> Option<(f64, f64)> {
    let mut angles: Vec<f64> = local
        .iter()
        .filter(|v| v.x != 0.0 || v.y != 0.0)
        .map(|v| v.y.atan2(v.x))
        .collect();
    if angles.len() < 2 {
        return None;
    }
    angles.sort_by(f64::total_cmp);
    let tau = std::f64::consts::TAU;
    let last = angles[angles.len() - 1];
    // the gap from the last angle round to the first, then between neighbours
    let mut best = (angles[0] + tau - last, last);
    for w in angles.windows(2) {
        if w[1] - w[0] > best.0 {
            best = (w[1] - w[0], w[0]);
        }
    }
    Some((best.0, best.1 + 0.5 * best.0))
}

/// Least squares of `z` on the first `p` terms of `1, a, b, a^2, a b, b^2` (coordinates scaled
/// by `radius` for conditioning): `(c0 .. c5, p, RSS)`, or `None` when the points do not span
/// those terms.
fn solve(local: &[Vector3<f64>], radius: f64, p: usize) -> Option<([f64; 6], usize, f64)> {
    let terms = |v: &Vector3<f64>| -> SVector<f64, 6> {
        let (a, b) = (v.x / radius, v.y / radius);
        SVector::<f64, 6>::new(1.0, a, b, a * a, a * b, b * b)
    };
    let mut ata = SMatrix::<f64, 6, 6>::zeros();
    let mut atz = SVector::<f64, 6>::zeros();
    for v in local {
        let t = terms(v);
        ata += t * t.transpose();
        atz += t * v.z;
    }
    let mut ata = ata.view((0, 0), (p, p)).into_owned();
    let atz = atz.rows(0, p).into_owned();
    let chol = ata.clone().cholesky()?;
    let floor = MIN_PIVOT * (local.len() as f64).sqrt();
    if (0..p).any(|i| chol.l_dirty()[(i, i)] < floor) {
        return None;
    }
    // A ridge on the curvature terms: a neighbourhood that barely spans them (points near a
    // line, as on an extruded wall) would otherwise fit curvatures so ill-determined that
    // rounding in the model's coordinates moves the tracked pose (1e-16 m in, 1e-4 out).
    // Its weights (1, 1/2, 1) on (a^2, a b, b^2) penalise the curvature matrix's Frobenius
    // norm, which does not depend on the tangent basis (so neither does the fitted surface).
    for (i, w) in (3..p).zip([1.0, 0.5, 1.0]) {
        ata[(i, i)] += w * RIDGE * local.len() as f64;
    }
    let c = ata.cholesky()?.solve(&atz);
    let rss: f64 = local
        .iter()
        .map(|v| {
            let t = terms(v);
            let e = v.z - (0..p).map(|i| c[i] * t[i]).sum::<f64>();
            e * e
        })
        .sum();
    let (s1, s2) = (1.0 / radius, 1.0 / (radius * radius));
    let scale = [1.0, s1, s1, s2, s2, s2];
    let mut coef = [0.0; 6];
    for i in 0..p {
        coef[i] = c[i] * scale[i];
    }
    Some((coef, p, rss))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nn::SearchKind;

    fn index(points: &[[f64; 3]]) -> ModelIndex {
        ModelIndex::build(points, &SearchKind::KdTree).unwrap()
    }

    /// A cylinder's side sampled on a lattice: every patch away from the ends fits it exactly
    /// (to the fourth-order term), and its height is the distance from the cylinder for points
    /// along the surface, however far from the patch's own point they slide.
    #[test]
    fn a_cylinder_patch_measures_the_distance_from_the_cylinder() {
        let r = 0.035;
        let mut pts = Vec::new();
        for i in 0..90 {
            for j in 0..30 {
                let phi = i as f64 * std::f64::consts::TAU / 90.0;
                pts.push([r * phi.cos(), r * phi.sin(), -0.06 + 0.004 * j as f64]);
            }
        }
        let idx = index(&pts);
        let patches = fit(&idx, None);
        let k = 45 * 30 + 15; // phi = pi, z = 0
        let m = pts[k];
        let p = &patches[k];
        // a circle's fourth-order term over the ~9 mm neighbourhood: a few micrometres
        assert!(p.variance < 1e-10, "{}", p.variance);
        for (dphi, dr) in [(0.0, 0.0), (0.05, 0.001), (-0.08, -0.002), (0.03, 0.0)] {
            let phi = std::f64::consts::PI + dphi;
            let q = [(r + dr) * phi.cos(), (r + dr) * phi.sin(), 0.001];
            let d = [q[0] - m[0], q[1] - m[1], q[2] - m[2]];
            // outward normal along -x here; the sign of the patch is free
            let h = p.height(&d).abs();
            assert!(
                (h - dr.abs()).abs() < 2e-5,
                "dphi {dphi}: height {h} vs {dr}"
            );
        }
    }

    /// Where a neighbourhood spans two faces of a box (an edge), no quadric fits and the
    /// patch's variance is large; inside a face it is zero.
    #[test]
    fn an_edge_patch_has_a_large_variance() {
        let mut pts = Vec::new();
        for i in 0..=20 {
            for j in 0..=20 {
                let (a, b) = (0.004 * i as f64, 0.004 * j as f64);
                pts.push([a, b, 0.0]);
                if i > 0 {
                    pts.push([0.0, b, -a]);
                }
            }
        }
        let patches = fit(&index(&pts), None);
        let inside = pts
            .iter()
            .position(|p| (p[0] - 0.04).abs() < 1e-9 && (p[1] - 0.04).abs() < 1e-9)
            .unwrap();
        let edge = pts
            .iter()
            .position(|p| p[0] == 0.0 && (p[1] - 0.04).abs() < 1e-9 && p[2] == 0.0)
            .unwrap();
        assert!(patches[inside].variance < 1e-14);
        assert!(patches[edge].variance > 1e-6, "{}", patches[edge].variance);
    }

    /// At the edge of a sampled half-plane: the edge's points are boundaries pointing out of
    /// it, the others are not; the support disc ends about where the points do, so a point
    /// along the plane past it is `beyond` by its distance past the disc, one inside by 0,
    /// whatever its height.
    #[test]
    fn the_edge_of_a_half_plane() {
        let mut pts = Vec::new();
        for i in 0..=10 {
            for j in -10..=10 {
                pts.push([-0.004 * i as f64, 0.004 * j as f64, 0.0]);
            }
        }
        let patches = fit(&index(&pts), None);
        for (p, patch) in pts.iter().zip(&patches) {
            let o = Vector3::from(patch.outward);
            // the edge x = 0 (not its ends, which are corners of the lattice) points along +x
            if p[0] == 0.0 && p[1].abs() < 0.03 {
                assert!(o.x > 0.99, "{p:?}: {o}");
            }
            // inside, at least two spacings from every side
            if p[0] < -0.007 && p[0] > -0.033 && p[1].abs() < 0.033 {
                assert_eq!(o, Vector3::zeros(), "{p:?}");
            }
        }
        let k = pts.iter().position(|p| p[0] == 0.0 && p[1] == 0.0).unwrap();
        let p = &patches[k];
        assert_eq!(p.beyond(&[-0.004, 0.0, 0.003]), 0.0);
        let at = |x: f64| p.beyond(&[x, 0.0, 0.0]);
        assert!(at(0.01) > 0.0);
        assert!(
            (at(0.02) - at(0.01) - 0.01).abs() < 1e-4,
            "{} {}",
            at(0.01),
            at(0.02)
        );
    }

    /// A two-sided sheet 2 mm thick, each face a 2 mm lattice (a neighbourhood of 20 points
    /// spans ~4 mm, both faces): every patch inside fits its own face, exactly (height 0 at its
    /// own face, the thickness at the other, no variance), not the plane half-way between.
    #[test]
    fn a_thin_sheet_patch_fits_its_own_face() {
        let (t, s) = (0.002, 0.002);
        let mut pts = Vec::new();
        for i in 0..25 {
            for j in 0..25 {
                let (a, b) = (s * i as f64, s * j as f64);
                pts.push([a, b, 0.0]);
                // the other face's lattice shifted half a spacing: no point right above another
                pts.push([a + 0.5 * s, b + 0.5 * s, t]);
            }
        }
        let patches = fit(&index(&pts), None);
        let mut inside = 0;
        for (p, patch) in pts.iter().zip(&patches) {
            if p[0] < 0.01 || p[0] > 0.038 || p[1] < 0.01 || p[1] > 0.038 {
                continue;
            }
            inside += 1;
            let own = patch.height(&[0.003, -0.001, 0.0]);
            let across = if p[2] == 0.0 { t } else { -t };
            let other = patch.height(&[0.001, 0.002, across]).abs();
            assert!(own.abs() < 1e-12, "{p:?}: {own}");
            assert!((other - t).abs() < 1e-12, "{p:?}: {other}");
            assert!(patch.variance < 1e-20, "{p:?}: {}", patch.variance);
        }
        assert!(inside > 400, "{inside}");
    }

    /// Degenerate neighbourhoods fall back to fewer terms instead of wild coefficients: points
    /// on a line give a constant or a plane, a two-point model a constant.
    #[test]
    fn degenerate_neighbourhoods_fit_fewer_terms() {
        let line: Vec<[f64; 3]> = (0..30).map(|i| [0.003 * i as f64, 0.0, 0.0]).collect();
        for p in fit(&index(&line), None) {
            assert!(p.coef.iter().all(|c| c.is_finite()));
            assert_eq!(&p.coef[3..], &[0.0; 3]);
            assert!(p.variance.is_finite());
        }
        let two = [[0.0, 0.0, 0.0], [0.01, 0.0, 0.0]];
        for p in fit(&index(&two), None) {
            assert!(p.coef.iter().all(|c| c.is_finite()) && p.variance.is_finite());
        }
    }
}
