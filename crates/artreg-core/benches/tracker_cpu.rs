//! CPU time of one tracker update against its `13 x Q` nearest-neighbour searches alone, and of
//! several parts at once: the figures of BENCHMARKS.md ("Tracker"), on the shared machine where
//! wall time (criterion's) measures the other jobs. Times are this thread's CPU time per call
//! (`/proc/thread-self/schedstat`; wall time where that file is missing): the median of 5
//! batches of at least 0.25 s (and `--repeat` calls) each; the multi-part figure is the
//! process's CPU time (all threads) and the wall time per frame.
//!
//! Data: `support/box_scene.rs` (box model of 2000 / 20,000 points, scene of the visible faces
//! with 1 mm noise), one iteration (the default measurement), the tracker converged on a static
//! object, so every call does the same work; then the default update (3 iterations) at
//! Q = |O| = 2000 with each measurement model side by side. The searches are those of the update: at the sigma points of the
//! tracker's predicted `P- = P + Q`, with the tracker's index (grid margin = the gate).
//!
//!     cargo bench -p artreg-core --bench tracker_cpu -- [--repeat 20] [--quick]
//!
//! `--quick` runs one configuration (model 2000, grid 5 mm, Q = 2000) 200 times and prints
//! nothing else: the workload for `valgrind --tool=callgrind` instruction counts.

use std::hint::black_box;
use std::time::Instant;

use artreg_core::lie::LieGroup;
use artreg_core::nn::{ModelIndex, Nearest, SearchKind};
use artreg_core::tracker::{diag6, multi, MeasurementKind, Tracker, TrackerConfig};
use artreg_core::ukf::{sigma_points, SigmaWeights};
use artreg_core::SE3;
use nalgebra::Vector6;

#[path = "support/box_scene.rs"]
mod box_scene;
use box_scene::{scene, surface};

/// CPU time of this thread in seconds (`/proc/thread-self/schedstat`; wall time if missing).
/// The kernel brings a running thread's figure up to date only at scheduler ticks, so it is
/// read around batches of calls, never around one call.
fn cpu_time(start: &Instant) -> f64 {
    std::fs::read_to_string("/proc/thread-self/schedstat")
        .ok()
        .and_then(|s| s.split_whitespace().next()?.parse::<u64>().ok())
        .map_or_else(|| start.elapsed().as_secs_f64(), |ns| ns as f64 * 1e-9)
}

/// CPU time of the whole process (all threads) in seconds (`/proc/self/stat`, 100 Hz ticks).
fn process_cpu_time() -> f64 {
    std::fs::read_to_string("/proc/self/stat")
        .ok()
        .and_then(|s| {
            // Fields after the command's ')': state is field 3, utime 14, stime 15.
            let f: Vec<&str> = s.rsplit(')').next()?.split_whitespace().collect();
            let tick = |i: usize| f.get(i)?.parse::<u64>().ok();
            Some((tick(11)? + tick(12)?) as f64 / 100.0)
        })
        .unwrap_or(f64::NAN)
}

/// CPU time per call of `f`: the median over 5 batches of the batch's mean, each batch
/// `min_batch` seconds of calls or more (`repeat` calls at least).
fn median(mut f: impl FnMut(), repeat: usize) -> f64 {
    let t0 = Instant::now();
    f();
    let one = t0.elapsed().as_secs_f64().max(1e-7);
    let calls = repeat.max((0.25 / one).ceil() as usize);
    let mut v: Vec<f64> = (0..5)
        .map(|_| {
            let t = cpu_time(&t0);
            for _ in 0..calls {
                f();
            }
            (cpu_time(&t0) - t) / calls as f64
        })
        .collect();
    v.sort_by(f64::total_cmp);
    v[2]
}

fn pose() -> SE3 {
    SE3::exp(&Vector6::new(0.4, 0.1, 0.05, 0.2, -0.1, 0.7))
}

fn tracker(model: &[[f64; 3]], search: SearchKind, iterations: usize) -> Tracker {
    let cfg = TrackerConfig {
        iterations,
        search,
        ..TrackerConfig::default()
    };
    Tracker::new(model, pose(), diag6(0.003, 0.03), cfg).unwrap()
}

/// The `13 x Q` searches of the tracker's next update, alone (same index, same sigma points).
fn searches(trk: &Tracker, pts: &[[f64; 3]], index: &ModelIndex, repeat: usize) -> f64 {
    let w = SigmaWeights::new(&trk.config().ukf, 6).unwrap();
    let p_pred = trk.covariance() + trk.config().process_noise;
    let sp = sigma_points(trk.pose(), &p_pred, &w).unwrap();
    let inverses: Vec<SE3> = sp.points.iter().map(|s| s.inverse()).collect();
    let mut queries = vec![[0.0; 3]; pts.len()];
    let mut out = vec![Nearest::default(); pts.len()];
    median(
        || {
            for inv in &inverses {
                inv.act_many(pts, &mut queries);
                index.nearest_many(&queries, &mut out);
            }
            black_box(out[0].index);
        },
        repeat,
    )
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let repeat = args
        .iter()
        .position(|a| a == "--repeat")
        .and_then(|i| args.get(i + 1)?.parse().ok())
        .unwrap_or(20usize);
    let grid5 = SearchKind::Grid { cell: 0.005 };
    if args.iter().any(|a| a == "--quick") {
        let mut trk = tracker(&surface(2000, 0.0, false), grid5, 1);
        let pts = scene(2000, &pose());
        for _ in 0..200 {
            black_box(trk.update(&pts, &[], None).unwrap());
        }
        return;
    }
    let gate = TrackerConfig::default().gate;
    println!("| model | search | Q | update (ms) | 13xQ searches (ms) | ns/query | update / searches | us/point |");
    println!("|---:|---|---:|---:|---:|---:|---:|---:|");
    for (m, kinds) in [
        (
            2000usize,
            vec![("kd-tree", SearchKind::KdTree), ("grid 5 mm", grid5)],
        ),
        (
            20000,
            vec![
                ("kd-tree", SearchKind::KdTree),
                ("grid 5 mm", grid5),
                ("grid 3 mm", SearchKind::Grid { cell: 0.003 }),
            ],
        ),
    ] {
        let model = surface(m, 0.0, false);
        for (name, kind) in kinds {
            let mut trk = tracker(&model, kind, 1);
            let index = ModelIndex::build_with_margin(&model, &kind, gate).unwrap();
            for q in [500usize, 1000, 2000, 5000, 10000] {
                let pts = scene(q, &pose());
                for _ in 0..5 {
                    trk.update(&pts, &[], None).unwrap();
                }
                let s = searches(&trk, &pts, &index, repeat);
                let u = median(
                    || {
                        black_box(trk.update(&pts, &[], None).unwrap());
                    },
                    repeat,
                );
                println!(
                    "| {m} | {name} | {q} | {:.3} | {:.3} | {:.1} | {:.2} | {:.3} |",
                    u * 1e3,
                    s * 1e3,
                    s * 1e9 / (13 * q) as f64,
                    u / s,
                    u * 1e6 / q as f64
                );
            }
        }
    }
    let model = surface(2000, 0.0, false);
    let pts = scene(2000, &pose());
    // The default update (3 iterations) with each measurement model, side by side.
    println!("\nQ = |O| = 2000, grid 5 mm, 3 iterations (the default config but the measurement):");
    for (name, measurement) in [
        ("quadric (default)", MeasurementKind::Quadric),
        ("point", MeasurementKind::Point),
        ("plane", MeasurementKind::Plane),
    ] {
        let cfg = TrackerConfig {
            measurement,
            ..TrackerConfig::default()
        };
        let mut trk3 = Tracker::new(&model, pose(), diag6(0.003, 0.03), cfg).unwrap();
        for _ in 0..5 {
            trk3.update(&pts, &[], None).unwrap();
        }
        let u3 = median(
            || {
                black_box(trk3.update(&pts, &[], None).unwrap());
            },
            repeat,
        );
        println!("  {name}: {:.3} ms", u3 * 1e3);
    }

    // Seven parts, 0.25 m apart, 2000 scene points each, one iteration (rayon over parts).
    let mut parts = Vec::new();
    let mut segments = Vec::new();
    for i in 0..7 {
        let p = SE3::exp(&Vector6::new(
            0.25 * i as f64,
            0.0,
            0.5,
            0.0,
            0.0,
            0.3 * i as f64,
        ));
        let cfg = TrackerConfig {
            iterations: 1,
            ..TrackerConfig::default()
        };
        parts.push(Tracker::new(&model, p, diag6(0.003, 0.03), cfg).unwrap());
        segments.push(scene(2000, &p));
    }
    for _ in 0..5 {
        multi::update(&mut parts, &segments, &[], None).unwrap();
    }
    let n = repeat.max(20);
    let (c0, w0) = (process_cpu_time(), Instant::now());
    for _ in 0..n {
        black_box(multi::update(&mut parts, &segments, &[], None).unwrap());
    }
    let (cpu, wall) = (
        (process_cpu_time() - c0) / n as f64,
        w0.elapsed().as_secs_f64() / n as f64,
    );
    println!(
        "7 parts x 2000 points ({} rayon threads): {:.2} ms CPU per frame (all threads), {:.2} ms wall ({:.0} Hz)",
        rayon::current_num_threads(),
        cpu * 1e3,
        wall * 1e3,
        1.0 / wall
    );
}
