//! criterion benches of the tracker: one update (one iteration) for Q in {500, 2000, 10000}
//! scene points and models of {2000, 20000} points, with the kd-tree and the exact grid (5 mm
//! cells, the default); and
//! the `13 x Q` nearest-neighbour queries of that update alone (the floor of its cost); and
//! the update at the settings people run (`TrackerConfig::default()`: at most three iterations,
//! quadric rows) at Q = |O| = 2000, beside the point rows and one iteration of each; and
//! the same on a moving box (2 mm and 0.015 rad a frame, back and forth over 40 frames: the
//! random-walk model has no velocity, so the turn-around is just another frame), where the
//! default's convergence test (`step_tolerance`) decides how many of its three iterations run,
//! beside three always and one.
//!
//! Data: a 12 x 8 x 5 cm box, model points uniform on its surface, scene = the three faces a
//! camera sees, 1 mm noise, the tracker converged on a static object (every call does the same
//! work: predict, gate, 13 x Q searches, push-through gain). Run:
//! `cargo bench -p artreg-core --bench tracker -- --warm-up-time 1 --measurement-time 3`.

use artreg_core::lie::LieGroup;
use artreg_core::nn::{ModelIndex, Nearest, SearchKind};
use artreg_core::tracker::{diag6, MeasurementKind, Tracker, TrackerConfig};
use artreg_core::ukf::{sigma_points, SigmaWeights, UkfParams};
use artreg_core::SE3;
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use nalgebra::Vector6;
use std::hint::black_box;

#[path = "support/box_scene.rs"]
mod box_scene;
use box_scene::{scene, surface};

fn kinds() -> [(&'static str, SearchKind); 2] {
    [
        ("kdtree", SearchKind::KdTree),
        ("grid", SearchKind::Grid { cell: 0.005 }),
    ]
}

fn bench_update(c: &mut Criterion) {
    let pose = SE3::exp(&Vector6::new(0.4, 0.1, 0.05, 0.2, -0.1, 0.7));
    let mut g = c.benchmark_group("tracker_update");
    for &m in &[2000usize, 20000] {
        let model = surface(m, 0.0, false);
        for (name, kind) in kinds() {
            let cfg = TrackerConfig {
                iterations: 1,
                search: kind,
                ..TrackerConfig::default()
            };
            let mut trk = Tracker::new(&model, pose, diag6(0.003, 0.03), cfg).unwrap();
            for &q in &[500usize, 2000, 10000] {
                let pts = scene(q, &pose);
                for _ in 0..5 {
                    trk.update(&pts, &[], None).unwrap();
                }
                g.throughput(Throughput::Elements(q as u64));
                g.bench_with_input(
                    BenchmarkId::new(format!("{name}/model{m}"), q),
                    &pts,
                    |b, pts| b.iter(|| black_box(trk.update(pts, &[], None).unwrap())),
                );
            }
        }
    }
    g.finish();
}

fn bench_default(c: &mut Criterion) {
    let pose = SE3::exp(&Vector6::new(0.4, 0.1, 0.05, 0.2, -0.1, 0.7));
    let model = surface(2000, 0.0, false);
    let pts = scene(2000, &pose);
    let d = TrackerConfig::default();
    let mut g = c.benchmark_group("tracker_update_default");
    g.throughput(Throughput::Elements(2000));
    for (measurement, m) in [
        ("quadric", MeasurementKind::Quadric),
        ("point", MeasurementKind::Point),
    ] {
        for iterations in [d.iterations, 1] {
            let cfg = TrackerConfig {
                measurement: m,
                iterations,
                ..TrackerConfig::default()
            };
            let mut trk = Tracker::new(&model, pose, diag6(0.003, 0.03), cfg).unwrap();
            for _ in 0..5 {
                trk.update(&pts, &[], None).unwrap();
            }
            g.bench_function(format!("{measurement}/iterations{iterations}"), |b| {
                b.iter(|| black_box(trk.update(&pts, &[], None).unwrap()))
            });
        }
    }
    g.finish();
}

fn bench_moving(c: &mut Criterion) {
    let start = SE3::exp(&Vector6::new(0.4, 0.1, 0.05, 0.2, -0.1, 0.7));
    let per_frame = Vector6::new(0.002, 0.0, 0.0, 0.0, 0.0, 0.015);
    let model = surface(2000, 0.0, false);
    let frames: Vec<Vec<[f64; 3]>> = (0..40)
        .map(|k| scene(2000, &start.plus(&(per_frame * f64::from(k)))))
        .collect();
    let order: Vec<usize> = (0..40).chain((1..39).rev()).collect();
    let d = TrackerConfig::default();
    let mut g = c.benchmark_group("tracker_update_moving");
    g.throughput(Throughput::Elements(2000));
    for (name, iterations, step_tolerance) in [
        ("default", d.iterations, d.step_tolerance),
        ("iterations3_always", 3, 0.0),
        ("iterations1", 1, 0.0),
    ] {
        let cfg = TrackerConfig {
            iterations,
            step_tolerance,
            ..TrackerConfig::default()
        };
        let mut trk = Tracker::new(&model, start, diag6(0.003, 0.03), cfg).unwrap();
        let mut k = 0;
        g.bench_function(name, |b| {
            b.iter(|| {
                let est = trk
                    .update(&frames[order[k % order.len()]], &[], None)
                    .unwrap();
                k += 1;
                black_box(est)
            })
        });
    }
    g.finish();
}

fn bench_searches(c: &mut Criterion) {
    let pose = SE3::exp(&Vector6::new(0.4, 0.1, 0.05, 0.2, -0.1, 0.7));
    let w = SigmaWeights::new(&UkfParams::default(), 6).unwrap();
    let sp = sigma_points(&pose, &diag6(0.003, 0.03), &w).unwrap();
    let inverses: Vec<SE3> = sp.points.iter().map(|s| s.inverse()).collect();
    let mut g = c.benchmark_group("searches_13xQ");
    for &m in &[2000usize, 20000] {
        let model = surface(m, 0.0, false);
        for (name, kind) in kinds() {
            // The tracker's index: the grid reaches one gate beyond the model.
            let gate = TrackerConfig::default().gate;
            let index = ModelIndex::build_with_margin(&model, &kind, gate).unwrap();
            for &q in &[500usize, 2000, 10000] {
                let pts = scene(q, &pose);
                let mut queries = vec![[0.0; 3]; q];
                let mut out = vec![Nearest::default(); q];
                g.throughput(Throughput::Elements(13 * q as u64));
                g.bench_with_input(
                    BenchmarkId::new(format!("{name}/model{m}"), q),
                    &pts,
                    |b, pts| {
                        b.iter(|| {
                            for inv in &inverses {
                                inv.act_many(pts, &mut queries);
                                index.nearest_many(&queries, &mut out);
                            }
                            black_box(out[0].index)
                        })
                    },
                );
            }
        }
    }
    g.finish();
}

criterion_group!(
    benches,
    bench_update,
    bench_default,
    bench_moving,
    bench_searches
);
criterion_main!(benches);
