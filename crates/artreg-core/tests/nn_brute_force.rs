//! Every query kind of `nn::ModelIndex` against brute-force linear search on seeded clouds
//! (kiddo's lesson): uniform, clustered, a flat planar patch (degenerate in one axis),
//! duplicated points and a single point; queries near the surface, on cell boundaries and far
//! outside the grid (kd-tree fallback). Ties go to the lowest index everywhere, so index and
//! distance must match brute force exactly, bit for bit.

use artreg_core::nn::{ModelIndex, Nearest, SearchKind};

#[path = "common/rng.rs"]
mod rng;
use rng::Rng;

fn brute(points: &[[f64; 3]], q: &[f64; 3]) -> Nearest {
    let mut best = Nearest {
        index: 0,
        dist_sq: f64::INFINITY,
    };
    for (i, p) in points.iter().enumerate() {
        let (dx, dy, dz) = (q[0] - p[0], q[1] - p[1], q[2] - p[2]);
        let d = dx * dx + dy * dy + dz * dz;
        // Strict `<`: the first (lowest) index wins ties.
        if d < best.dist_sq {
            best = Nearest {
                index: i,
                dist_sq: d,
            };
        }
    }
    best
}

/// The clouds, all roughly 0.2 m across as a tracked object's model would be.
fn clouds(seed: u64) -> Vec<(&'static str, Vec<[f64; 3]>)> {
    let mut rng = Rng(seed);
    let uniform: Vec<[f64; 3]> = (0..1500)
        .map(|_| {
            [
                rng.uniform(-0.1, 0.1),
                rng.uniform(-0.08, 0.08),
                rng.uniform(-0.05, 0.05),
            ]
        })
        .collect();
    let centres: Vec<[f64; 3]> = (0..6)
        .map(|_| {
            [
                rng.uniform(-0.1, 0.1),
                rng.uniform(-0.1, 0.1),
                rng.uniform(-0.1, 0.1),
            ]
        })
        .collect();
    let clustered: Vec<[f64; 3]> = (0..600)
        .map(|_| {
            let c = centres[rng.below(centres.len())];
            [
                c[0] + 0.004 * rng.normal(),
                c[1] + 0.004 * rng.normal(),
                c[2] + 0.004 * rng.normal(),
            ]
        })
        .collect();
    // A flat face: every z exactly equal, and a regular lattice so many distances tie exactly.
    let mut planar: Vec<[f64; 3]> = Vec::new();
    for i in 0..20 {
        for j in 0..20 {
            planar.push([i as f64 * 0.006 - 0.06, j as f64 * 0.006 - 0.06, 0.0125]);
        }
    }
    for _ in 0..200 {
        planar.push([rng.uniform(-0.06, 0.06), rng.uniform(-0.06, 0.06), 0.0125]);
    }
    // Every point three times, shuffled, plus a blob of 40 copies of one point.
    let mut duplicated: Vec<[f64; 3]> = Vec::new();
    for &p in uniform.iter().take(200) {
        duplicated.extend([p, p, p]);
    }
    duplicated.extend(std::iter::repeat_n([0.01, 0.02, 0.03], 40));
    for i in (1..duplicated.len()).rev() {
        let j = rng.below(i + 1);
        duplicated.swap(i, j);
    }
    let single = vec![[0.03, -0.02, 0.01]];
    vec![
        ("uniform", uniform),
        ("clustered", clustered),
        ("planar", planar),
        ("duplicated", duplicated),
        ("single", single),
    ]
}

/// Queries a tracker would make (model points + 5 mm noise), some exactly on model points,
/// uniform ones in and around the bounding box, and far outliers beyond any grid.
fn queries(points: &[[f64; 3]], rng: &mut Rng) -> Vec<[f64; 3]> {
    let mut qs = Vec::new();
    for _ in 0..500 {
        let p = points[rng.below(points.len())];
        qs.push([
            p[0] + 0.005 * rng.normal(),
            p[1] + 0.005 * rng.normal(),
            p[2] + 0.005 * rng.normal(),
        ]);
    }
    for _ in 0..50 {
        qs.push(points[rng.below(points.len())]);
    }
    for _ in 0..300 {
        qs.push([
            rng.uniform(-0.15, 0.15),
            rng.uniform(-0.15, 0.15),
            rng.uniform(-0.15, 0.15),
        ]);
    }
    for _ in 0..50 {
        let s = 10f64.powf(rng.uniform(0.0, 3.0));
        qs.push([rng.uniform(-s, s), rng.uniform(-s, s), rng.uniform(-s, s)]);
    }
    qs
}

/// The kd-tree, and grids with cells of 1/40 and 1/17 of the cloud's extent (odd factors, so
/// cell boundaries fall anywhere): exactness must not depend on the cell size.
fn kinds(points: &[[f64; 3]]) -> Vec<SearchKind> {
    let extent = bbox(points).1.max(0.05);
    vec![
        SearchKind::KdTree,
        SearchKind::Grid {
            cell: extent / 40.0,
        },
        SearchKind::Grid {
            cell: extent / 17.0,
        },
    ]
}

fn check(name: &str, kind: &SearchKind, index: &ModelIndex, qs: &[[f64; 3]], want: &[Nearest]) {
    let mut many = vec![Nearest::default(); qs.len()];
    index.nearest_many(qs, &mut many);
    for ((q, m), w) in qs.iter().zip(&many).zip(want) {
        assert_eq!(index.nearest(q), *w, "{name} {kind:?}: nearest({q:?})");
        assert_eq!(m, w, "{name} {kind:?}: nearest_many at {q:?}");
        // Gated: a bound above, exactly at and just below the nearest distance, and a tracker gate.
        for bound in [
            w.dist_sq * 1.5,
            w.dist_sq,
            w.dist_sq * (1.0 - 1e-9),
            0.01 * 0.01,
        ] {
            let expect = (w.dist_sq <= bound).then_some(*w);
            assert_eq!(
                index.nearest_within(q, bound),
                expect,
                "{name} {kind:?}: within {bound} at {q:?}"
            );
        }
    }
}

#[test]
fn every_kind_equals_brute_force_on_every_cloud() {
    for seed in [1u64, 2] {
        for (name, points) in clouds(seed) {
            let mut rng = Rng(seed * 7919);
            let qs = queries(&points, &mut rng);
            let want: Vec<Nearest> = qs.iter().map(|q| brute(&points, q)).collect();
            for kind in kinds(&points) {
                let index = ModelIndex::build(&points, &kind).unwrap();
                assert_eq!(index.points(), &points[..]);
                check(name, &kind, &index, &qs, &want);
            }
        }
    }
}

/// Queries exactly on cell faces, edges and corners of the grid, where a query's cell is decided
/// by rounding: the lattice is rebuilt from the grid's own parameters (origin = bbox min minus
/// the margin), and the points of a lattice model sit on cell boundaries too.
#[test]
fn grid_queries_on_cell_boundaries_equal_brute_force() {
    let mut rng = Rng(11);
    let cell = 0.004;
    let mut points: Vec<[f64; 3]> = Vec::new();
    for i in 0..12 {
        for j in 0..12 {
            points.push([
                i as f64 * cell,
                j as f64 * cell,
                (i + j) as f64 * 0.5 * cell,
            ]);
        }
    }
    for _ in 0..200 {
        points.push([
            rng.uniform(0.0, 0.044),
            rng.uniform(0.0, 0.044),
            rng.uniform(0.0, 0.044),
        ]);
    }
    let index = ModelIndex::build(&points, &SearchKind::Grid { cell }).unwrap();
    let (lo, extent) = bbox(&points);
    let margin =
        (artreg_core::nn::MARGIN_CELLS * cell).max(artreg_core::nn::MARGIN_FRACTION * extent);
    let mut qs = Vec::new();
    for _ in 0..3000 {
        let mut q = [0.0; 3];
        for (d, v) in q.iter_mut().enumerate() {
            let k = rng.below(20) as f64 - 2.0;
            // Exact boundary in some axes, a random offset in others.
            *v = lo[d] - margin
                + k * cell
                + if rng.next_f64() < 0.5 {
                    0.0
                } else {
                    rng.uniform(0.0, cell)
                };
        }
        qs.push(q);
    }
    let want: Vec<Nearest> = qs.iter().map(|q| brute(&points, q)).collect();
    check("lattice", &SearchKind::Grid { cell }, &index, &qs, &want);
}

fn bbox(points: &[[f64; 3]]) -> ([f64; 3], f64) {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for p in points {
        for d in 0..3 {
            lo[d] = lo[d].min(p[d]);
            hi[d] = hi[d].max(p[d]);
        }
    }
    (lo, (0..3).map(|d| hi[d] - lo[d]).fold(0.0, f64::max))
}

#[test]
fn grids_answer_most_near_surface_queries_themselves() {
    // The grid must answer queries near the model itself, else it is a kd-tree in disguise and
    // the tests above would not exercise it. (Tight clusters leave more to the fallback: cells
    // among hundreds of near-equidistant points exceed MAX_CANDIDATES.)
    for (name, points) in clouds(5) {
        if name == "single" {
            // Zero extent: the grid is 3 cells of margin around the point, 5 mm noise leaves it.
            continue;
        }
        let mut rng = Rng(17);
        let near: Vec<[f64; 3]> = queries(&points, &mut rng)[..550].to_vec();
        // The finer grid of `kinds` (the coarse one is coarser than the clusters: fallback).
        {
            let kind = &kinds(&points)[1];
            let index = ModelIndex::build(&points, kind).unwrap();
            let answered = near.iter().filter(|q| index.grid_answers(q)).count();
            eprintln!("{name} {kind:?}: grid answers {answered} of {}", near.len());
            assert!(
                answered * 2 > near.len(),
                "{name} {kind:?}: grid answers {answered} of {}",
                near.len()
            );
        }
    }
    let kd = ModelIndex::build(&clouds(5)[0].1, &SearchKind::KdTree).unwrap();
    assert_eq!(kd.grid_cells(), None);
    assert!(!kd.grid_answers(&[0.0; 3]));
}

#[test]
fn mean_spacing_equals_brute_force() {
    for (name, mut points) in clouds(4) {
        // O(n^2) reference: 500 points keep it quick in a debug build.
        points.truncate(500);
        let index = ModelIndex::build(&points, &SearchKind::KdTree).unwrap();
        let want = if points.len() < 2 {
            0.0
        } else {
            let sum: f64 = (0..points.len())
                .map(|i| {
                    (0..points.len())
                        .filter(|&j| j != i)
                        .map(|j| {
                            let (a, b) = (points[i], points[j]);
                            ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2))
                                .sqrt()
                        })
                        .fold(f64::INFINITY, f64::min)
                })
                .sum();
            sum / points.len() as f64
        };
        let got = index.mean_spacing();
        assert!(
            (got - want).abs() <= 1e-12 * want.max(1e-300),
            "{name}: mean_spacing {got} != {want}"
        );
        let grid = ModelIndex::build(&points, &SearchKind::Grid { cell: 0.006 }).unwrap();
        assert_eq!(
            grid.mean_spacing(),
            got,
            "{name}: spacing must not depend on the kind"
        );
    }
    let dup = ModelIndex::build(&[[1.0, 2.0, 3.0]; 5], &SearchKind::KdTree).unwrap();
    assert_eq!(dup.mean_spacing(), 0.0);
}

#[test]
fn non_finite_queries_do_not_panic() {
    let points = &clouds(6)[0].1;
    for kind in kinds(points) {
        let index = ModelIndex::build(points, &kind).unwrap();
        let n = index.nearest(&[f64::NAN, 0.0, 0.0]);
        assert_eq!(n.index, 0);
        assert!(n.dist_sq.is_nan());
        let n = index.nearest(&[0.0, f64::INFINITY, 0.0]);
        assert_eq!(
            n,
            Nearest {
                index: 0,
                dist_sq: f64::INFINITY
            }
        );
        let n = index.nearest(&[0.0, 0.0, -1e200]);
        assert_eq!(n, brute(points, &[0.0, 0.0, -1e200]));
        assert_eq!(index.nearest_within(&[f64::NAN, 0.0, 0.0], 1.0), None);
        assert_eq!(index.nearest_within(&[0.0; 3], f64::NAN), None);
        assert_eq!(
            index
                .nearest_within(&[0.0, 0.0, 1e300], f64::INFINITY)
                .map(|n| n.index),
            Some(0)
        );
    }
}

#[test]
fn model_index_is_send_sync_clone() {
    fn assert_send_sync<T: Send + Sync + Clone + std::fmt::Debug>() {}
    assert_send_sync::<ModelIndex>();
    assert_send_sync::<SearchKind>();
    assert_send_sync::<Nearest>();
}

/// The tracker's grid: a margin of one gate (here 3 cm) around a hollow box surface, queried
/// where sigma points put scene points (up to 3 cm off every face, inside and outside): every
/// answer equals brute force, and the grid, not its kd-tree fallback, gives nearly all of them
/// (the bisector pruning keeps far cells short).
#[test]
fn gate_margin_grid_equals_brute_force_off_the_surface() {
    let mut rng = Rng(23);
    let h = [0.06, 0.04, 0.025];
    let mut points = Vec::new();
    while points.len() < 2000 {
        let mut p = [0.0; 3];
        for (d, v) in p.iter_mut().enumerate() {
            *v = rng.uniform(-h[d], h[d]);
        }
        let axis = rng.below(3);
        p[axis] = if rng.next_f64() < 0.5 {
            -h[axis]
        } else {
            h[axis]
        };
        points.push(p);
    }
    let mut qs = Vec::new();
    for _ in 0..3000 {
        let p = points[rng.below(points.len())];
        let off = rng.uniform(-0.03, 0.03);
        let mut q = p;
        for (d, v) in q.iter_mut().enumerate() {
            *v += 0.003 * rng.normal()
                + if p[d].abs() == h[d] {
                    off * p[d].signum()
                } else {
                    0.0
                };
        }
        qs.push(q);
    }
    let want: Vec<Nearest> = qs.iter().map(|q| brute(&points, q)).collect();
    for cell in [0.005, 0.0037] {
        let kind = SearchKind::Grid { cell };
        let index = ModelIndex::build_with_margin(&points, &kind, 0.03).unwrap();
        check("box, 3 cm margin", &kind, &index, &qs, &want);
        let answered = qs.iter().filter(|q| index.grid_answers(q)).count();
        assert!(
            answered * 100 >= qs.len() * 95,
            "cell {cell}: grid answers {answered} of {}",
            qs.len()
        );
    }
    assert!(ModelIndex::build_with_margin(&points, &SearchKind::KdTree, f64::NAN).is_err());
    assert!(ModelIndex::build_with_margin(&points, &SearchKind::KdTree, -1.0).is_err());
}
