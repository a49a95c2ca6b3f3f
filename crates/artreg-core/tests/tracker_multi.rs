//! Several boxes at once: point-level assignment, shuffled and merged segments, unclaimed points.

mod tracker_support;

use artreg_core::lie::LieGroup;
use artreg_core::nn::SearchKind;
use artreg_core::tracker::multi::MultiTracker;
use artreg_core::tracker::{diag6, Tracker, TrackerConfig};
use artreg_core::SE3;
use nalgebra::Vector3;
use tracker_support::{pose_error, BoxScene, Rng};

/// Four boxes in a row, the first two touching (their views arrive as one merged segment), the
/// segments shuffled every frame, plus clutter far from every box: each track stays on its box
/// (error below 2 mm at the end), and the clutter comes back unclaimed.
#[test]
fn tracks_stay_on_their_objects_with_merged_and_shuffled_segments() {
    let mut rng = Rng(42);
    let half = [0.04, 0.03, 0.02];
    let frames = 10;
    let starts =
        [-0.04, 0.04, 0.2, 0.35].map(|x| SE3::from_translation(Vector3::new(x, 0.5, half[2])));
    let scenes: Vec<BoxScene> = starts
        .iter()
        .map(|s| BoxScene::new(&mut rng, half, 800, *s, frames, 0.0015, 0.01))
        .collect();
    let cfg = TrackerConfig {
        search: SearchKind::KdTree,
        gate: 0.015,
        ..TrackerConfig::default()
    };
    let trackers = scenes
        .iter()
        .map(|s| {
            Tracker::new(
                &s.model,
                s.poses[0].plus(&rng.tangent(0.002, 0.01)),
                diag6(0.003, 0.03),
                cfg.clone(),
            )
            .unwrap()
        })
        .collect();
    let mut mt = MultiTracker::new(trackers).unwrap();
    for k in 1..frames {
        let views: Vec<Vec<[f64; 3]>> = scenes
            .iter()
            .map(|s| s.view(&mut rng, k, 250, 0.001, 0.0))
            .collect();
        let mut segments = vec![
            [views[0].clone(), views[1].clone()].concat(),
            views[2].clone(),
            views[3].clone(),
        ];
        let far: Vec<[f64; 3]> = (0..40)
            .map(|_| {
                [
                    rng.uniform(-0.2, 0.5),
                    rng.uniform(0.7, 0.9),
                    rng.uniform(0.0, 0.1),
                ]
            })
            .collect();
        segments.push(far.clone());
        let order = (k * 7) % 4;
        segments.rotate_left(order);
        segments.swap(0, 3);
        let out = mt.update(&segments, &[], None).unwrap();
        assert_eq!(out.estimates.len(), 4);
        for f in &far {
            assert!(out.unclaimed.contains(f), "clutter claimed");
        }
        for (i, est) in out.estimates.iter().enumerate() {
            assert!(!est.lost);
            let (et, _) = pose_error(&est.world_T_part, &scenes[i].poses[k]);
            assert!(et < 0.004, "frame {k} part {i}: {et}");
            if k == frames - 1 {
                assert!(et < 0.002, "final error of part {i}: {et}");
            }
        }
    }
}

/// Assignment picks the nearest predicted model within the gate, point by point.
#[test]
fn each_point_goes_to_the_nearest_part_within_its_gate() {
    let line: Vec<[f64; 3]> = (0..11)
        .map(|i| [i as f64 * 0.01 - 0.05, 0.0, 0.0])
        .collect();
    let cfg = TrackerConfig {
        search: SearchKind::KdTree,
        gate: 0.03,
        ..TrackerConfig::default()
    };
    let a = Tracker::new(&line, SE3::identity(), diag6(0.01, 0.1), cfg.clone()).unwrap();
    let b = Tracker::new(
        &line,
        SE3::from_translation(Vector3::new(0.0, 0.05, 0.0)),
        diag6(0.01, 0.1),
        cfg,
    )
    .unwrap();
    let mt = MultiTracker::new(vec![a, b]).unwrap();
    let pts = [
        [0.0, 0.01, 0.0],
        [0.0, 0.04, 0.0],
        [0.02, 0.026, 0.0],
        [0.0, 0.2, 0.0],
        [0.3, 0.0, 0.0],
    ];
    assert_eq!(
        mt.assign(&pts, false),
        vec![Some(0), Some(1), Some(1), None, None]
    );
}
