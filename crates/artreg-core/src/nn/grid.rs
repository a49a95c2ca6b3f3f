//! An exact precomputed grid over the model frame: each cell keeps the few model points that
//! can be nearest to *any* query inside it, so a query scans a handful of points.
//!
//! Exactness (the argument the tests check against brute force). For a cell box `B` let
//! `U = min_q maxdist(B, q)` over model points `q`. A query `x` in `B` has its nearest model
//! point `p*` within `|x - q| <= maxdist(B, q)` for every `q`, so `|x - p*| <= U`, and
//! therefore `mindist(B, p*) <= |x - p*| <= U`. Keeping every `p` with `mindist(B, p) <= U`
//! keeps `p*` — and every point tied with it, since they are exactly as far — so the scan
//! returns the brute-force answer, lowest index on ties included.
//!
//! A second, independent test prunes far more off the surface: `p` is dropped when one of its
//! [`PRUNE_NEIGHBOURS`] nearest model neighbours `q` is strictly nearer than `p` to every point
//! of the box (the box lies beyond their bisector plane, so it misses `p`'s Voronoi cell and
//! `p` is nearest, or tied, nowhere in it). Off a flat face the U bound keeps a whole disc of
//! almost equidistant points; the bisectors keep only those whose Voronoi prisms cross the cell.
//!
//! Build. Cells are refined from the whole grid down by halving blocks: a child block's
//! candidates are a subset of its parent's (its `mindist` can only grow and its `U` only
//! shrink, a bisector that misses a box misses its sub-boxes), and any parent candidate `q`
//! gives a valid bound `U <= maxdist(child, q)`; so the parent list is filtered, never the
//! whole model. Rounding is made harmless by inflating each box by a tiny slack, `U` by a
//! relative `1e-9` and the bisector test by a margin far above rounding: all only add candidates.
//!
//! Cells with more than [`MAX_CANDIDATES`] candidates (deep inside a hollow model or far from
//! a dense one, where many points are almost equidistant; see also [`BLOCK_BUDGET`]) and cells
//! farther from the model than the margin are marked as fallback: their queries go to the
//! kd-tree, still exact. The margin is what the grid is for: the tracker asks for one gate, since
//! its queries at the sigma points are the inliers of the mean, within about a gate of the model.
//!
//! Query. One cell, its candidates in ascending model index, all scanned with a strict `<`
//! (the short lists make an early exit cost more than it saves), so the lowest index wins ties.

use super::kdtree::{dist_sq, KdTree};
use crate::error::{Error, Result};

/// Cells holding more candidates than this answer from the kd-tree instead.
pub const MAX_CANDIDATES: usize = 48;

/// A block of at most [`SMALL_BLOCK_CELLS`] cells whose candidate list is longer than this is
/// left to the kd-tree whole: its cells would almost surely exceed [`MAX_CANDIDATES`], and
/// refining it anyway is what dominates the build (it costs coverage, never exactness).
pub const BLOCK_BUDGET: usize = 16 * MAX_CANDIDATES;
/// See [`BLOCK_BUDGET`].
pub const SMALL_BLOCK_CELLS: usize = 64;

/// Cap on the grid's memory (cell table plus candidate lists), in bytes.
pub const MEMORY_CAP_BYTES: usize = 1 << 29;

/// The grid covers the model's bounding box grown on each side by
/// `max(MARGIN_CELLS * cell, MARGIN_FRACTION * largest extent, requested margin)` (the tracker
/// requests its gate, see `ModelIndex::build_with_margin`).
pub const MARGIN_CELLS: f64 = 3.0;
/// See [`MARGIN_CELLS`].
pub const MARGIN_FRACTION: f64 = 0.05;

/// Marks a cell whose queries go to the kd-tree.
const FALLBACK: u32 = u32::MAX;

// Candidate positions fit a u32 under the memory cap (4 B per entry).
const _: () = assert!(MEMORY_CAP_BYTES / 4 < FALLBACK as usize);

/// Relative inflation of `U^2`; rounding errors are ~1e-16, so this is a wide safety factor.
const U_SLACK: f64 = 1e-9;

/// Nearest neighbours of each model point whose bisectors prune a cell's candidates.
pub const PRUNE_NEIGHBOURS: usize = 12;

/// Blocks of at most this many cells are pruned by bisectors (larger ones by `U` alone).
pub const PRUNE_BLOCK_CELLS: usize = 64;

/// The exact grid. Indices refer to the model cloud the grid was built on.
#[derive(Debug, Clone)]
pub struct ExactGrid {
    origin: [f64; 3],
    cell: f64,
    inv_cell: f64,
    dims: [usize; 3],
    /// `dims` as `f64`, for the range test of a query.
    dims_f: [f64; 3],
    /// Per cell `[start, end]`: its candidates are `cand[start..end]`. `start == FALLBACK`
    /// sends queries to the tree.
    cells: Vec<[u32; 2]>,
    /// Candidates of all cells (model indices), each cell's in ascending order.
    cand: Vec<u32>,
    /// Slack added to every box on each side, so a query rounded into a cell is inside its box.
    slack: f64,
}

/// Where one query stands with respect to the grid.
pub enum Lookup {
    /// Inside the grid: the answer `(model index, dist_sq)`.
    Found(u32, f64),
    /// Outside the grid or in a fallback cell: ask the kd-tree.
    Fallback,
}

impl ExactGrid {
    /// Builds the grid for a non-empty, finite model with cell size `cell > 0` (checked by the
    /// caller). Errors when the grid would exceed [`MEMORY_CAP_BYTES`].
    /// `tree` is the kd-tree over the same points (for the bisector pruning's neighbours);
    /// `min_margin` (m) is the least margin wanted around the model.
    pub fn build(
        points: &[[f64; 3]],
        cell: f64,
        min_margin: f64,
        tree: &KdTree,
    ) -> Result<ExactGrid> {
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for p in points {
            for d in 0..3 {
                lo[d] = lo[d].min(p[d]);
                hi[d] = hi[d].max(p[d]);
            }
        }
        let extent = (0..3).map(|d| hi[d] - lo[d]).fold(0.0, f64::max);
        let margin = (MARGIN_CELLS * cell)
            .max(MARGIN_FRACTION * extent)
            .max(min_margin);
        let mut origin = [0.0; 3];
        let mut dims = [0usize; 3];
        let mut n_cells = 1.0f64;
        for d in 0..3 {
            origin[d] = lo[d] - margin;
            let n = ((hi[d] - lo[d] + 2.0 * margin) / cell).ceil().max(1.0);
            n_cells *= n;
            dims[d] = n.min(u32::MAX as f64) as usize;
        }
        let table_bytes = n_cells * std::mem::size_of::<[u32; 2]>() as f64;
        if !table_bytes.is_finite() || table_bytes > MEMORY_CAP_BYTES as f64 {
            return Err(too_large(cell, n_cells, table_bytes));
        }
        let n_cells = n_cells as usize;
        let scale = (0..3)
            .map(|d| {
                origin[d]
                    .abs()
                    .max((origin[d] + dims[d] as f64 * cell).abs())
            })
            .fold(0.0, f64::max);
        let mut grid = ExactGrid {
            origin,
            cell,
            inv_cell: 1.0 / cell,
            dims,
            dims_f: dims.map(|n| n as f64),
            cells: vec![[FALLBACK, 0]; n_cells],
            cand: Vec::new(),
            slack: 1e-6 * cell + 1e-12 * scale,
        };
        let k = PRUNE_NEIGHBOURS.min(points.len() - 1);
        let mut nbrs = Vec::with_capacity(points.len() * k);
        let mut found = Vec::with_capacity(k);
        for (i, p) in points.iter().enumerate() {
            tree.k_nearest_excluding(p, i as u32, k, &mut found);
            nbrs.extend(found.iter().map(|e| e.1));
            nbrs.resize((i + 1) * k, i as u32);
        }
        // Rounding bound for the bisector test: every squared distance here is below
        // `span^2`, and its rounding error is a few ulps of that.
        let span = (0..3).map(|d| dims[d] as f64 * cell).fold(0.0, f64::max) + scale;
        let mut builder = Builder {
            points,
            nbrs,
            k,
            prune_tol: 1e-10 * span * span,
            grid: &mut grid,
            margin_sq: margin * margin,
            arena: points
                .iter()
                .enumerate()
                .map(|(i, &p)| Cand { p, i: i as u32 })
                .collect(),
            min_sq: Vec::new(),
        };
        builder.refine([0, 0, 0], dims, 0, points.len())?;
        grid.cand.shrink_to_fit();
        Ok(grid)
    }

    /// Answers `q` from its cell, or says to fall back to the kd-tree.
    #[inline]
    pub fn lookup(&self, points: &[[f64; 3]], q: &[f64; 3]) -> Lookup {
        let fx = (q[0] - self.origin[0]) * self.inv_cell;
        let fy = (q[1] - self.origin[1]) * self.inv_cell;
        let fz = (q[2] - self.origin[2]) * self.inv_cell;
        // Written so that NaN fails the test and falls back.
        if !(fx >= 0.0
            && fy >= 0.0
            && fz >= 0.0
            && fx < self.dims_f[0]
            && fy < self.dims_f[1]
            && fz < self.dims_f[2])
        {
            return Lookup::Fallback;
        }
        let (ix, iy, iz) = (cell_of(fx), cell_of(fy), cell_of(fz));
        let [start, end] = self.cells[(ix * self.dims[1] + iy) * self.dims[2] + iz];
        if start == FALLBACK {
            return Lookup::Fallback;
        }
        let cands = &self.cand[start as usize..end as usize];
        let mut best_i = cands[0];
        let mut best_d = dist_sq(q, &points[best_i as usize]);
        // Ascending indices and a strict `<`: the first of tied points, the lowest index, wins.
        for &i in &cands[1..] {
            let d = dist_sq(q, &points[i as usize]);
            if d < best_d {
                best_i = i;
                best_d = d;
            }
        }
        Lookup::Found(best_i, best_d)
    }

    /// Candidates stored for the cell of `q` (`None` outside the grid or in a fallback cell).
    pub fn candidates_at(&self, q: &[f64; 3]) -> Option<usize> {
        let f = |d: usize| (q[d] - self.origin[d]) * self.inv_cell;
        let (fx, fy, fz) = (f(0), f(1), f(2));
        if !(fx >= 0.0 && fy >= 0.0 && fz >= 0.0) {
            return None;
        }
        let (ix, iy, iz) = (fx as usize, fy as usize, fz as usize);
        if ix >= self.dims[0] || iy >= self.dims[1] || iz >= self.dims[2] {
            return None;
        }
        let [start, end] = self.cells[(ix * self.dims[1] + iy) * self.dims[2] + iz];
        (start != FALLBACK).then_some((end - start) as usize)
    }

    /// Cell side in metres.
    pub fn cell(&self) -> f64 {
        self.cell
    }

    /// Number of cells in the grid.
    pub fn n_cells(&self) -> usize {
        self.cells.len()
    }

    /// Number of cells answered by the kd-tree instead.
    pub fn n_fallback_cells(&self) -> usize {
        self.cells.iter().filter(|c| c[0] == FALLBACK).count()
    }

    /// Heap bytes held by the grid.
    pub fn heap_bytes(&self) -> usize {
        self.cells.capacity() * std::mem::size_of::<[u32; 2]>()
            + self.cand.capacity() * std::mem::size_of::<u32>()
    }
}

/// The cell of a scaled coordinate `f` in `[0, dims)`: `round(f - 1/2)` by adding `1.5 * 2^52`
/// (where doubles are spaced by 1, the sum leaves the rounded integer in the low mantissa bits;
/// `dims < 2^26` by the memory cap), cheaper than a saturating
/// `as usize`. Equal to `floor(f)` except that an `f` exactly on a cell face may go to the cell
/// below: the face belongs to both closed cell boxes (inflated by `slack`), so either is exact.
#[inline(always)]
fn cell_of(f: f64) -> usize {
    const MAGIC: f64 = 6_755_399_441_055_744.0;
    (((f - 0.5) + MAGIC).to_bits() & 0xFFFF_FFFF) as usize
}

fn too_large(cell: f64, n_cells: f64, bytes: f64) -> Error {
    Error::Invalid {
        arg: "cell",
        message: format!(
            "a grid with cell = {cell:e} m needs {n_cells:.3e} cells (~{:.3e} MiB or more), over the \
             {} MiB memory cap; use a larger cell or the kd-tree",
            bytes / (1u64 << 20) as f64,
            MEMORY_CAP_BYTES >> 20
        ),
    }
}

/// A candidate during the build: its coordinates travel with it, so filtering a list streams
/// through memory instead of gathering from the model.
#[derive(Clone, Copy)]
struct Cand {
    p: [f64; 3],
    i: u32,
}

struct Builder<'a> {
    points: &'a [[f64; 3]],
    /// `k` nearest neighbours of each model point, flattened (padded with the point itself).
    nbrs: Vec<u32>,
    k: usize,
    /// A bisector prunes only with this much to spare (m^2): see [`Builder::dominated`].
    prune_tol: f64,
    grid: &'a mut ExactGrid,
    margin_sq: f64,
    /// A stack of candidate lists, one per recursion level: a block's list is
    /// `arena[start..end]` and its children's are appended above it (no allocation per block).
    arena: Vec<Cand>,
    /// Scratch: `mindist^2` from the current block to each entry of its parent's list.
    min_sq: Vec<f64>,
}

impl Builder<'_> {
    /// Refines the block of cells `[lo, hi)` whose candidates lie within `arena[start..end]`.
    fn refine(&mut self, lo: [usize; 3], hi: [usize; 3], start: usize, end: usize) -> Result<()> {
        let g = &*self.grid;
        let mut bmin = [0.0; 3];
        let mut bmax = [0.0; 3];
        for d in 0..3 {
            bmin[d] = g.origin[d] + lo[d] as f64 * g.cell - g.slack;
            bmax[d] = g.origin[d] + hi[d] as f64 * g.cell + g.slack;
        }
        let mut u_sq = f64::INFINITY;
        let mut near_sq = f64::INFINITY;
        self.min_sq.clear();
        for c in &self.arena[start..end] {
            let (mn, mx) = box_dist_sq(&bmin, &bmax, &c.p);
            u_sq = u_sq.min(mx);
            near_sq = near_sq.min(mn);
            self.min_sq.push(mn);
        }
        // The block's distance to the model (its nearest point is a candidate): beyond the
        // margin the tracker has gated the point out anyway, so leave it to the kd-tree.
        if near_sq > self.margin_sq {
            return Ok(());
        }
        let u_sq = u_sq * (1.0 + U_SLACK);
        let mine = self.arena.len();
        let sizes = [hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]];
        // Bisectors rarely cut a large block; testing them there only slows the build.
        let prune = sizes.iter().product::<usize>() <= PRUNE_BLOCK_CELLS;
        for k in start..end {
            if self.min_sq[k - start] <= u_sq {
                let c = self.arena[k];
                if !(prune && self.dominated(&bmin, &bmax, c)) {
                    self.arena.push(c);
                }
            }
        }
        let n_mine = self.arena.len() - mine;
        let result =
            if n_mine > BLOCK_BUDGET && sizes.iter().product::<usize>() <= SMALL_BLOCK_CELLS {
                Ok(())
            } else if sizes == [1, 1, 1] {
                self.store(lo, mine)
            } else {
                let d = (0..3).max_by_key(|&d| sizes[d]).unwrap_or(0);
                let mid = lo[d] + sizes[d] / 2;
                let (mut hi_a, mut lo_b) = (hi, lo);
                hi_a[d] = mid;
                lo_b[d] = mid;
                let end = self.arena.len();
                self.refine(lo, hi_a, mine, end)
                    .and_then(|()| self.refine(lo_b, hi, mine, end))
            };
        self.arena.truncate(mine);
        result
    }

    /// Whether some neighbour `q` of candidate `c` is strictly nearer than `c` to every point
    /// of the box, so that `c` is nearest to none of them (the box misses `c`'s Voronoi cell).
    ///
    /// `|x - p|^2 - |x - q|^2 = 2 y.e - |e|^2` with `y = x - p`, `e = q - p` is linear in `x`;
    /// its minimum over the box is at the corner picked by the signs of `e`. `c` is dropped only
    /// when that minimum exceeds `prune_tol`, far above the rounding of any computed squared
    /// distance, so a query's computed distances order `q` before `c` too (no tie is lost).
    /// Far from the surface this is what keeps a cell's list short: the U bound alone keeps a
    /// whole disc of almost equidistant points, the bisectors only those whose Voronoi prisms
    /// pass through the cell.
    #[inline]
    fn dominated(&self, bmin: &[f64; 3], bmax: &[f64; 3], c: Cand) -> bool {
        let p = c.p;
        let base = c.i as usize * self.k;
        self.nbrs[base..base + self.k].iter().any(|&j| {
            if j == c.i {
                return false;
            }
            let q = &self.points[j as usize];
            let mut f = 0.0;
            let mut e2 = 0.0;
            for d in 0..3 {
                let e = q[d] - p[d];
                let y = if e > 0.0 { bmin[d] } else { bmax[d] } - p[d];
                f += 2.0 * y * e;
                e2 += e * e;
            }
            f - e2 > self.prune_tol
        })
    }

    /// Stores the candidates `arena[mine..]` of one cell, in ascending model index.
    fn store(&mut self, ijk: [usize; 3], mine: usize) -> Result<()> {
        let n = self.arena.len() - mine;
        if n > MAX_CANDIDATES || n == 0 {
            return Ok(());
        }
        let g = &mut *self.grid;
        let start = g.cand.len();
        let bytes = g.cells.len() * 8 + (start + n) * 4;
        if bytes > MEMORY_CAP_BYTES {
            return Err(too_large(g.cell, g.cells.len() as f64, bytes as f64));
        }
        g.cand.extend(self.arena[mine..].iter().map(|e| e.i));
        g.cand[start..].sort_unstable();
        g.cells[(ijk[0] * g.dims[1] + ijk[1]) * g.dims[2] + ijk[2]] =
            [start as u32, (start + n) as u32];
        Ok(())
    }
}

/// `(mindist^2, maxdist^2)` from `p` to the box: to its nearest point and its farthest corner.
#[inline(always)]
fn box_dist_sq(bmin: &[f64; 3], bmax: &[f64; 3], p: &[f64; 3]) -> (f64, f64) {
    let (mut mn, mut mx) = (0.0, 0.0);
    for d in 0..3 {
        let (below, above) = (bmin[d] - p[d], p[d] - bmax[d]);
        let e = below.max(above).max(0.0);
        // The farthest face along `d` is the one `p` is not beyond: -below or -above.
        let f = (-below).max(-above);
        mn += e * e;
        mx += f * f;
    }
    (mn, mx)
}
