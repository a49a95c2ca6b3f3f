//! Nearest-neighbour search: artreg's own kd-tree and exact grid (`nn::ModelIndex`), and, with
//! `--features bench-compare`, the kd-trees they were chosen against (kiddo's
//! `ImmutableKdTree` and parry3d-f64's `Bvh`, both f64, exact).
//!
//! Model: points on the surface of a 0.20 x 0.15 x 0.10 m box (a tracked object's shape), for
//! 2000, 20000 and 200000 points. Queries as a tracker makes them: 90% model points plus 5 mm
//! Gaussian noise per axis, 10% far outliers uniform in a box twice the model's size (most of
//! them outside the grid: they exercise its kd-tree fallback). 26,000 queries per iteration
//! (13 sigma points x 2000 scene points), one thread. Throughput is in queries.
//!
//!     cargo bench -p artreg-core --bench nn [--features bench-compare]
//!
//! Build times and the gated query (`nearest_within`, 1 cm) are benched too; the grid's memory
//! is printed once per model.

use std::hint::black_box;

use artreg_core::nn::{ModelIndex, Nearest, SearchKind};
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};

const SIZES: [usize; 3] = [2000, 20000, 200000];
const N_QUERIES: usize = 26_000;
const HALF: [f64; 3] = [0.10, 0.075, 0.05];

#[path = "../tests/common/rng.rs"]
mod rng;
use rng::Rng;

/// `n` points uniform on the surface of the box of half-extents `HALF`.
fn box_surface(n: usize, rng: &mut Rng) -> Vec<[f64; 3]> {
    let areas = [HALF[1] * HALF[2], HALF[0] * HALF[2], HALF[0] * HALF[1]];
    let total: f64 = areas.iter().sum();
    (0..n)
        .map(|_| {
            let mut u = rng.uniform(0.0, total);
            let mut axis = 0;
            while axis < 2 && u > areas[axis] {
                u -= areas[axis];
                axis += 1;
            }
            let mut p = [0.0; 3];
            for (d, v) in p.iter_mut().enumerate() {
                *v = rng.uniform(-HALF[d], HALF[d]);
            }
            p[axis] = if rng.next_f64() < 0.5 {
                -HALF[axis]
            } else {
                HALF[axis]
            };
            p
        })
        .collect()
}

fn tracker_queries(model: &[[f64; 3]], rng: &mut Rng) -> Vec<[f64; 3]> {
    (0..N_QUERIES)
        .map(|_| {
            if rng.next_f64() < 0.9 {
                let p = model[(rng.next_f64() * model.len() as f64) as usize % model.len()];
                [
                    p[0] + 0.005 * rng.normal(),
                    p[1] + 0.005 * rng.normal(),
                    p[2] + 0.005 * rng.normal(),
                ]
            } else {
                [
                    rng.uniform(-2.0 * HALF[0], 2.0 * HALF[0]),
                    rng.uniform(-2.0 * HALF[1], 2.0 * HALF[1]),
                    rng.uniform(-2.0 * HALF[2], 2.0 * HALF[2]),
                ]
            }
        })
        .collect()
}

fn kinds() -> Vec<(&'static str, SearchKind)> {
    vec![
        ("artreg_kdtree", SearchKind::KdTree),
        ("artreg_grid_2mm", SearchKind::Grid { cell: 0.002 }),
        ("artreg_grid_5mm", SearchKind::Grid { cell: 0.005 }),
    ]
}

fn bench_query(c: &mut Criterion) {
    let mut group = c.benchmark_group("nn_query");
    group.throughput(Throughput::Elements(N_QUERIES as u64));
    for &n in &SIZES {
        // A 200,000-point model's kd-tree takes ~0.1-1 s per 26,000 queries here: fewer samples.
        group.sample_size(if n > 20000 { 10 } else { 50 });
        let mut rng = Rng(n as u64);
        let model = box_surface(n, &mut rng);
        let queries = tracker_queries(&model, &mut rng);
        let mut out = vec![Nearest::default(); N_QUERIES];
        for (name, kind) in kinds() {
            let index = match ModelIndex::build(&model, &kind) {
                Ok(index) => index,
                Err(e) => {
                    eprintln!("{name} n={n}: {e}");
                    continue;
                }
            };
            if let Some((cells, fallback)) = index.grid_cells() {
                eprintln!(
                    "{name} n={n}: {cells} cells, {fallback} fallback, {:.1} MiB (index total)",
                    index.heap_bytes() as f64 / (1 << 20) as f64
                );
            }
            group.bench_with_input(BenchmarkId::new(name, n), &queries, |b, qs| {
                b.iter(|| {
                    index.nearest_many(black_box(qs), &mut out);
                    black_box(&out);
                })
            });
        }
        #[cfg(feature = "bench-compare")]
        compare::query(&mut group, n, &model, &queries);
    }
    group.finish();
}

/// The tracker's gated form: nearest within d_max = 1 cm (`nearest_within`), next to the
/// ungated query on the same data, so the ratio shows what gating saves on the outliers.
fn bench_gated(c: &mut Criterion) {
    let mut group = c.benchmark_group("nn_query_gated");
    group.throughput(Throughput::Elements(N_QUERIES as u64));
    let gate_sq = 0.01 * 0.01;
    for &n in &SIZES[..2] {
        let mut rng = Rng(n as u64);
        let model = box_surface(n, &mut rng);
        let queries = tracker_queries(&model, &mut rng);
        for (name, kind) in kinds() {
            let Ok(index) = ModelIndex::build(&model, &kind) else {
                continue;
            };
            group.bench_with_input(
                BenchmarkId::new(format!("{name}_ungated"), n),
                &queries,
                |b, qs| {
                    b.iter(|| {
                        qs.iter()
                            .map(|q| index.nearest(black_box(q)).index)
                            .sum::<usize>()
                    })
                },
            );
            group.bench_with_input(
                BenchmarkId::new(format!("{name}_gated_1cm"), n),
                &queries,
                |b, qs| {
                    b.iter(|| {
                        qs.iter()
                            .filter_map(|q| index.nearest_within(black_box(q), gate_sq))
                            .map(|m| m.index)
                            .sum::<usize>()
                    })
                },
            );
        }
    }
    group.finish();
}

fn bench_build(c: &mut Criterion) {
    let mut group = c.benchmark_group("nn_build");
    group.sample_size(10);
    for &n in &SIZES {
        let mut rng = Rng(n as u64);
        let model = box_surface(n, &mut rng);
        group.throughput(Throughput::Elements(n as u64));
        for (name, kind) in kinds() {
            if ModelIndex::build(&model, &kind).is_err() {
                continue;
            }
            group.bench_with_input(BenchmarkId::new(name, n), &model, |b, m| {
                b.iter(|| black_box(ModelIndex::build(black_box(m), &kind)))
            });
        }
        #[cfg(feature = "bench-compare")]
        compare::build(&mut group, n, &model);
    }
    group.finish();
}

#[cfg(feature = "bench-compare")]
mod compare {
    use super::*;
    use criterion::measurement::WallTime;
    use criterion::BenchmarkGroup;
    use kiddo::{ImmutableKdTree, SquaredEuclidean};
    use parry3d_f64::bounding_volume::Aabb;
    use parry3d_f64::math::Vector;
    use parry3d_f64::partitioning::{Bvh, BvhBuildStrategy};

    fn parry_bvh(model: &[[f64; 3]]) -> Bvh {
        let leaves: Vec<Aabb> = model
            .iter()
            .map(|p| {
                let v = Vector::new(p[0], p[1], p[2]);
                Aabb::new(v, v)
            })
            .collect();
        Bvh::from_leaves(BvhBuildStrategy::Binned, &leaves)
    }

    fn parry_nearest(bvh: &Bvh, model: &[[f64; 3]], q: &[f64; 3]) -> (u32, f64) {
        let qv = Vector::new(q[0], q[1], q[2]);
        bvh.find_best(
            f64::INFINITY,
            |node, _| {
                let (lo, hi) = (node.mins(), node.maxs());
                let d = (lo - qv).max(qv - hi).max(Vector::ZERO);
                d.dot(d)
            },
            |i, _| {
                let p = model[i as usize];
                let (dx, dy, dz) = (q[0] - p[0], q[1] - p[1], q[2] - p[2]);
                Some(dx * dx + dy * dy + dz * dz)
            },
        )
        .map_or((u32::MAX, f64::INFINITY), |(i, d)| (i, d))
    }

    pub fn query(
        group: &mut BenchmarkGroup<WallTime>,
        n: usize,
        model: &[[f64; 3]],
        queries: &[[f64; 3]],
    ) {
        let kiddo: ImmutableKdTree<f64, 3> =
            ImmutableKdTree::new_from_slice(model).expect("kiddo build");
        let bvh = parry_bvh(model);
        // Both are exact: check them against artreg's on every query before timing.
        let ours = ModelIndex::build(model, &SearchKind::KdTree).expect("build");
        for q in queries {
            let want = ours.nearest(q).dist_sq;
            let k = kiddo
                .query(q)
                .nearest_one::<SquaredEuclidean<f64>>()
                .execute();
            assert_eq!(k.distance, want, "kiddo disagrees at {q:?}");
            assert_eq!(
                parry_nearest(&bvh, model, q).1,
                want,
                "parry disagrees at {q:?}"
            );
        }
        group.bench_with_input(BenchmarkId::new("kiddo_immutable", n), queries, |b, qs| {
            b.iter(|| {
                let mut s = 0u64;
                for q in qs {
                    s += kiddo
                        .query(black_box(q))
                        .nearest_one::<SquaredEuclidean<f64>>()
                        .execute()
                        .item as u64;
                }
                black_box(s)
            })
        });
        group.bench_with_input(BenchmarkId::new("parry_bvh", n), queries, |b, qs| {
            b.iter(|| {
                let mut s = 0u64;
                for q in qs {
                    s += parry_nearest(&bvh, model, black_box(q)).0 as u64;
                }
                black_box(s)
            })
        });
    }

    pub fn build(group: &mut BenchmarkGroup<WallTime>, n: usize, model: &[[f64; 3]]) {
        group.bench_with_input(BenchmarkId::new("kiddo_immutable", n), model, |b, m| {
            b.iter(|| black_box(ImmutableKdTree::<f64, 3>::new_from_slice(black_box(m))))
        });
        group.bench_with_input(BenchmarkId::new("parry_bvh", n), model, |b, m| {
            b.iter(|| black_box(parry_bvh(black_box(m))))
        });
    }
}

criterion_group!(benches, bench_query, bench_gated, bench_build);
criterion_main!(benches);
