//! Nearest-neighbour search in a model cloud: the tracker's correspondence step.
//!
//! A [`ModelIndex`] is built once per model (in the model frame) and answers exact nearest
//! queries: for a query `x` it returns the model point `p` minimising `|x - p|`, with the
//! **squared** Euclidean distance. Ties (several model points exactly as near, e.g. duplicated
//! points) go to the **lowest model index**, whichever [`SearchKind`] is used, so the kd-tree,
//! the grid and a brute-force scan return identical results, index included.
//!
//! Two structures, chosen by a config value ([`SearchKind`]):
//! * [`SearchKind::KdTree`]: a std-only kd-tree (leaf buckets of 16, tight node boxes),
//!   ~O(log n) per query, built in milliseconds.
//! * [`SearchKind::Grid`]: an exact precomputed grid (see `grid.rs` for the argument) that
//!   answers a query near the model by scanning a few candidates, with the kd-tree as fallback
//!   outside the grid and in the cells it does not cover. Costs build time (~0.1 s for 2000
//!   points) and memory (MiB); pays with a cell near the model's point spacing.
//!
//! [`ModelIndex::nearest_within`] is the gated form the tracker wants: far queries (outliers)
//! stop after a few box tests instead of a full search.
//!
//! The kd-tree was chosen over `kiddo` and `parry3d` by the criterion bench `benches/nn.rs`;
//! the figures are in BENCHMARKS.md ("Nearest-neighbour search").

mod grid;
mod kdtree;

use std::sync::OnceLock;

use crate::error::{Error, Result};
use grid::{ExactGrid, Lookup};
use kdtree::KdTree;

pub use grid::{
    BLOCK_BUDGET, MARGIN_CELLS, MARGIN_FRACTION, MAX_CANDIDATES, MEMORY_CAP_BYTES,
    PRUNE_BLOCK_CELLS, PRUNE_NEIGHBOURS, SMALL_BLOCK_CELLS,
};
pub use kdtree::LEAF_SIZE;

/// Model points (the point itself included) whose principal axes give a model point's normal
/// ([`ModelIndex::normals`]); Open3D's `estimate_normals` default of 30 smooths more, 12 keeps
/// the normal of a face up to about one spacing from an edge.
pub const NORMAL_NEIGHBOURS: usize = 12;

/// The nearest model point to a query.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Nearest {
    /// Index of the model point in the cloud given to [`ModelIndex::build`]
    /// (the lowest such index on exact ties).
    pub index: usize,
    /// **Squared** Euclidean distance from the query to that point (metres squared).
    pub dist_sq: f64,
}

impl Default for Nearest {
    fn default() -> Self {
        Nearest {
            index: 0,
            dist_sq: f64::INFINITY,
        }
    }
}

/// Which search structure a [`ModelIndex`] uses. Both are exact.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SearchKind {
    /// A kd-tree only: cheap to build; ~0.2-1 us per query on this machine (BENCHMARKS.md).
    KdTree,
    /// An exact grid of cubic cells of side `cell` (metres) over the model's bounding box plus a
    /// margin of `max(3 cells, 5% of the largest extent)`; queries outside it, or in cells
    /// holding more than [`MAX_CANDIDATES`] candidates, fall back to the kd-tree.
    Grid {
        /// Cell side in metres, `> 0`. Near the point spacing: 0.005 was fastest for a
        /// 2000-point, 20 cm model (BENCHMARKS.md); much smaller cells cost memory and cache.
        cell: f64,
    },
}

/// Exact nearest-neighbour index over one model cloud; `Send + Sync`, built once per model.
#[derive(Debug, Clone)]
pub struct ModelIndex {
    points: Vec<[f64; 3]>,
    tree: KdTree,
    grid: Option<ExactGrid>,
    spacing: OnceLock<f64>,
    normals: OnceLock<Vec<[f64; 3]>>,
}

impl ModelIndex {
    /// Builds the index over `points` (copied).
    ///
    /// Errors: `points` empty ([`Error::Empty`]), containing NaN/inf ([`Error::NonFinite`]) or
    /// holding `u32::MAX` points or more; for a grid, `cell` not finite or `<= 0`, or so small
    /// that the grid would exceed [`MEMORY_CAP_BYTES`] (all [`Error::Invalid`] naming the argument).
    pub fn build(points: &[[f64; 3]], kind: &SearchKind) -> Result<ModelIndex> {
        Self::build_with_margin(points, kind, 0.0)
    }

    /// [`ModelIndex::build`] with a grid that reaches at least `margin` (m) beyond the model's
    /// bounding box (ignored for a kd-tree). The tracker passes its gate: every query it makes
    /// at a sigma point is an inlier of the mean, so it lies within about a gate of the model,
    /// and a grid that covers the gate answers (nearly) all of them without the kd-tree.
    /// `margin` must be finite and `>= 0`.
    pub fn build_with_margin(
        points: &[[f64; 3]],
        kind: &SearchKind,
        margin: f64,
    ) -> Result<ModelIndex> {
        if !(margin.is_finite() && margin >= 0.0) {
            return Err(Error::Invalid {
                arg: "margin",
                message: format!("must be finite and >= 0 (got {margin})"),
            });
        }
        if points.is_empty() {
            return Err(Error::Empty { arg: "points" });
        }
        if points.iter().any(|p| p.iter().any(|v| !v.is_finite())) {
            return Err(Error::NonFinite { arg: "points" });
        }
        if points.len() >= u32::MAX as usize {
            return Err(Error::Invalid {
                arg: "points",
                message: format!(
                    "at most {} points are supported (got {})",
                    u32::MAX - 1,
                    points.len()
                ),
            });
        }
        let tree = KdTree::build(points);
        let grid = match *kind {
            SearchKind::KdTree => None,
            SearchKind::Grid { cell } => {
                if !(cell.is_finite() && cell > 0.0) {
                    return Err(Error::Invalid {
                        arg: "cell",
                        message: format!("must be finite and > 0 (got {cell})"),
                    });
                }
                Some(ExactGrid::build(points, cell, margin, &tree)?)
            }
        };
        Ok(ModelIndex {
            points: points.to_vec(),
            tree,
            grid,
            spacing: OnceLock::new(),
            normals: OnceLock::new(),
        })
    }

    /// The exact nearest model point to `query` (lowest index on ties). A query with a NaN
    /// coordinate gets `Nearest { index: 0, dist_sq: NaN }`, one at infinity `dist_sq = inf`.
    #[inline(always)]
    pub fn nearest(&self, query: &[f64; 3]) -> Nearest {
        if let Some(grid) = &self.grid {
            if let Lookup::Found(i, d) = grid.lookup(&self.points, query) {
                return Nearest {
                    index: i as usize,
                    dist_sq: d,
                };
            }
        }
        let (i, d) = self.tree.nearest(query);
        Nearest {
            index: i as usize,
            dist_sq: d,
        }
    }

    /// The exact nearest model point to `query` if it lies within `max_dist_sq` (squared,
    /// inclusive), else `None`: the gated query of the tracker's correspondence step. Queries
    /// farther than the bound from the model, which would otherwise fall back to a full
    /// kd-tree search, stop after a few box tests. `None` also for a NaN query or bound.
    #[inline]
    pub fn nearest_within(&self, query: &[f64; 3], max_dist_sq: f64) -> Option<Nearest> {
        if let Some(grid) = &self.grid {
            if let Lookup::Found(i, d) = grid.lookup(&self.points, query) {
                return (d <= max_dist_sq).then_some(Nearest {
                    index: i as usize,
                    dist_sq: d,
                });
            }
        }
        self.tree
            .nearest_within(query, max_dist_sq)
            .map(|(i, d)| Nearest {
                index: i as usize,
                dist_sq: d,
            })
    }

    /// Up to `k` nearest model points to `query`, nearest first, written to `out` as
    /// `(squared distance, model index)` (kd-tree search; which of several tied points is
    /// kept is not specified).
    pub fn k_nearest(&self, query: &[f64; 3], k: usize, out: &mut Vec<(f64, u32)>) {
        self.tree.k_nearest_excluding(query, u32::MAX, k, out);
    }

    /// [`ModelIndex::nearest`] for each query, written to `out`.
    ///
    /// # Panics
    /// If `out.len() != queries.len()` (a caller bug, like `copy_from_slice`).
    pub fn nearest_many(&self, queries: &[[f64; 3]], out: &mut [Nearest]) {
        assert_eq!(
            queries.len(),
            out.len(),
            "nearest_many: queries and out differ in length"
        );
        for (q, o) in queries.iter().zip(out.iter_mut()) {
            *o = self.nearest(q);
        }
    }

    /// The model points, in the order given to [`ModelIndex::build`].
    pub fn points(&self) -> &[[f64; 3]] {
        &self.points
    }

    /// Mean distance (not squared) from each model point to its nearest *other* model point;
    /// a duplicate counts at distance 0, and a one-point model has spacing 0. Computed on first
    /// call (an O(n log n) pass) and cached.
    pub fn mean_spacing(&self) -> f64 {
        *self.spacing.get_or_init(|| {
            if self.points.len() < 2 {
                return 0.0;
            }
            let sum: f64 = self
                .points
                .iter()
                .enumerate()
                .map(|(i, p)| {
                    self.tree
                        .nearest_excluding(p, i as u32)
                        .map_or(0.0, |(_, d)| d.sqrt())
                })
                .sum();
            sum / self.points.len() as f64
        })
    }

    /// Unit surface normals of the model points, one per point (same order), estimated once
    /// (on first call, then cached) by PCA: the eigenvector of the smallest eigenvalue of the
    /// scatter matrix of the point and its `NORMAL_NEIGHBOURS - 1` nearest other model points.
    ///
    /// The sign is arbitrary (a one-view cloud has no inside); it is fixed so that the
    /// largest-magnitude component is positive, which makes the result a deterministic function
    /// of the points. Where the neighbourhood spans no plane (a model of 1 or 2 points, or
    /// collinear neighbours) the normal is some unit vector orthogonal to what there is.
    pub fn normals(&self) -> &[[f64; 3]] {
        self.normals.get_or_init(|| {
            let k = NORMAL_NEIGHBOURS.min(self.points.len()) - 1;
            let mut found = Vec::with_capacity(k);
            self.points
                .iter()
                .enumerate()
                .map(|(i, p)| {
                    self.tree.k_nearest_excluding(p, i as u32, k, &mut found);
                    let hood = std::iter::once(*p)
                        .chain(found.iter().map(|&(_, j)| self.points[j as usize]));
                    pca_normal(hood)
                })
                .collect()
        })
    }

    /// The structure in use.
    pub fn kind(&self) -> SearchKind {
        match &self.grid {
            None => SearchKind::KdTree,
            Some(g) => SearchKind::Grid { cell: g.cell() },
        }
    }

    /// Heap bytes held by the index (points, kd-tree and grid).
    pub fn heap_bytes(&self) -> usize {
        self.points.capacity() * std::mem::size_of::<[f64; 3]>()
            + self.tree.heap_bytes()
            + self.grid.as_ref().map_or(0, ExactGrid::heap_bytes)
    }

    /// Whether the grid itself (not its kd-tree fallback) answers `query`; `false` for a
    /// kd-tree index. For diagnostics and tests: the answer is exact either way.
    pub fn grid_answers(&self, query: &[f64; 3]) -> bool {
        self.grid
            .as_ref()
            .is_some_and(|g| matches!(g.lookup(&self.points, query), Lookup::Found(..)))
    }

    /// How many candidates the grid keeps for the cell of `query` (`None` for a kd-tree index,
    /// outside the grid or in a fallback cell): what a grid query scans at most.
    pub fn grid_candidates(&self, query: &[f64; 3]) -> Option<usize> {
        self.grid.as_ref().and_then(|g| g.candidates_at(query))
    }

    /// `(cells, fallback cells)` of the grid, `None` for a kd-tree index.
    pub fn grid_cells(&self) -> Option<(usize, usize)> {
        self.grid
            .as_ref()
            .map(|g| (g.n_cells(), g.n_fallback_cells()))
    }
}

/// The direction of least spread of `points` (unit, largest-magnitude component positive).
pub(crate) fn pca_normal(points: impl Iterator<Item = [f64; 3]> + Clone) -> [f64; 3] {
    use nalgebra::{Matrix3, SymmetricEigen, Vector3};
    let (sum, n) = points
        .clone()
        .fold((Vector3::zeros(), 0usize), |(s, n), p| {
            (s + Vector3::from(p), n + 1)
        });
    let c = sum / n as f64;
    let scatter = points.fold(Matrix3::zeros(), |acc, p| {
        let d = Vector3::from(p) - c;
        acc + d * d.transpose()
    });
    let eig = SymmetricEigen::new(scatter);
    let k = eig.eigenvalues.imin();
    let mut v: Vector3<f64> = eig.eigenvectors.column(k).normalize();
    if !v.iter().all(|x| x.is_finite()) {
        v = Vector3::z();
    }
    if v[v.iamax()] < 0.0 {
        v = -v;
    }
    [v.x, v.y, v.z]
}
