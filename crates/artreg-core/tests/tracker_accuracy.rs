//! Tracking accuracy against the ground truth of seeded one-view box scenes, judged over many
//! seeds (RMSE and mean), with depth-like noise and outliers.

mod tracker_support;

use artreg_core::lie::LieGroup;
use artreg_core::nn::SearchKind;
use artreg_core::tracker::{diag6, Tracker, TrackerConfig};
use artreg_core::SE3;
use nalgebra::Vector6;
use tracker_support::{pose_error, BoxScene, Rng};

struct Run {
    mean_t: f64,
    final_t: f64,
    mean_r: f64,
}

fn run(seed: u64, config: &TrackerConfig, frames: usize) -> Run {
    let mut rng = Rng(seed);
    let start = SE3::exp(&Vector6::new(0.4, 0.1, 0.05, 0.2, -0.1, 0.7));
    let scene = BoxScene::new(
        &mut rng,
        [0.06, 0.04, 0.025],
        1500,
        start,
        frames,
        0.002,
        0.015,
    );
    let init = start.plus(&rng.tangent(0.003, 0.02));
    let mut trk = Tracker::new(&scene.model, init, diag6(0.005, 0.05), config.clone()).unwrap();
    let (mut st, mut sr, mut last) = (0.0, 0.0, 0.0);
    for k in 1..frames {
        let cloud = scene.view(&mut rng, k, 300, 0.001, 0.1);
        let est = trk.update(&cloud, &[], None).unwrap();
        assert!(!est.lost, "seed {seed} frame {k}: lost");
        let (et, er) = pose_error(&est.world_T_part, &scene.poses[k]);
        st += et;
        sr += er;
        last = et;
    }
    let n = (frames - 1) as f64;
    Run {
        mean_t: st / n,
        final_t: last,
        mean_r: sr / n,
    }
}

/// Over 6 seeds of 16 frames (1 mm noise, 10% outliers, three faces seen, 2 mm and ~0.015 rad
/// of motion per frame): mean translation error below 1 mm, rotation below 1 degree, the worst
/// final error below 3 mm. (With one iteration per frame the rotation error is ~1.7 degrees.)
/// The larger many-seed study runs in Python against the release build (tests/test_tracker_accuracy.py).
#[test]
fn tracks_partial_noisy_boxes_over_many_seeds() {
    // The kd-tree: the grid is exact too (the nn tests prove it), and far cheaper to build in
    // an unoptimised test build.
    let config = TrackerConfig {
        search: SearchKind::KdTree,
        ..TrackerConfig::default()
    };
    let runs: Vec<Run> = (0..6).map(|s| run(100 + s, &config, 16)).collect();
    let mean_t = runs.iter().map(|r| r.mean_t).sum::<f64>() / runs.len() as f64;
    let mean_r = runs.iter().map(|r| r.mean_r).sum::<f64>() / runs.len() as f64;
    let worst_final = runs.iter().map(|r| r.final_t).fold(0.0, f64::max);
    eprintln!("mean t {mean_t:.5} m, mean r {mean_r:.5} rad, worst final {worst_final:.5} m");
    assert!(mean_t < 0.001, "mean translation error {mean_t}");
    assert!(mean_r < 1f64.to_radians(), "mean rotation error {mean_r}");
    assert!(worst_final < 0.003, "worst final error {worst_final}");
}
