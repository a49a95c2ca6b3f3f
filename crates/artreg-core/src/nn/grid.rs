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
//! Query. One cell, its candidates in ascending model index, all scanned (the short lists make
//! an early exit cost more than it saves). A cell stores its candidates' coordinates itself, in
//! single precision, relative to the cell centre and in cell units, four to a 64-byte [`Chunk`]
//! (x, y, z and model index as lanes): a query streams through one or a few cache lines instead
//! of gathering each candidate from the model, and the four lanes of a chunk are one SIMD
//! operation each (SSE2, which every x86-64 has). The f32 distances only *screen*: the answer
//! is the f64 distance of the model point, as before. See [`ExactGrid::lookup`] for why the
//! screen never changes the answer (index and distance equal brute force, bit for bit).

use super::kdtree::{dist_sq, KdTree};
use crate::error::{Error, Result};

/// Cells holding more candidates than this answer from the kd-tree instead.
pub const MAX_CANDIDATES: usize = 48;

/// Candidates per [`Chunk`] (SIMD lanes).
const LANES: usize = 4;

// A candidate's slot within its cell lives in the low `SLOT_BITS` bits of its screening key.
const SLOT_BITS: u32 = 6;
const SLOT_MASK: u32 = (1 << SLOT_BITS) - 1;
const _: () = assert!(MAX_CANDIDATES.div_ceil(LANES) * LANES <= 1 << SLOT_BITS);

/// Coordinate of the empty lanes of a cell's last chunk (cell units): its squared distance from
/// any query (~3e30) is finite and above that of every real candidate (the grid is at most
/// `2^26` cells a side by the memory cap).
const PAD_COORD: f32 = 1e15;
/// Model index of an empty lane.
const PAD_INDEX: u32 = u32::MAX;

/// Width of the screening window relative to `3 + K`, `K` the least key (see
/// [`ExactGrid::lookup`]): 5x what the rounding bound needs.
const SCREEN_REL: f32 = 1.0 / 16384.0;

/// Four candidates of one cell: coordinates relative to the cell centre in cell units (f32),
/// and their model indices. One 64-byte cache line.
#[derive(Debug, Clone, Copy)]
#[repr(C, align(64))]
struct Chunk {
    x: [f32; LANES],
    y: [f32; LANES],
    z: [f32; LANES],
    index: [u32; LANES],
}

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

// Chunk positions fit a u32 under the memory cap (64 B per chunk).
const _: () = assert!(MEMORY_CAP_BYTES / 64 < FALLBACK as usize);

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
    /// Per cell `[start, end]`: its candidates are `chunks[start..end]`. `start == FALLBACK`
    /// sends queries to the tree.
    cells: Vec<[u32; 2]>,
    /// Candidates of all cells, each cell's in ascending model index (empty lanes last).
    chunks: Vec<Chunk>,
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
            chunks: Vec::new(),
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
        grid.chunks.shrink_to_fit();
        Ok(grid)
    }

    /// `q`'s coordinate `d` in cell units from the grid origin: the same rounding for queries
    /// and for the stored candidates.
    #[inline(always)]
    fn scaled(&self, q: &[f64; 3], d: usize) -> f64 {
        (q[d] - self.origin[d]) * self.inv_cell
    }

    /// The candidates of `q`'s cell and `q` relative to the cell centre in cell units (f32),
    /// or `None` outside the grid (NaN included) and in a fallback cell.
    #[inline(always)]
    fn cell_query(&self, q: &[f64; 3]) -> Option<(&[Chunk], [f32; 3])> {
        let fx = self.scaled(q, 0);
        let fy = self.scaled(q, 1);
        let fz = self.scaled(q, 2);
        // Written so that NaN fails the test and falls back.
        if !(fx >= 0.0
            && fy >= 0.0
            && fz >= 0.0
            && fx < self.dims_f[0]
            && fy < self.dims_f[1]
            && fz < self.dims_f[2])
        {
            return None;
        }
        let (ix, iy, iz) = (cell_of(fx), cell_of(fy), cell_of(fz));
        let [start, end] = self.cells[(ix * self.dims[1] + iy) * self.dims[2] + iz];
        if start == FALLBACK {
            return None;
        }
        let u = [
            centred(fx, ix) as f32,
            centred(fy, iy) as f32,
            centred(fz, iz) as f32,
        ];
        Some((&self.chunks[start as usize..end as usize], u))
    }

    /// Answers `q` from its cell, or says to fall back to the kd-tree.
    ///
    /// The candidates are screened in f32 and the answer is settled in f64, so it is the
    /// brute-force answer bit for bit (index, lowest on ties, and the f64 `dist_sq`).
    ///
    /// Why the screen is safe. In cell units about the cell centre let `u` be the query
    /// (`|u_k| <= 1/2`), `v_j` candidate `j` and `T_j = |u - v_j|^2`, exactly. Its key is
    /// `k_j = fl32(1 + e_j)` with `e_j` the f32 squared distance of the f32-rounded `u` and
    /// `v_j` (their f64 values carry `< 2^-25` cells of rounding for any grid under the memory
    /// cap). The f32 roundings of the inputs (`2^-24` of `|u_k| + |v_jk|` each), of the
    /// difference, the squares, the sums and the `1 +` give
    /// `|k_j - (1 + T_j)| <= 25 * 2^-24 * (3 + T_j)` (with `sum_k (|u_k| + |v_jk|)^2 <=
    /// 2 (3 + T_j)`), and the f64 distance the answer is decided by is `T_j (1 + t_j)` (times the
    /// fixed `cell^-2`) with `|t_j| <= 5 * 2^-53`. Let `K` be the least key with its low
    /// [`SLOT_BITS`] cleared (a cut of `<= 2^-17` relative). The brute-force answer, and every
    /// point tied with it in f64, is no farther in exact terms than the candidate of `K`, so
    /// its key is at most `K + (3 + K) * 180 * 2^-24`; the window `K + (3 + K) * 2^-14`
    /// ([`SCREEN_REL`], rounded in f32) holds it with room to spare (5x). When one key is
    /// inside the window it is the answer; otherwise (points equidistant to ~1e-4 of a cell,
    /// almost never off a lattice) the candidates inside are compared in f64 in ascending
    /// model index with a strict `<`, as the brute force does.
    ///
    /// A key is the bit pattern of a positive f32 with the candidate's slot in the cell in its
    /// low [`SLOT_BITS`] bits (positive floats order as their bits do), so one `minps` per lane
    /// finds the nearest slot with no index bookkeeping; per lane the two least keys are kept,
    /// which tells whether another key lies inside the window.
    #[inline(always)]
    pub fn lookup(&self, points: &[[f64; 3]], q: &[f64; 3]) -> Lookup {
        let Some((chunks, u)) = self.cell_query(q) else {
            return Lookup::Fallback;
        };
        let (best, unique) = screen(&u, chunks);
        if unique {
            let slot = (best.to_bits() & SLOT_MASK) as usize;
            let i = chunks[slot / LANES].index[slot % LANES];
            return Lookup::Found(i, dist_sq(q, &points[i as usize]));
        }
        let window_key = window_key(best);
        // Near tie: settle the candidates inside the window in f64.
        let mut best_i = u32::MAX;
        let mut best_d = f64::INFINITY;
        let mut slots = FIRST_SLOTS;
        for ch in chunks {
            let keys = screen_keys(&u, ch, &mut slots);
            for (&key, &i) in keys.iter().zip(&ch.index) {
                if key <= window_key {
                    let d = dist_sq(q, &points[i as usize]);
                    if d < best_d {
                        best_i = i;
                        best_d = d;
                    }
                }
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
        (start != FALLBACK).then(|| {
            self.chunks[start as usize..end as usize]
                .iter()
                .flat_map(|c| c.index)
                .filter(|&i| i != PAD_INDEX)
                .count()
        })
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
            + self.chunks.capacity() * std::mem::size_of::<Chunk>()
    }
}

/// A scaled coordinate `f` relative to the centre of its cell `i` (cell units, `|.| <= 1/2`).
#[inline(always)]
fn centred(f: f64, i: usize) -> f64 {
    f - (i as f64 + 0.5)
}

/// The least screening key of the `chunks` of a cell for the centred query `u`, and whether
/// it is the only key at or below the window it opens (see [`ExactGrid::lookup`]).
#[inline(always)]
fn screen(u: &[f32; 3], chunks: &[Chunk]) -> (f32, bool) {
    // Per lane the least and the second-least key.
    let mut first = [f32::INFINITY; LANES];
    let mut second = [f32::INFINITY; LANES];
    let mut slots = FIRST_SLOTS;
    for ch in chunks {
        // Without the barrier LLVM's loop vectorizer interleaves four chunks through scalar
        // gathers (slower than scalar code); with it the SLP vectorizer maps the four lanes of
        // a chunk onto one SSE register, as meant.
        let keys = screen_keys(u, std::hint::black_box(ch), &mut slots);
        for l in 0..LANES {
            let k = keys[l];
            // Written so that the SLP vectorizer sees `maxps`, `minps`, `minps`.
            let hi = if k < first[l] { first[l] } else { k };
            let lo = if k < first[l] { k } else { first[l] };
            second[l] = if hi < second[l] { hi } else { second[l] };
            first[l] = lo;
        }
    }
    let pair = [
        if first[0] < first[2] {
            first[0]
        } else {
            first[2]
        },
        if first[1] < first[3] {
            first[1]
        } else {
            first[3]
        },
    ];
    let best = if pair[0] < pair[1] { pair[0] } else { pair[1] };
    let window_key = window_key(best);
    // The keys at or below the window are among the two least of each lane; `best` is one.
    let mut inside = [0u32; LANES];
    for l in 0..LANES {
        inside[l] = u32::from(first[l] <= window_key) + u32::from(second[l] <= window_key);
    }
    (best, inside.iter().sum::<u32>() == 1)
}

/// The screening key above which no candidate can be nearer in f64 than the one of key `best`
/// (see [`ExactGrid::lookup`]): `K + (3 + K) * SCREEN_REL` for `K` the value of `best` without
/// its slot bits, with every slot bit set.
#[inline(always)]
fn window_key(best: f32) -> f32 {
    let near = f32::from_bits(best.to_bits() & !SLOT_MASK);
    let window = near + (3.0 + near) * SCREEN_REL;
    f32::from_bits(window.to_bits() | SLOT_MASK)
}

/// The slots of a cell's first chunk.
const FIRST_SLOTS: [u32; LANES] = [0, 1, 2, 3];

/// The screening keys of the chunk whose lanes are the cell's `slots` (advanced to the next
/// chunk's), for the centred query `u`: per lane `1 + e` (`e` the f32 squared distance; the 1
/// keeps every key a normal float, so flush-to-zero modes set by other libraries cannot merge
/// keys) with the slot in the low [`SLOT_BITS`] bits. Keys are positive floats, which order as
/// their bit patterns do (see [`ExactGrid::lookup`]).
#[inline(always)]
fn screen_keys(u: &[f32; 3], ch: &Chunk, slots: &mut [u32; LANES]) -> [f32; LANES] {
    let mut keys = [0f32; LANES];
    for l in 0..LANES {
        let dx = u[0] - ch.x[l];
        let dy = u[1] - ch.y[l];
        let dz = u[2] - ch.z[l];
        let d = 1.0 + (dx * dx + dy * dy + dz * dz);
        keys[l] = f32::from_bits((d.to_bits() & !SLOT_MASK) | slots[l]);
        slots[l] += LANES as u32;
    }
    keys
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
        let start = g.chunks.len();
        let n_chunks = n.div_ceil(LANES);
        let bytes = g.cells.len() * 8 + (start + n_chunks) * std::mem::size_of::<Chunk>();
        if bytes > MEMORY_CAP_BYTES {
            return Err(too_large(g.cell, g.cells.len() as f64, bytes as f64));
        }
        let cands = &mut self.arena[mine..];
        cands.sort_unstable_by_key(|c| c.i);
        for group in cands.chunks(LANES) {
            let mut ch = Chunk {
                x: [PAD_COORD; LANES],
                y: [PAD_COORD; LANES],
                z: [PAD_COORD; LANES],
                index: [PAD_INDEX; LANES],
            };
            for (l, c) in group.iter().enumerate() {
                ch.x[l] = centred(g.scaled(&c.p, 0), ijk[0]) as f32;
                ch.y[l] = centred(g.scaled(&c.p, 1), ijk[1]) as f32;
                ch.z[l] = centred(g.scaled(&c.p, 2), ijk[2]) as f32;
                ch.index[l] = c.i;
            }
            g.chunks.push(ch);
        }
        g.cells[(ijk[0] * g.dims[1] + ijk[1]) * g.dims[2] + ijk[2]] =
            [start as u32, (start + n_chunks) as u32];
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

// The tests' seeded generator.
#[cfg(test)]
#[path = "../../tests/common/rng.rs"]
mod test_rng;

#[cfg(test)]
mod tests {
    use super::*;

    use test_rng::Rng;

    /// Index (lowest on ties) and f64 squared distance of the nearest point, by a full scan.
    fn brute(points: &[[f64; 3]], q: &[f64; 3]) -> (u32, f64) {
        let mut best = (0, f64::INFINITY);
        for (i, p) in points.iter().enumerate() {
            let d = dist_sq(q, p);
            if d < best.1 {
                best = (i as u32, d);
            }
        }
        best
    }

    /// The f32 screen against brute force where it is hardest: queries on the bisector of their
    /// two nearest model points and moved off it by 1e-13 to 1e-4 m (a 5 mm cell: the window is
    /// ~1e-7 m wide), at cube centres of a lattice (exact 8-way ties in reals), for a model at the
    /// origin and one 1 km away. Every answer, index and distance bits, equals brute force, and
    /// both paths (the screen alone, the f64 tie-break) are taken.
    #[test]
    fn screened_lookups_equal_brute_force_at_near_ties() {
        let cell = 0.005;
        for offset in [[0.0; 3], [1000.0, -2000.0, 500.0]] {
            let mut rng = Rng(42);
            let mut points: Vec<[f64; 3]> = (0..400)
                .map(|_| [0.0, 1.0, 2.0].map(|k: f64| offset[k as usize] + 0.06 * rng.next_f64()))
                .collect();
            for i in 0..5 {
                for j in 0..5 {
                    for k in 0..5 {
                        let l = [i, j, k].map(|v| 0.07 + 0.01 * v as f64);
                        points.push([0, 1, 2].map(|d| offset[d] + l[d]));
                    }
                }
            }
            let tree = KdTree::build(&points);
            let grid = ExactGrid::build(&points, cell, 0.02, &tree).unwrap();
            let mut queries = Vec::new();
            for _ in 0..300 {
                let q = [0, 1, 2].map(|d| offset[d] - 0.01 + 0.14 * rng.next_f64());
                // Its two nearest model points a and b; q moved onto their bisector.
                let mut by_dist: Vec<usize> = (0..points.len()).collect();
                by_dist
                    .sort_by(|&i, &j| dist_sq(&q, &points[i]).total_cmp(&dist_sq(&q, &points[j])));
                let (a, b) = (points[by_dist[0]], points[by_dist[1]]);
                let e = [0, 1, 2].map(|d| b[d] - a[d]);
                let e2 = e.iter().map(|v| v * v).sum::<f64>();
                let lambda = (dist_sq(&q, &b) - dist_sq(&q, &a)) / (2.0 * e2);
                let on = [0, 1, 2].map(|d| q[d] + lambda * e[d]);
                for t in [0.0, 1e-13, -1e-10, 1e-8, -1e-7, 3e-7, -1e-6, 1e-5, -1e-4] {
                    queries.push([0, 1, 2].map(|d| on[d] + t * e[d] / e2.sqrt()));
                }
            }
            for i in 0..4 {
                for j in 0..4 {
                    for k in 0..4 {
                        let l = [i, j, k].map(|v| 0.075 + 0.01 * v as f64);
                        queries.push([0, 1, 2].map(|d| offset[d] + l[d]));
                    }
                }
            }
            let (mut alone, mut settled) = (0, 0);
            for q in &queries {
                let Lookup::Found(i, d) = grid.lookup(&points, q) else {
                    continue;
                };
                let (bi, bd) = brute(&points, q);
                assert_eq!(
                    (i, d.to_bits()),
                    (bi, bd.to_bits()),
                    "{q:?} offset {offset:?}"
                );
                let (chunks, u) = grid.cell_query(q).unwrap();
                if screen(&u, chunks).1 {
                    alone += 1;
                } else {
                    settled += 1;
                }
            }
            eprintln!("offset {offset:?}: {alone} screened alone, {settled} settled in f64");
            assert!(alone > 300 && settled > 300, "{alone} / {settled}");
        }
    }
}
