//! A std-only kd-tree over 3-D points with exact nearest queries.
//!
//! Built once per model (a median split on the widest axis, buckets of [`LEAF_SIZE`] points
//! stored contiguously so a leaf scan walks one cache-friendly run of memory).
//!
//! Every node keeps the tight bounding box of its points (as a BVH does): on a surface model a
//! subtree's points lie on a thin patch, and the distance to that patch's box prunes far more
//! than the distance to the slab between splitting planes, most of all for queries far from the
//! surface (what puts it ahead of kiddo and parry on surface models: BENCHMARKS.md).
//!
//! Exactness. The lower bound for a subtree is the squared distance from the query to its box,
//! summed in the same order as a point distance (`dx*dx + dy*dy + dz*dz`). Every term is a
//! correctly rounded `lo - q` or `q - hi` with `lo`/`hi` coordinates of points in the box, which
//! cannot exceed the rounded `|q - p|` of any point inside, so the bound never exceeds the
//! distance of a point it guards, bit for bit. Subtrees are pruned only when the bound is
//! *strictly* larger than the best distance, so ties are seen and settled by the lowest model
//! index: results equal a brute-force scan exactly, index included.

/// Points per leaf bucket (16: the measured sweet spot, see BENCHMARKS.md).
pub const LEAF_SIZE: usize = 16;

/// Squared Euclidean distance, in the one summation order every query in `nn` uses, so
/// the same pair of points always gives the same bits.
#[inline(always)]
pub(crate) fn dist_sq(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    let dx = a[0] - b[0];
    let dy = a[1] - b[1];
    let dz = a[2] - b[2];
    dx * dx + dy * dy + dz * dz
}

/// `(dist_sq, index)` is better than the current best: nearer, or as near with a lower index.
#[inline(always)]
pub(crate) fn better(d: f64, i: u32, best_d: f64, best_i: u32) -> bool {
    d < best_d || (d == best_d && i < best_i)
}

/// Node of the tree. Internal: `dim` in 0..3, children at `a` (low side, coordinates
/// <= `split`) and `b` (high side, coordinates >= `split`). Leaf: `dim == LEAF`, points
/// `a..b` of the bucket arrays. `lo`/`hi`: the tight bounding box of the node's points.
#[derive(Debug, Clone, Copy)]
struct Node {
    lo: [f64; 3],
    hi: [f64; 3],
    split: f64,
    a: u32,
    b: u32,
    dim: u8,
}

impl Node {
    /// Squared distance from `q` to the node's box (0 inside), a lower bound for its points.
    #[inline(always)]
    fn box_dist_sq(&self, q: &[f64; 3]) -> f64 {
        let e0 = (self.lo[0] - q[0]).max(q[0] - self.hi[0]).max(0.0);
        let e1 = (self.lo[1] - q[1]).max(q[1] - self.hi[1]).max(0.0);
        let e2 = (self.lo[2] - q[2]).max(q[2] - self.hi[2]).max(0.0);
        e0 * e0 + e1 * e1 + e2 * e2
    }
}

const LEAF: u8 = 3;

/// Exact kd-tree over a model cloud; indices refer to the cloud as given to [`KdTree::build`].
#[derive(Debug, Clone)]
pub struct KdTree {
    nodes: Vec<Node>,
    /// Points reordered into leaf buckets.
    pts: Vec<[f64; 3]>,
    /// Original model index of each entry of `pts`.
    idx: Vec<u32>,
    /// Position of model point 0 in `pts`: every search starts from it.
    seed: usize,
}

impl KdTree {
    /// Builds the tree. The caller guarantees `points` is non-empty, finite and has fewer
    /// than `u32::MAX` entries (checked in `ModelIndex::build`).
    pub fn build(points: &[[f64; 3]]) -> KdTree {
        let mut order: Vec<u32> = (0..points.len() as u32).collect();
        let mut nodes = Vec::with_capacity(2 * points.len() / LEAF_SIZE + 1);
        build_node(points, &mut order, 0, &mut nodes);
        let pts = order.iter().map(|&i| points[i as usize]).collect();
        let seed = order.iter().position(|&i| i == 0).unwrap_or(0);
        KdTree {
            nodes,
            pts,
            idx: order,
            seed,
        }
    }

    /// Nearest point to `q`: `(model index, squared distance)`; ties go to the lowest index.
    /// A query with a NaN coordinate gets `(0, NaN)`; one at infinity `(0, inf)`.
    pub fn nearest(&self, q: &[f64; 3]) -> (u32, f64) {
        // Seed with model point 0 so that NaN/inf queries end with a defined answer.
        let mut best = (self.idx[self.seed], dist_sq(q, &self.pts[self.seed]));
        self.search(0, q, &mut best, u32::MAX);
        best
    }

    /// Nearest point to `q` with `dist_sq <= max_dist_sq`, `None` when there is none. The bound
    /// prunes from the start, so a query far from the model costs a few box tests.
    pub fn nearest_within(&self, q: &[f64; 3], max_dist_sq: f64) -> Option<(u32, f64)> {
        let mut best = (u32::MAX, max_dist_sq);
        if self.nodes[0].box_dist_sq(q) <= max_dist_sq {
            self.search(0, q, &mut best, u32::MAX);
        }
        (best.0 != u32::MAX).then_some(best)
    }

    /// Nearest point to `q` other than model index `skip` (used for the model's own spacing).
    /// `None` when the tree holds only `skip`.
    pub fn nearest_excluding(&self, q: &[f64; 3], skip: u32) -> Option<(u32, f64)> {
        let mut best = (u32::MAX, f64::INFINITY);
        self.search(0, q, &mut best, skip);
        (best.0 != u32::MAX).then_some(best)
    }

    /// Up to `k` nearest points to `q` other than model index `skip`, nearest first, written to
    /// `out` as `(squared distance, model index)` (the grid's bisector pruning uses a point's
    /// nearest neighbours; which of several tied points is kept does not matter there).
    pub fn k_nearest_excluding(
        &self,
        q: &[f64; 3],
        skip: u32,
        k: usize,
        out: &mut Vec<(f64, u32)>,
    ) {
        out.clear();
        if k > 0 {
            self.knn(0, q, skip, k, out);
        }
    }

    fn knn(&self, n: usize, q: &[f64; 3], skip: u32, k: usize, out: &mut Vec<(f64, u32)>) {
        let worst = |out: &Vec<(f64, u32)>| {
            if out.len() < k {
                f64::INFINITY
            } else {
                out[k - 1].0
            }
        };
        let node = &self.nodes[n];
        if node.dim == LEAF {
            for j in node.a as usize..node.b as usize {
                let i = self.idx[j];
                let d = dist_sq(q, &self.pts[j]);
                if i == skip || d >= worst(out) {
                    continue;
                }
                let at = out.partition_point(|e| e.0 <= d);
                out.insert(at, (d, i));
                out.truncate(k);
            }
            return;
        }
        let (near, far) = if q[node.dim as usize] < node.split {
            (node.a, node.b)
        } else {
            (node.b, node.a)
        };
        if self.nodes[near as usize].box_dist_sq(q) < worst(out) {
            self.knn(near as usize, q, skip, k, out);
        }
        if self.nodes[far as usize].box_dist_sq(q) < worst(out) {
            self.knn(far as usize, q, skip, k, out);
        }
    }

    fn search(&self, n: usize, q: &[f64; 3], best: &mut (u32, f64), skip: u32) {
        let node = &self.nodes[n];
        if node.dim == LEAF {
            for k in node.a as usize..node.b as usize {
                let i = self.idx[k];
                let d = dist_sq(q, &self.pts[k]);
                if better(d, i, best.1, best.0) && i != skip {
                    *best = (i, d);
                }
            }
            return;
        }
        let (near, far) = if q[node.dim as usize] < node.split {
            (node.a, node.b)
        } else {
            (node.b, node.a)
        };
        // `<=`: a subtree whose box is exactly as far as the best may hold a lower-index tie.
        if self.nodes[near as usize].box_dist_sq(q) <= best.1 {
            self.search(near as usize, q, best, skip);
        }
        if self.nodes[far as usize].box_dist_sq(q) <= best.1 {
            self.search(far as usize, q, best, skip);
        }
    }

    /// Heap bytes held by the tree.
    pub fn heap_bytes(&self) -> usize {
        self.nodes.capacity() * std::mem::size_of::<Node>()
            + self.pts.capacity() * std::mem::size_of::<[f64; 3]>()
            + self.idx.capacity() * std::mem::size_of::<u32>()
    }
}

/// Builds the subtree over `order` (a window starting at `start` of the full order) and
/// returns its node index.
fn build_node(points: &[[f64; 3]], order: &mut [u32], start: usize, nodes: &mut Vec<Node>) -> u32 {
    let me = nodes.len() as u32;
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for &i in order.iter() {
        let p = &points[i as usize];
        for d in 0..3 {
            lo[d] = lo[d].min(p[d]);
            hi[d] = hi[d].max(p[d]);
        }
    }
    let leaf = Node {
        lo,
        hi,
        split: 0.0,
        a: start as u32,
        b: (start + order.len()) as u32,
        dim: LEAF,
    };
    // Split the widest axis of the bounding box: it keeps boxes close to cubes.
    let dim = (0..3)
        .max_by(|&x, &y| (hi[x] - lo[x]).total_cmp(&(hi[y] - lo[y])))
        .unwrap_or(0);
    if order.len() <= LEAF_SIZE || hi[dim] <= lo[dim] {
        // Small enough, or all points coincide (no split can separate them): one leaf.
        nodes.push(leaf);
        return me;
    }
    let mid = order.len() / 2;
    order.select_nth_unstable_by(mid, |&x, &y| {
        points[x as usize][dim].total_cmp(&points[y as usize][dim])
    });
    // After the selection, order[..mid] <= split <= order[mid..] along `dim`.
    let split = points[order[mid] as usize][dim];
    nodes.push(Node {
        split,
        dim: dim as u8,
        ..leaf
    });
    let (left, right) = order.split_at_mut(mid);
    let a = build_node(points, left, start, nodes);
    let b = build_node(points, right, start + mid, nodes);
    nodes[me as usize].a = a;
    nodes[me as usize].b = b;
    me
}
