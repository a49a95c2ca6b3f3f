//! Perception's neighbour graph: exact k nearest neighbours of every point of a cloud among
//! the cloud's own points, and PCA normals from them (paper Sec. 3.4.1, region growing).
//!
//! The segmentation's cloud is one point per voxel (voxel means), a few thousand to a few tens
//! of thousands of points, and every point asks for its k = 8 nearest. A uniform grid answers
//! that from a few cells around the point, where a kd-tree (scipy's `cKDTree`) pays a tree
//! descent and a heap per query. The grid is stored by columns: the points sorted by (x cell,
//! y cell, z cell), a dense table of where each (x, y) column starts, so that a run of cells
//! along z is one binary search and one contiguous scan.
//!
//! Exactness: the cells are searched in rings of growing Chebyshev radius `r` around the query's
//! cell. Every point not yet seen lies outside the cube of cells searched, so it is at least as
//! far as that cube's nearest face; the search stops once the k-th best distance is no larger.
//! Ties are broken by the lower index, so the result is a pure function of the cloud, whatever
//! the cell. A ring holding more cells than the cloud has points (a very sparse cloud, or a
//! point far from the rest) is not walked: the query scans every point instead, which bounds
//! the cost of one query by that of brute force.

use crate::error::{Error, Result};

/// The column table holds at most this many columns per point (and at least
/// `MIN_COLUMNS`); a larger cloud extent grows the cell, which costs speed, never exactness.
const COLUMNS_PER_POINT: f64 = 16.0;
const MIN_COLUMNS: f64 = 4096.0;
/// Largest z cell index (they are stored as `u32`).
const MAX_Z_CELLS: f64 = (1u64 << 31) as f64;

/// A uniform grid over a cloud, stored by columns (see the module docs).
struct Grid {
    origin: [f64; 3],
    cell: f64,
    /// Largest cell index per axis (cells run from 0).
    top: [i64; 3],
    /// Points in (column, z cell, index) order, their z cells, columns and indices in the cloud.
    points: Vec<[f64; 3]>,
    z: Vec<u32>,
    columns: Vec<u32>,
    index: Vec<u32>,
    /// `starts[x * ny + y]..starts[x * ny + y + 1]` is column (x, y) in the sorted arrays.
    starts: Vec<u32>,
}

impl Grid {
    fn build(points: &[[f64; 3]], cell: f64) -> Grid {
        let mut origin = [f64::INFINITY; 3];
        let mut far = [f64::NEG_INFINITY; 3];
        for p in points {
            for a in 0..3 {
                origin[a] = origin[a].min(p[a]);
                far[a] = far[a].max(p[a]);
            }
        }
        let size = [far[0] - origin[0], far[1] - origin[1], far[2] - origin[2]];
        let columns = |c: f64| (size[0] / c + 1.0) * (size[1] / c + 1.0);
        let budget = (COLUMNS_PER_POINT * points.len() as f64).max(MIN_COLUMNS);
        let mut cell = cell.max(size[2] / MAX_Z_CELLS);
        while columns(cell) > budget {
            cell *= 1.5;
        }
        let top = [0, 1, 2].map(|a| (size[a] / cell).floor() as i64);
        let cell_of = |p: &[f64; 3]| -> [i64; 3] {
            [0, 1, 2].map(|a| (((p[a] - origin[a]) / cell).floor() as i64).clamp(0, top[a]))
        };
        let ny = top[1] + 1;
        let mut tagged: Vec<(u64, u32)> = points
            .iter()
            .enumerate()
            .map(|(i, p)| {
                let c = cell_of(p);
                (((c[0] * ny + c[1]) as u64) << 32 | c[2] as u64, i as u32)
            })
            .collect();
        tagged.sort_unstable();
        let n_columns = ((top[0] + 1) * ny) as usize;
        let mut starts = vec![0u32; n_columns + 1];
        for &(key, _) in &tagged {
            starts[(key >> 32) as usize + 1] += 1;
        }
        for c in 0..n_columns {
            starts[c + 1] += starts[c];
        }
        Grid {
            origin,
            cell,
            top,
            points: tagged.iter().map(|&(_, i)| points[i as usize]).collect(),
            z: tagged.iter().map(|&(key, _)| key as u32).collect(),
            columns: tagged.iter().map(|&(key, _)| (key >> 32) as u32).collect(),
            index: tagged.iter().map(|&(_, i)| i).collect(),
            starts,
        }
    }

    fn cell_of(&self, p: &[f64; 3]) -> [i64; 3] {
        [0, 1, 2]
            .map(|a| (((p[a] - self.origin[a]) / self.cell).floor() as i64).clamp(0, self.top[a]))
    }

    fn column(&self, x: i64, y: i64) -> usize {
        (x * (self.top[1] + 1) + y) as usize
    }

    /// Sorted positions of the points of column (x, y) with z cells in `z0..=z1` (in range).
    fn run(&self, x: i64, y: i64, z0: i64, z1: i64) -> std::ops::Range<usize> {
        let col = self.column(x, y);
        let (lo, hi) = (self.starts[col] as usize, self.starts[col + 1] as usize);
        let zs = &self.z[lo..hi];
        let a = zs.partition_point(|&z| (z as i64) < z0);
        let b = a + zs[a..].partition_point(|&z| (z as i64) <= z1);
        lo + a..lo + b
    }

    /// Completes `best` for the point at sorted position `q` (in cell `c`), which holds the
    /// best of every cell within Chebyshev radius `r`: rings `r + 1, ...` until no unseen
    /// point can be nearer than the k-th best (see the module docs).
    fn search_rings(&self, q: usize, c: [i64; 3], mut r: i64, best: &mut Best) {
        let p = &self.points[q];
        let n = self.points.len();
        let top = self.top;
        let scan = |range: std::ops::Range<usize>, best: &mut Best| {
            for t in range {
                if t != q {
                    best.offer(dist2(p, &self.points[t]), self.index[t]);
                }
            }
        };
        loop {
            // Every unseen point lies outside the cube of radius r: at least this far (less a
            // rounding allowance for points on a cell face).
            let mut reach = f64::INFINITY;
            let mut whole = true;
            for a in 0..3 {
                let rel = p[a] - self.origin[a];
                if c[a] - r > 0 {
                    reach = reach.min(rel - (c[a] - r) as f64 * self.cell);
                    whole = false;
                }
                if c[a] + r < top[a] {
                    reach = reach.min((c[a] + r + 1) as f64 * self.cell - rel);
                    whole = false;
                }
            }
            if whole {
                return;
            }
            let reach = (reach - 1e-9 * self.cell).max(0.0);
            if best.worst <= reach * reach {
                return;
            }
            r += 1;
            if clipped_cube(c, r, top) - clipped_cube(c, r - 1, top) > n as i64 {
                // A ring with more cells than there are points: scan every point.
                best.clear();
                scan(0..n, best);
                return;
            }
            let (z0, z1) = ((c[2] - r).max(0), (c[2] + r).min(top[2]));
            for x in (c[0] - r).max(0)..=(c[0] + r).min(top[0]) {
                for y in (c[1] - r).max(0)..=(c[1] + r).min(top[1]) {
                    if (x - c[0]).abs() == r || (y - c[1]).abs() == r {
                        scan(self.run(x, y, z0, z1), best);
                    } else {
                        for z in [c[2] - r, c[2] + r] {
                            if (0..=top[2]).contains(&z) {
                                scan(self.run(x, y, z, z), best);
                            }
                        }
                    }
                }
            }
        }
    }
}

/// The k best `(squared distance, index)` pairs seen so far, in ascending order; slots not
/// yet filled hold `(inf, u32::MAX)`.
struct Best {
    items: Vec<(f64, u32)>,
    /// The k-th squared distance (infinite until k are held).
    worst: f64,
}

impl Best {
    fn new(k: usize) -> Best {
        Best {
            items: vec![(f64::INFINITY, u32::MAX); k],
            worst: f64::INFINITY,
        }
    }

    #[inline(always)]
    fn offer(&mut self, d2: f64, i: u32) {
        if d2 > self.worst {
            return;
        }
        let item = (d2, i);
        let last = self.items.len() - 1;
        if !less(item, self.items[last]) {
            return;
        }
        // Insertion by shifting (k is small): no call, no allocation.
        let mut j = last;
        while j > 0 && less(item, self.items[j - 1]) {
            self.items[j] = self.items[j - 1];
            j -= 1;
        }
        self.items[j] = item;
        self.worst = self.items[last].0;
    }

    fn clear(&mut self) {
        self.items.fill((f64::INFINITY, u32::MAX));
        self.worst = f64::INFINITY;
    }
}

fn less(a: (f64, u32), b: (f64, u32)) -> bool {
    a.0 < b.0 || (a.0 == b.0 && a.1 < b.1)
}

#[inline(always)]
fn dist2(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    let (x, y, z) = (a[0] - b[0], a[1] - b[1], a[2] - b[2]);
    x * x + y * y + z * z
}

/// Number of cells of the cube of Chebyshev radius `r` around `c`, clipped to the grid.
fn clipped_cube(c: [i64; 3], r: i64, top: [i64; 3]) -> i64 {
    (0..3)
        .map(|a| (c[a] + r).min(top[a]) - (c[a] - r).max(0) + 1)
        .product()
}

/// The `k` nearest other points of every point of `points` (exact; ties to the lower index).
///
/// Returns row-major `(n, k + 1)` indices and distances (not squared): column 0 is the point
/// itself at distance 0 (as a kd-tree query of a cloud in itself gives), columns `1..=k` its
/// `k` nearest other points in ascending (distance, index) order. `cell` (metres) is the grid's
/// cell side: any positive value gives the same result; about twice the cloud's point spacing
/// is fastest.
///
/// # Errors
/// [`Error::Invalid`] if `k` is 0 or not less than the number of points, or `cell` is not a
/// positive finite number; [`Error::NonFinite`] if a coordinate is NaN or infinite.
pub fn knn_self(points: &[[f64; 3]], k: usize, cell: f64) -> Result<(Vec<u32>, Vec<f64>)> {
    let n = points.len();
    if k == 0 || k >= n {
        return Err(Error::Invalid {
            arg: "k",
            message: format!("must be in 1..{n} (the number of points), got {k}"),
        });
    }
    // (The column table's size, up to 16 columns a point, must fit a u32 too.)
    let max_points = (u32::MAX / 32) as usize;
    if n > max_points {
        return Err(Error::Invalid {
            arg: "points",
            message: format!("at most {max_points} points, got {n}"),
        });
    }
    if !(cell.is_finite() && cell > 0.0) {
        return Err(Error::Invalid {
            arg: "cell",
            message: format!("must be a positive finite length, got {cell}"),
        });
    }
    if points.iter().any(|p| p.iter().any(|v| !v.is_finite())) {
        return Err(Error::NonFinite { arg: "points" });
    }
    let grid = Grid::build(points, cell);
    let width = k + 1;
    let mut indices = vec![0u32; n * width];
    let mut distances = vec![0.0; n * width];
    let mut best = Best::new(k);
    let top = grid.top;
    let mut candidates: Vec<usize> = Vec::new();
    // Queries cell by cell, in the grid's order: the points of one cell share the cube of
    // 3 x 3 x 3 cells around it, gathered once (nine binary searches), and most find their k
    // nearest in it; the others go on ring by ring.
    let mut s = 0;
    while s < n {
        let c = grid.cell_of(&grid.points[s]);
        let col = grid.column(c[0], c[1]);
        let mut e = s + 1;
        while e < n && grid.columns[e] as usize == col && grid.z[e] == grid.z[s] {
            e += 1;
        }
        candidates.clear();
        let (z0, z1) = ((c[2] - 1).max(0), (c[2] + 1).min(top[2]));
        for x in (c[0] - 1).max(0)..=(c[0] + 1).min(top[0]) {
            for y in (c[1] - 1).max(0)..=(c[1] + 1).min(top[1]) {
                candidates.extend(grid.run(x, y, z0, z1));
            }
        }
        for q in s..e {
            let p = &grid.points[q];
            best.clear();
            for &t in &candidates {
                if t != q {
                    best.offer(dist2(p, &grid.points[t]), grid.index[t]);
                }
            }
            grid.search_rings(q, c, 1, &mut best);
            let i = grid.index[q] as usize;
            let row = i * width;
            indices[row] = i as u32;
            for (col, &(d2, j)) in best.items.iter().enumerate() {
                indices[row + 1 + col] = j;
                distances[row + 1 + col] = d2.sqrt();
            }
        }
        s = e;
    }
    Ok((indices, distances))
}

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

/// Connected component of each of `n` nodes over undirected `edges`, numbered by their
/// lowest node: node 0's component is 0, the component of the lowest node not in it 1, and so
/// on (the numbering of `scipy.sparse.csgraph.connected_components`). Union-find with path
/// halving and union by size: near-linear in the edges.
///
/// # Errors
/// [`Error::Invalid`] if an edge names a node `>= n`.
pub fn components(n: usize, edges: &[[u32; 2]]) -> Result<Vec<u32>> {
    if n > u32::MAX as usize {
        return Err(Error::Invalid {
            arg: "n",
            message: format!("at most {} nodes, got {n}", u32::MAX),
        });
    }
    if let Some(e) = edges
        .iter()
        .find(|e| e[0] as usize >= n || e[1] as usize >= n)
    {
        return Err(Error::Invalid {
            arg: "edges",
            message: format!("edge {e:?} names a node >= n = {n}"),
        });
    }
    let mut parent: Vec<u32> = (0..n as u32).collect();
    let mut size = vec![1u32; n];
    let find = |parent: &mut Vec<u32>, mut x: u32| -> u32 {
        while parent[x as usize] != x {
            let up = parent[parent[x as usize] as usize];
            parent[x as usize] = up;
            x = up;
        }
        x
    };
    for e in edges {
        let (a, b) = (find(&mut parent, e[0]), find(&mut parent, e[1]));
        if a != b {
            let (big, small) = if size[a as usize] >= size[b as usize] {
                (a, b)
            } else {
                (b, a)
            };
            parent[small as usize] = big;
            size[big as usize] += size[small as usize];
        }
    }
    // Number the roots in order of their lowest node.
    let mut number = vec![u32::MAX; n];
    let mut next = 0;
    let mut out = Vec::with_capacity(n);
    for x in 0..n as u32 {
        let root = find(&mut parent, x) as usize;
        if number[root] == u32::MAX {
            number[root] = next;
            next += 1;
        }
        out.push(number[root]);
    }
    Ok(out)
}

/// Pinhole intrinsics of a depth image: focal lengths and principal point, in pixels.
#[derive(Debug, Clone, Copy)]
pub struct Pinhole {
    /// Focal length along columns.
    pub fx: f64,
    /// Focal length along rows.
    pub fy: f64,
    /// Principal point column.
    pub cx: f64,
    /// Principal point row.
    pub cy: f64,
}

/// Kept pixels of an `h x w` depth image (row-major) on a silhouette, a depth jump or a depth
/// valley (`artreg.perception.gaps.boundary_pixels` documents the tests).
///
/// A kept pixel is a boundary pixel when a 4-neighbour is not kept or lies farther from it
/// in 3D than `jump_factor` pixel footprints (`max(z) / min(fx, fy)`), or when it or a
/// neighbour along the row (column) is a valley: deeper than the mean of the kept pixels
/// `stencil` away along the row (column) by more than `valley_depth`. One pass over the
/// image, comparing squared lengths (the mask can differ from a rooted comparison only for a
/// pair within rounding of the threshold).
///
/// # Errors
/// [`Error::Invalid`] if the slices do not hold `h * w` values or `stencil` is 0.
pub fn boundary_mask(
    depth: &[f64],
    keep: &[bool],
    h: usize,
    w: usize,
    camera: Pinhole,
    jump_factor: f64,
    valley_depth: f64,
    stencil: usize,
) -> Result<Vec<bool>> {
    if depth.len() != h * w || keep.len() != h * w {
        return Err(Error::Invalid {
            arg: "depth",
            message: format!("depth and keep must hold {h} x {w} values"),
        });
    }
    if stencil == 0 {
        return Err(Error::Invalid {
            arg: "valley_stencil",
            message: "must be >= 1".to_owned(),
        });
    }
    let rx: Vec<f64> = (0..w).map(|c| (c as f64 - camera.cx) / camera.fx).collect();
    let ry: Vec<f64> = (0..h).map(|r| (r as f64 - camera.cy) / camera.fy).collect();
    // |p_a - p_b| <= jump_factor * max(z) / f, squared (no root, no division per pixel).
    let scale = jump_factor / camera.fx.min(camera.fy);
    let far = |d2: f64, za: f64, zb: f64| {
        let lim = za.max(zb) * scale;
        d2 > lim * lim
    };
    let mut interior = keep.to_vec();
    for r in 0..h {
        let row = &depth[r * w..(r + 1) * w];
        let kept = &keep[r * w..(r + 1) * w];
        // Along the row: both points share the ray's y factor.
        for c in 0..w.saturating_sub(1) {
            let (za, zb) = (row[c], row[c + 1]);
            let cut = !(kept[c] && kept[c + 1]) || {
                let dx = za * rx[c] - zb * rx[c + 1];
                let dy = (za - zb) * ry[r];
                let dz = za - zb;
                far(dx * dx + dy * dy + dz * dz, za, zb)
            };
            if cut {
                interior[r * w + c] = false;
                interior[r * w + c + 1] = false;
            }
        }
        if r + 1 == h {
            continue;
        }
        // Down the column: both share the x factor.
        let below = &depth[(r + 1) * w..(r + 2) * w];
        let kept_below = &keep[(r + 1) * w..(r + 2) * w];
        for c in 0..w {
            let (za, zb) = (row[c], below[c]);
            let cut = !(kept[c] && kept_below[c]) || {
                let dx = (za - zb) * rx[c];
                let dy = za * ry[r] - zb * ry[r + 1];
                let dz = za - zb;
                far(dx * dx + dy * dy + dz * dz, za, zb)
            };
            if cut {
                interior[r * w + c] = false;
                interior[(r + 1) * w + c] = false;
            }
        }
    }
    let valley = |m: usize, lo: usize, hi: usize| -> bool {
        keep[m] && keep[lo] && keep[hi] && depth[m] - 0.5 * (depth[lo] + depth[hi]) > valley_depth
    };
    let st = stencil;
    if w > 2 * st {
        for r in 0..h {
            for c in st..w - st {
                let m = r * w + c;
                if valley(m, m - st, m + st) {
                    interior[m - 1] = false;
                    interior[m] = false;
                    interior[m + 1] = false;
                }
            }
        }
    }
    if h > 2 * st {
        for r in st..h - st {
            for c in 0..w {
                let m = r * w + c;
                if valley(m, m - st * w, m + st * w) {
                    interior[m - w] = false;
                    interior[m] = false;
                    interior[m + w] = false;
                }
            }
        }
    }
    Ok(keep.iter().zip(&interior).map(|(&k, &i)| k && !i).collect())
}

/// RANSAC scores: for each plane `(normals[h], offsets[h])`, how many `points` lie within
/// `threshold` of it (`|n . p + d| < threshold`, evaluated as `(x nx + y ny) + (z nz + d)`,
/// NumPy's order in `artreg.perception.plane.fit_plane`).
///
/// # Errors
/// [`Error::Invalid`] if `normals` and `offsets` differ in length.
pub fn plane_inlier_counts(
    points: &[[f64; 3]],
    normals: &[[f64; 3]],
    offsets: &[f64],
    threshold: f64,
) -> Result<Vec<u64>> {
    if normals.len() != offsets.len() {
        return Err(Error::Invalid {
            arg: "offsets",
            message: format!(
                "one per normal: {} normals, {} offsets",
                normals.len(),
                offsets.len()
            ),
        });
    }
    Ok(normals
        .iter()
        .zip(offsets)
        .map(|(n, &d)| {
            points
                .iter()
                .filter(|p| ((p[0] * n[0] + p[1] * n[1]) + (p[2] * n[2] + d)).abs() < threshold)
                .count() as u64
        })
        .collect())
}

/// Which segments `a[i] -> b[i]` (camera frame) pass in front of a farther surface or a hole
/// of the `h x w` depth image (`artreg.perception.gaps.crosses_gap` documents the test):
/// `samples` interior points per segment, each projected to its nearest pixel (ties to even,
/// as `numpy.rint`); a gap where the pixel has no depth or one more than `tolerance` behind
/// the sample. NumPy's arithmetic order, so the answer is the same.
///
/// # Errors
/// [`Error::Invalid`] if `a` and `b` differ in length or `depth` does not hold `h * w` values.
pub fn segment_gaps(
    a: &[[f64; 3]],
    b: &[[f64; 3]],
    depth: &[f64],
    h: usize,
    w: usize,
    camera: Pinhole,
    tolerance: f64,
    samples: usize,
) -> Result<Vec<bool>> {
    if a.len() != b.len() {
        return Err(Error::Invalid {
            arg: "end",
            message: format!("one per start: {} starts, {} ends", a.len(), b.len()),
        });
    }
    if depth.len() != h * w {
        return Err(Error::Invalid {
            arg: "depth",
            message: format!("must hold {h} x {w} values, got {}", depth.len()),
        });
    }
    let fractions: Vec<f64> = (1..=samples)
        .map(|k| k as f64 / (samples + 1) as f64)
        .collect();
    Ok(a.iter()
        .zip(b)
        .map(|(p, q)| {
            fractions.iter().any(|&s| {
                let x = p[0] + s * (q[0] - p[0]);
                let y = p[1] + s * (q[1] - p[1]);
                let z = p[2] + s * (q[2] - p[2]);
                if z <= 1e-9 {
                    return false;
                }
                let col = (camera.fx * x / z + camera.cx).round_ties_even();
                let row = (camera.fy * y / z + camera.cy).round_ties_even();
                if !(row >= 0.0 && row < h as f64 && col >= 0.0 && col < w as f64) {
                    return false;
                }
                let seen = depth[row as usize * w + col as usize];
                seen <= 0.0 || seen > z + tolerance
            })
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A seeded cloud: a jittered surface patch, a dense cluster, a few far points.
    fn cloud(n: usize, seed: u64) -> Vec<[f64; 3]> {
        let mut s = seed;
        let mut next = || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((s >> 11) as f64) / ((1u64 << 53) as f64)
        };
        (0..n)
            .map(|i| match i % 10 {
                0 => [next() * 2.0, next() * 2.0, next() * 2.0],
                1 | 2 => [
                    0.5 + 0.002 * next(),
                    0.5 + 0.002 * next(),
                    0.5 + 0.002 * next(),
                ],
                _ => [0.3 * next(), 0.3 * next(), 0.01 * next()],
            })
            .collect()
    }

    fn brute(points: &[[f64; 3]], k: usize) -> Vec<Vec<(f64, u32)>> {
        points
            .iter()
            .enumerate()
            .map(|(i, p)| {
                let mut all: Vec<(f64, u32)> = points
                    .iter()
                    .enumerate()
                    .filter(|&(j, _)| j != i)
                    .map(|(j, q)| (dist2(p, q), j as u32))
                    .collect();
                all.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
                all.truncate(k);
                all
            })
            .collect()
    }

    #[test]
    fn knn_matches_brute_force_for_any_cell() {
        let pts = cloud(600, 7);
        let k = 8;
        let truth = brute(&pts, k);
        for cell in [0.0005, 0.003, 0.05, 10.0] {
            let (idx, dist) = knn_self(&pts, k, cell).unwrap();
            for (i, row) in truth.iter().enumerate() {
                assert_eq!(idx[i * (k + 1)], i as u32);
                assert_eq!(dist[i * (k + 1)], 0.0);
                for (col, &(d2, j)) in row.iter().enumerate() {
                    assert_eq!(idx[i * (k + 1) + 1 + col], j, "cell {cell} point {i}");
                    assert_eq!(dist[i * (k + 1) + 1 + col], d2.sqrt());
                }
            }
        }
    }

    #[test]
    fn knn_ties_go_to_the_lower_index() {
        // A unit lattice: every interior point has 6 neighbours at distance 1.
        let pts: Vec<[f64; 3]> = (0..64)
            .map(|i| [(i % 4) as f64, ((i / 4) % 4) as f64, (i / 16) as f64])
            .collect();
        let (idx, _) = knn_self(&pts, 3, 1.0).unwrap();
        let truth = brute(&pts, 3);
        for (i, row) in truth.iter().enumerate() {
            let got: Vec<u32> = idx[i * 4 + 1..i * 4 + 4].to_vec();
            let want: Vec<u32> = row.iter().map(|x| x.1).collect();
            assert_eq!(got, want);
        }
    }

    #[test]
    fn knn_rejects_bad_input() {
        let pts = cloud(10, 1);
        assert!(knn_self(&pts, 0, 0.01).is_err());
        assert!(knn_self(&pts, 10, 0.01).is_err());
        assert!(knn_self(&pts, 3, 0.0).is_err());
        assert!(knn_self(&pts, 3, f64::NAN).is_err());
        let mut bad = pts.clone();
        bad[3][1] = f64::INFINITY;
        assert!(knn_self(&bad, 3, 0.01).is_err());
    }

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

    #[test]
    fn components_are_numbered_by_their_lowest_node() {
        // 0-3-5, 1-4, 2 alone, 6-7 (edges in any order and direction, a repeated edge).
        let edges = [[5, 3], [3, 0], [4, 1], [7, 6], [6, 7], [0, 3]];
        assert_eq!(components(8, &edges).unwrap(), vec![0, 1, 2, 0, 1, 0, 3, 3]);
        assert_eq!(components(3, &[]).unwrap(), vec![0, 1, 2]);
        assert!(components(3, &[[0, 3]]).is_err());
    }

    #[test]
    fn plane_counts_match_a_direct_count() {
        let pts = cloud(500, 3);
        let normals = [[0.0, 0.0, 1.0], [0.6, 0.0, 0.8], [1.0, 0.0, 0.0]];
        let offsets = [-0.005, 0.0, -1.0];
        let counts = plane_inlier_counts(&pts, &normals, &offsets, 0.01).unwrap();
        for (h, n) in normals.iter().enumerate() {
            let want = pts
                .iter()
                .filter(|p| (p[0] * n[0] + p[1] * n[1] + p[2] * n[2] + offsets[h]).abs() < 0.01)
                .count() as u64;
            assert_eq!(counts[h], want);
        }
        assert!(counts[0] > 100); // the patch at z in [0, 0.01] lies on the first plane
        assert!(plane_inlier_counts(&pts, &normals, &offsets[..2], 0.01).is_err());
    }

    #[test]
    fn segment_gaps_see_a_hole_and_a_farther_surface() {
        // A 5 x 5 image at 1 m, a hole at the centre pixel, a far pixel at (0, 0).
        let mut depth = vec![1.0; 25];
        depth[12] = 0.0;
        depth[0] = 1.5;
        let cam = Pinhole {
            fx: 10.0,
            fy: 10.0,
            cx: 2.0,
            cy: 2.0,
        };
        // On the surface: across the centre (the hole), along the bottom row (no gap), and
        // next to (0, 0) (farther); a segment in front of the surface (a gap behind it).
        let a = [
            [-0.1, 0.0, 1.0],
            [-0.2, 0.2, 1.0],
            [-0.2, -0.2, 1.0],
            [-0.2, 0.2, 0.9],
        ];
        let b = [
            [0.1, 0.0, 1.0],
            [0.2, 0.2, 1.0],
            [-0.2, -0.18, 1.0],
            [0.2, 0.2, 0.9],
        ];
        let gaps = segment_gaps(&a, &b, &depth, 5, 5, cam, 0.003, 5).unwrap();
        assert_eq!(gaps, vec![true, false, true, true]);
        assert!(segment_gaps(&a, &b[..2], &depth, 5, 5, cam, 0.003, 5).is_err());
    }
}
