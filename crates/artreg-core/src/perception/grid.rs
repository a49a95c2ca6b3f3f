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
            [0, 1, 2].map(|a| (((p[a] - origin[a]) / cell) as i64).clamp(0, top[a]))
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

    /// The cell of `p`, clamped to the grid (truncation is the floor for the non-negative
    /// offsets, and clamps a negative one to 0 as the floor would: without SSE4.1, `floor` is
    /// a call into libm).
    fn cell_of(&self, p: &[f64; 3]) -> [i64; 3] {
        [0, 1, 2].map(|a| (((p[a] - self.origin[a]) / self.cell) as i64).clamp(0, self.top[a]))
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

    /// Calls `f` with the sorted position of every point in the cells that the cube
    /// `[p - radius, p + radius]` meets: a superset of the points within `radius` of `p`, which
    /// may lie anywhere, inside the grid's bounds or not.
    fn for_each_near(&self, p: &[f64; 3], radius: f64, mut f: impl FnMut(usize)) {
        let mut lo = [0i64; 3];
        let mut hi = [0i64; 3];
        for a in 0..3 {
            let from = floor_i64((p[a] - radius - self.origin[a]) / self.cell);
            let to = floor_i64((p[a] + radius - self.origin[a]) / self.cell);
            if to < 0 || from > self.top[a] {
                return;
            }
            lo[a] = from.max(0);
            hi[a] = to.min(self.top[a]);
        }
        for x in lo[0]..=hi[0] {
            for y in lo[1]..=hi[1] {
                for t in self.run(x, y, lo[2], hi[2]) {
                    f(t);
                }
            }
        }
    }

    /// Offers `best` every point nearer than `radius` to `p` (anywhere, inside the grid's
    /// bounds or not), ring by ring around the cell of `p`, until no point outside the rings
    /// searched can be nearer than `radius` or the k-th best.
    fn query(&self, p: &[f64; 3], radius: f64, best: &mut Best) {
        let bound = radius * radius;
        let mut cu = [0i64; 3];
        let mut rel = [0.0; 3];
        for a in 0..3 {
            rel[a] = p[a] - self.origin[a];
            // A query farther than `radius` from the grid's box has nothing in reach.
            let extent = (self.top[a] + 1) as f64 * self.cell;
            if rel[a] < -radius || rel[a] > extent + radius {
                return;
            }
            cu[a] = floor_i64(rel[a] / self.cell);
        }
        let top = self.top;
        // Rings of cells that can hold a point within `radius` of `p`.
        let rings = (radius / self.cell).ceil() as i64 + 1;
        let scan = |range: std::ops::Range<usize>, best: &mut Best| {
            for t in range {
                let d2 = dist2(p, &self.points[t]);
                if d2 < bound {
                    best.offer(d2, self.index[t]);
                }
            }
        };
        let mut r = 0i64;
        loop {
            let (x0, x1) = ((cu[0] - r).max(0), (cu[0] + r).min(top[0]));
            let (y0, y1) = ((cu[1] - r).max(0), (cu[1] + r).min(top[1]));
            let (z0, z1) = ((cu[2] - r).max(0), (cu[2] + r).min(top[2]));
            if x0 <= x1 && y0 <= y1 && z0 <= z1 {
                for x in x0..=x1 {
                    for y in y0..=y1 {
                        if (x - cu[0]).abs() == r || (y - cu[1]).abs() == r {
                            scan(self.run(x, y, z0, z1), best);
                        } else {
                            for z in [cu[2] - r, cu[2] + r] {
                                if (z0..=z1).contains(&z) {
                                    scan(self.run(x, y, z, z), best);
                                }
                            }
                        }
                    }
                }
            }
            // Every unseen point lies outside the cube of radius r around cu: at least this
            // far (less a rounding allowance for points on a cell face).
            let mut reach = f64::INFINITY;
            let mut whole = true;
            for a in 0..3 {
                reach = reach
                    .min(rel[a] - (cu[a] - r) as f64 * self.cell)
                    .min((cu[a] + r + 1) as f64 * self.cell - rel[a]);
                whole &= cu[a] - r <= 0 && cu[a] + r >= top[a];
            }
            let reach = (reach - 1e-9 * self.cell).max(0.0);
            if whole || reach >= radius || best.worst <= reach * reach {
                return;
            }
            r += 1;
            if r >= 2 && rings - r >= 2 {
                // Rings cost a binary search per column and z shell, O(r^3) in all: a query
                // with little in reach (a point far from the rest) scans the whole cube of
                // `radius` instead, one z run per column, O(rings^2), from scratch.
                best.clear();
                self.for_each_near(p, radius, |t| {
                    let d2 = dist2(p, &self.points[t]);
                    if d2 < bound {
                        best.offer(d2, self.index[t]);
                    }
                });
                return;
            }
        }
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

/// `floor(x)` as an integer, inline (`f64::floor` is a call into libm without SSE4.1), for
/// `|x| < 2^62`.
#[inline(always)]
pub(crate) fn floor_i64(x: f64) -> i64 {
    let t = x as i64;
    if (t as f64) > x {
        t - 1
    } else {
        t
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
/// Checks a cloud argument: finite coordinates and an index that fits a `u32`.
fn check_cloud(points: &[[f64; 3]], arg: &'static str) -> Result<()> {
    let max_points = (u32::MAX / 32) as usize;
    if points.len() > max_points {
        return Err(Error::Invalid {
            arg,
            message: format!("at most {max_points} points, got {}", points.len()),
        });
    }
    if points.iter().any(|p| p.iter().any(|v| !v.is_finite())) {
        return Err(Error::NonFinite { arg });
    }
    Ok(())
}

fn check_radius(radius: f64) -> Result<()> {
    if !(radius.is_finite() && radius > 0.0) {
        return Err(Error::Invalid {
            arg: "radius",
            message: format!("must be a positive finite length, got {radius}"),
        });
    }
    Ok(())
}

/// A grid over `points` with cells of `cell` (or none for an empty cloud).
fn grid_for(points: &[[f64; 3]], cell: f64) -> Option<Grid> {
    (!points.is_empty()).then(|| Grid::build(points, cell))
}

/// Most results (queries x k) [`knn_within`] returns.
pub const MAX_RESULTS: usize = 1 << 28;

/// The `k` nearest points of `reference` closer than `radius` to each of `queries` (exact;
/// ties to the lower index), as a kd-tree query with a distance bound gives.
///
/// Returns row-major `(queries, k)` indices and distances in ascending (distance, index)
/// order; slots beyond the points in reach hold `u32::MAX` and infinity. `cell` is the search
/// grid's cell side (default `radius`): any positive value gives the same result; about
/// twice the reference's point spacing is fastest when `radius` is much larger.
///
/// # Errors
/// [`Error::Invalid`] if `k` is 0, `queries x k` exceeds [`MAX_RESULTS`], or `radius` (or
/// `cell`) is not a positive finite length; [`Error::NonFinite`] if a coordinate is NaN or
/// infinite.
pub fn knn_within(
    reference: &[[f64; 3]],
    queries: &[[f64; 3]],
    k: usize,
    radius: f64,
    cell: Option<f64>,
) -> Result<(Vec<u32>, Vec<f64>)> {
    if k == 0 {
        return Err(Error::Invalid {
            arg: "k",
            message: "must be >= 1".to_owned(),
        });
    }
    // Q x k results are allocated up front: a k far beyond the reference's size would ask
    // for terabytes (and abort) instead of failing.
    if queries.len().checked_mul(k).is_none_or(|m| m > MAX_RESULTS) {
        return Err(Error::Invalid {
            arg: "k",
            message: format!(
                "{k} neighbours for {} queries exceed {MAX_RESULTS} results",
                queries.len()
            ),
        });
    }
    check_radius(radius)?;
    let cell = cell.unwrap_or(radius);
    if !(cell.is_finite() && cell > 0.0) {
        return Err(Error::Invalid {
            arg: "cell",
            message: format!("must be a positive finite length, got {cell}"),
        });
    }
    check_cloud(reference, "reference")?;
    check_cloud(queries, "queries")?;
    let mut indices = vec![u32::MAX; queries.len() * k];
    let mut distances = vec![f64::INFINITY; queries.len() * k];
    let Some(grid) = grid_for(reference, cell) else {
        return Ok((indices, distances));
    };
    let mut best = Best::new(k);
    for (q, p) in queries.iter().enumerate() {
        best.clear();
        grid.query(p, radius, &mut best);
        for (col, &(d2, j)) in best.items.iter().enumerate() {
            if j != u32::MAX {
                indices[q * k + col] = j;
                distances[q * k + col] = d2.sqrt();
            }
        }
    }
    Ok((indices, distances))
}

/// Every pair `(i, j)`, `i < j`, of `points` at most `radius` apart, sorted, as a kd-tree's
/// `query_pairs` finds them.
///
/// # Errors
/// [`Error::Invalid`] if `radius` is not a positive finite length; [`Error::NonFinite`] if a
/// coordinate is NaN or infinite.
pub fn pairs_within(points: &[[f64; 3]], radius: f64) -> Result<Vec<[u32; 2]>> {
    check_radius(radius)?;
    check_cloud(points, "points")?;
    let Some(grid) = grid_for(points, radius) else {
        return Ok(Vec::new());
    };
    let bound = radius * radius;
    let mut out = Vec::new();
    for (i, p) in points.iter().enumerate() {
        let i = i as u32;
        let first = out.len();
        grid.for_each_near(p, radius, |t| {
            let j = grid.index[t];
            if j > i && dist2(p, &grid.points[t]) <= bound {
                out.push([i, j]);
            }
        });
        out[first..].sort_unstable();
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::perception::testing::cloud;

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
    fn queries_within_a_radius_match_brute_force() {
        let reference = cloud(700, 11);
        // Queries inside and around the cloud, some far outside it.
        let mut queries = cloud(600, 12);
        queries.extend([[-1.0, 0.1, 0.0], [0.15, 0.15, 5.0], [0.3, 0.3, 0.005]]);
        for radius in [0.002, 0.01, 0.05, 3.0] {
            for (k, cell) in [(1, None), (4, None), (1, Some(0.004)), (3, Some(0.0007))] {
                let (idx, dist) = knn_within(&reference, &queries, k, radius, cell).unwrap();
                for (q, p) in queries.iter().enumerate() {
                    let mut want: Vec<(f64, u32)> = reference
                        .iter()
                        .enumerate()
                        .map(|(j, r)| (dist2(p, r), j as u32))
                        .filter(|&(d2, _)| d2 < radius * radius)
                        .collect();
                    want.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
                    want.resize(k, (f64::INFINITY, u32::MAX));
                    for (col, &(d2, j)) in want.iter().enumerate() {
                        assert_eq!(idx[q * k + col], j, "radius {radius} query {q}");
                        assert_eq!(dist[q * k + col], d2.sqrt());
                    }
                }
            }
            let pairs = pairs_within(&reference, radius).unwrap();
            let mut want = Vec::new();
            for i in 0..reference.len() {
                for j in i + 1..reference.len() {
                    if dist2(&reference[i], &reference[j]) <= radius * radius {
                        want.push([i as u32, j as u32]);
                    }
                }
            }
            assert_eq!(pairs, want, "radius {radius}");
        }
        assert!(knn_within(&reference, &queries, 0, 0.01, None).is_err());
        assert!(knn_within(&reference, &queries, 1, 0.0, None).is_err());
        assert!(knn_within(&reference, &queries, 1, 0.01, Some(-1.0)).is_err());
        assert!(pairs_within(&reference, f64::NAN).is_err());
        let (idx, _) = knn_within(&[], &queries, 2, 0.01, None).unwrap();
        assert!(idx.iter().all(|&j| j == u32::MAX));
        assert!(pairs_within(&[], 0.01).unwrap().is_empty());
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
}
