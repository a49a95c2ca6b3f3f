//! PCA normals of point neighbourhoods (paper Sec. 3.4.1, region growing).

use crate::error::{Error, Result};

/// Unit normal (facing `viewpoint`) and surface variation of each point from its neighbours.
///
/// `neighbours` is row-major `(n, m)` (each row the indices of a point's neighbourhood, the
/// point itself included, e.g. [`knn_self`]'s rows), `m >= 3`. The normal is the eigenvector
/// of the smallest eigenvalue `lambda` of the neighbourhood's covariance (divided by `m`); the
/// eigenvalue in closed form (the trigonometric solution of the characteristic cubic, Smith
/// 1961) and the vector as the longest cross product of two rows of `C - lambda I`, the z axis
/// for an isotropic neighbourhood. The surface variation is `lambda / trace(C)` in
/// `[0, 1/3]` (0 on a plane, 0 for a zero covariance).
///
/// # Errors
/// [`Error::Invalid`] if `m < 3`, `neighbours.len()` is not a multiple of `m` matching the
/// points, or an index is out of range.
pub fn pca_normals(
    points: &[[f64; 3]],
    neighbours: &[u32],
    m: usize,
    viewpoint: [f64; 3],
) -> Result<(Vec<[f64; 3]>, Vec<f64>)> {
    let n = points.len();
    if m < 3 || neighbours.len() != n * m {
        return Err(Error::Invalid {
            arg: "neighbours",
            message: format!(
                "must have shape ({n}, m >= 3), got {} values in rows of {m}",
                neighbours.len()
            ),
        });
    }
    if neighbours.iter().any(|&j| j as usize >= n) {
        return Err(Error::Invalid {
            arg: "neighbours",
            message: "must index into points".to_owned(),
        });
    }
    let mut normals = Vec::with_capacity(n);
    let mut variation = Vec::with_capacity(n);
    for (i, row) in neighbours.chunks_exact(m).enumerate() {
        let mut mean = [0.0; 3];
        for &j in row {
            for a in 0..3 {
                mean[a] += points[j as usize][a];
            }
        }
        for v in &mut mean {
            *v /= m as f64;
        }
        // The six distinct entries of sum d d^T, then the symmetric matrix divided by m.
        let mut s = [0.0; 6];
        for &j in row {
            let q = points[j as usize];
            let d = [q[0] - mean[0], q[1] - mean[1], q[2] - mean[2]];
            s[0] += d[0] * d[0];
            s[1] += d[0] * d[1];
            s[2] += d[0] * d[2];
            s[3] += d[1] * d[1];
            s[4] += d[1] * d[2];
            s[5] += d[2] * d[2];
        }
        let s = s.map(|x| x / m as f64);
        let cov = [[s[0], s[1], s[2]], [s[1], s[3], s[4]], [s[2], s[4], s[5]]];
        let (lam, mut v) = smallest_eigenvector(&cov);
        let p = points[i];
        let sight = [
            viewpoint[0] - p[0],
            viewpoint[1] - p[1],
            viewpoint[2] - p[2],
        ];
        if v[0] * sight[0] + v[1] * sight[1] + v[2] * sight[2] < 0.0 {
            v = [-v[0], -v[1], -v[2]];
        }
        normals.push(v);
        let trace = cov[0][0] + cov[1][1] + cov[2][2];
        let s = if trace > 0.0 { lam / trace } else { 0.0 };
        variation.push(s.clamp(0.0, 1.0 / 3.0));
    }
    Ok((normals, variation))
}

/// Smallest eigenvalue and its unit eigenvector of a symmetric 3x3 matrix (see
/// [`pca_normals`]).
fn smallest_eigenvector(c: &[[f64; 3]; 3]) -> (f64, [f64; 3]) {
    let m = (c[0][0] + c[1][1] + c[2][2]) / 3.0;
    let mut k = *c;
    for (a, row) in k.iter_mut().enumerate() {
        row[a] -= m;
    }
    let p = (k.iter().flatten().map(|x| x * x).sum::<f64>() / 6.0).sqrt();
    let safe = if p > 0.0 { p } else { 1.0 };
    let b = k.map(|row| row.map(|x| x / safe));
    let det = b[0][0] * (b[1][1] * b[2][2] - b[1][2] * b[2][1])
        - b[0][1] * (b[1][0] * b[2][2] - b[1][2] * b[2][0])
        + b[0][2] * (b[1][0] * b[2][1] - b[1][1] * b[2][0]);
    let phi = (det / 2.0).clamp(-1.0, 1.0).acos() / 3.0;
    // The roots are m + 2p cos(phi + 2 pi j / 3); j = 1 is the smallest.
    let lam = m + 2.0 * p * (phi + 2.0 * std::f64::consts::PI / 3.0).cos();
    let mut a = *c;
    for (i, row) in a.iter_mut().enumerate() {
        row[i] -= lam;
    }
    let cross = |u: [f64; 3], w: [f64; 3]| {
        [
            u[1] * w[2] - u[2] * w[1],
            u[2] * w[0] - u[0] * w[2],
            u[0] * w[1] - u[1] * w[0],
        ]
    };
    let mut best = [0.0; 3];
    let mut best_norm = -1.0;
    for (u, w) in [(0, 1), (0, 2), (1, 2)] {
        let v = cross(a[u], a[w]);
        let norm = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        // Strictly longer: the first of equal lengths wins (as numpy's argmax).
        if norm > best_norm {
            best = v;
            best_norm = norm;
        }
    }
    if best_norm > 1e-30 {
        (lam, best.map(|x| x / best_norm))
    } else {
        (lam, [0.0, 0.0, 1.0])
    }
}
#[cfg(test)]
mod tests {
    use super::*;
    use crate::perception::knn_self;
    use crate::perception::testing::cloud;

    #[test]
    fn normals_of_a_tilted_plane_and_a_line() {
        // Points on the plane z = 0.5 x: normal (-0.5, 0, 1) / |.|, facing the viewpoint.
        let pts: Vec<[f64; 3]> = (0..100)
            .map(|i| {
                let (x, y) = ((i % 10) as f64 * 0.01, (i / 10) as f64 * 0.01);
                [x, y, 0.5 * x]
            })
            .collect();
        let (idx, _) = knn_self(&pts, 8, 0.01).unwrap();
        let (nrm, var) = pca_normals(&pts, &idx, 9, [0.0, 0.0, 5.0]).unwrap();
        let want = [-0.5 / 1.25f64.sqrt(), 0.0, 1.0 / 1.25f64.sqrt()];
        for (v, s) in nrm.iter().zip(&var) {
            for a in 0..3 {
                assert!((v[a] - want[a]).abs() < 1e-9, "{v:?}");
            }
            assert!(s.abs() < 1e-12);
        }
        // Seen from below, the normals flip.
        let (down, _) = pca_normals(&pts, &idx, 9, [0.0, 0.0, -5.0]).unwrap();
        assert!(down.iter().all(|v| (v[2] + want[2]).abs() < 1e-9));
        // A zero covariance (all neighbours one point) gives the z axis and no variation.
        let same = vec![[1.0, 2.0, 3.0]; 4];
        let (nrm, var) =
            pca_normals(&same, &[0, 1, 2, 1, 2, 3, 2, 3, 0, 3, 0, 1], 3, [0.0; 3]).unwrap();
        assert!(nrm.iter().all(|v| v[2].abs() == 1.0) && var.iter().all(|&s| s == 0.0));
    }

    #[test]
    fn normals_reject_bad_neighbours() {
        let pts = cloud(10, 2);
        assert!(pca_normals(&pts, &[0, 1], 2, [0.0; 3]).is_err());
        assert!(pca_normals(&pts, &[0; 29], 3, [0.0; 3]).is_err());
        let mut nb = vec![0u32; 30];
        nb[5] = 10;
        assert!(pca_normals(&pts, &nb, 3, [0.0; 3]).is_err());
    }
}
