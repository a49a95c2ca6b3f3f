//! Lost and found, covariance growth and caps, and input validation of the tracker.

mod tracker_support;

use artreg_core::lie::LieGroup;
use artreg_core::nn::SearchKind;
use artreg_core::tracker::{diag6, Tracker, TrackerConfig};
use artreg_core::{Error, SE3};
use nalgebra::{Matrix6, Vector3, Vector6};
use tracker_support::{pose_error, BoxScene, Rng};

fn config() -> TrackerConfig {
    TrackerConfig {
        search: SearchKind::KdTree,
        lost_translation_variance: 0.01 * 0.01,
        lost_rotation_variance: 0.1 * 0.1,
        ..TrackerConfig::default()
    }
}

fn clutter(rng: &mut Rng, centre: Vector3<f64>, n: usize) -> Vec<[f64; 3]> {
    (0..n)
        .map(|_| {
            [
                centre.x + rng.uniform(-0.05, 0.05),
                centre.y + rng.uniform(-0.05, 0.05),
                centre.z + rng.uniform(-0.05, 0.05),
            ]
        })
        .collect()
}

/// The track is lost after `k` frames without its object, ignores stray points near it while
/// lost (its pose does not move), grows `P` exactly by `Q` per frame up to the cap, and is
/// re-acquired when the object comes back near the prediction - but not when it comes back
/// far from it.
#[test]
fn lost_then_found_near_the_prediction_only() {
    let mut rng = Rng(7);
    let start = SE3::exp(&Vector6::new(0.3, 0.0, 0.1, 0.1, 0.2, 0.3));
    let scene = BoxScene::new(&mut rng, [0.05, 0.04, 0.03], 1200, start, 2, 0.0, 0.0);
    let cfg = config();
    let mut trk = Tracker::new(&scene.model, start, diag6(0.003, 0.03), cfg.clone()).unwrap();
    for _ in 0..3 {
        let est = trk
            .update(&scene.view(&mut rng, 0, 300, 0.001, 0.0), &[], None)
            .unwrap();
        assert!(!est.lost && est.inlier_fraction > 0.95);
    }
    let held = *trk.pose();
    let mut pose_at_loss = None;
    // The object is gone: a few stray points near it (10% of the frame), the rest far away.
    for k in 0..30 {
        let before = *trk.covariance();
        let mut pts = clutter(&mut rng, Vector3::new(2.0, 0.0, 0.0), 270);
        pts.extend(clutter(&mut rng, *start.translation(), 30));
        let est = trk.update(&pts, &[], None).unwrap();
        assert_eq!(est.lost, k + 1 >= cfg.lost_after, "frame {k}");
        if est.lost && k + 1 == cfg.lost_after {
            pose_at_loss = Some(est.world_T_part);
        }
        if est.lost && k + 1 > cfg.lost_after {
            assert_eq!(est.iterations, 0);
            assert_eq!(
                Some(est.world_T_part),
                pose_at_loss,
                "a lost track does not move"
            );
            let expect = before + cfg.process_noise;
            for i in 0..6 {
                let cap = if i < 3 {
                    cfg.lost_translation_variance
                } else {
                    cfg.lost_rotation_variance
                };
                let v = est.covariance[(i, i)];
                assert!(v <= cap * (1.0 + 1e-12), "variance {v} above cap {cap}");
                assert!(
                    (v - expect[(i, i)].min(cap)).abs() <= 1e-12 * cap,
                    "P grows by Q until the cap"
                );
            }
            assert!(est.covariance.cholesky().is_some());
        }
    }
    let lost_pose = *trk.pose();
    assert!(
        pose_error(&lost_pose, &held).0 < 0.01,
        "a lost track must not chase stray points"
    );
    // Back, but 25 cm away from the prediction: stays lost.
    let far = SE3::from_translation(Vector3::new(0.25, 0.0, 0.0)).compose(&start);
    let far_scene = BoxScene {
        poses: vec![far],
        ..scene_clone(&scene)
    };
    let est = trk
        .update(&far_scene.view(&mut rng, 0, 300, 0.001, 0.0), &[], None)
        .unwrap();
    assert!(est.lost);
    // Back near the prediction (8 mm off): re-acquired and converging.
    let near = start.plus(&Vector6::new(0.008, -0.004, 0.0, 0.0, 0.0, 0.05));
    let near_scene = BoxScene {
        poses: vec![near],
        ..scene_clone(&scene)
    };
    let mut last = f64::INFINITY;
    for _ in 0..4 {
        let est = trk
            .update(&near_scene.view(&mut rng, 0, 300, 0.001, 0.0), &[], None)
            .unwrap();
        assert!(!est.lost);
        last = pose_error(&est.world_T_part, &near).0;
    }
    assert!(last < 0.0015, "re-acquired track error {last}");
}

fn scene_clone(s: &BoxScene) -> BoxScene {
    BoxScene {
        half: s.half,
        model: s.model.clone(),
        camera: s.camera,
        poses: s.poses.clone(),
    }
}

/// A frame with no measurement grows P by exactly Q, and a known increment moves the pose.
#[test]
fn predict_adds_q_once_and_applies_the_increment() {
    let model = vec![[0.0, 0.0, 0.0], [0.01, 0.0, 0.0], [0.0, 0.01, 0.0]];
    let p0 = diag6(0.01, 0.1);
    let cfg = config();
    let mut trk = Tracker::new(&model, SE3::identity(), p0, cfg.clone()).unwrap();
    let u = SE3::exp(&Vector6::new(0.1, 0.0, 0.0, 0.0, 0.0, 0.3));
    trk.predict(Some(&u));
    assert_eq!(*trk.pose(), u);
    assert!((trk.covariance() - (p0 + cfg.process_noise)).amax() < 1e-15);
    let est = trk.update(&[], &[], None).unwrap();
    assert_eq!(est.iterations, 0);
    assert!((est.covariance - (p0 + cfg.process_noise * 2.0)).amax() < 1e-15);
}

#[test]
fn bad_inputs_name_the_argument() {
    let model = vec![[0.0, 0.0, 0.0], [0.01, 0.0, 0.0]];
    let p0 = diag6(0.01, 0.1);
    let ok = TrackerConfig::default();
    let arg_of = |e: Error| match e {
        Error::NonFinite { arg }
        | Error::Empty { arg }
        | Error::Invalid { arg, .. }
        | Error::ZeroNorm { arg, .. } => arg,
        other => panic!("unexpected {other:?}"),
    };
    let cases: Vec<(TrackerConfig, &str)> = vec![
        (
            TrackerConfig {
                gate: 0.0,
                ..ok.clone()
            },
            "gate",
        ),
        (
            TrackerConfig {
                sensor_sigma: f64::NAN,
                ..ok.clone()
            },
            "sensor_sigma",
        ),
        (
            TrackerConfig {
                tactile_gate: -1.0,
                ..ok.clone()
            },
            "tactile_gate",
        ),
        (
            TrackerConfig {
                iterations: 0,
                ..ok.clone()
            },
            "iterations",
        ),
        (
            TrackerConfig {
                lost_after: 0,
                ..ok.clone()
            },
            "lost_after",
        ),
        (
            TrackerConfig {
                min_inlier_fraction: 1.5,
                ..ok.clone()
            },
            "min_inlier_fraction",
        ),
        (
            TrackerConfig {
                process_noise: -Matrix6::identity(),
                ..ok.clone()
            },
            "process_noise",
        ),
        (
            TrackerConfig {
                search: SearchKind::Grid { cell: 0.0 },
                ..ok.clone()
            },
            "cell",
        ),
    ];
    for (cfg, arg) in cases {
        let e = Tracker::new(&model, SE3::identity(), p0, cfg).unwrap_err();
        assert_eq!(arg_of(e), arg);
    }
    let e = Tracker::new(&model, SE3::identity(), -p0, ok.clone()).unwrap_err();
    assert_eq!(arg_of(e), "covariance");
    let e = Tracker::new(&[], SE3::identity(), p0, ok.clone()).unwrap_err();
    assert_eq!(arg_of(e), "model_points");
    let e = Tracker::new(
        &[[f64::INFINITY, 0.0, 0.0]],
        SE3::identity(),
        p0,
        ok.clone(),
    )
    .unwrap_err();
    assert_eq!(arg_of(e), "model_points");
    let mut trk = Tracker::new(&model, SE3::identity(), p0, ok).unwrap();
    assert_eq!(
        arg_of(trk.update(&[[f64::NAN, 0.0, 0.0]], &[], None).unwrap_err()),
        "scene_points"
    );
    assert_eq!(
        arg_of(trk.update(&[], &[[0.0, f64::NAN, 0.0]], None).unwrap_err()),
        "tactile_points"
    );
}

/// Huge-but-finite settings are refused by name, with the accepted range: covariances beyond
/// `MAX_VARIANCE` (initial, reset and process noise), an iteration count beyond
/// `MAX_ITERATIONS`, an `alpha` whose `alpha^2 (M + kappa)` overflows, and a gate that makes
/// the grid too large.
#[test]
fn huge_settings_name_the_argument() {
    use artreg_core::tracker::{MAX_ITERATIONS, MAX_VARIANCE};
    let model = tracker_support::box_surface(&mut Rng(5), [0.05, 0.04, 0.03], 300);
    let huge = Matrix6::identity() * 1e300;
    let arg_of = |e: Error| match e {
        Error::Invalid { arg, .. } | Error::NonFinite { arg } => arg,
        other => panic!("unexpected {other:?}"),
    };
    let new = |cov: Matrix6<f64>, cfg: TrackerConfig| {
        Tracker::new(&model, SE3::identity(), cov, cfg).map(|_| ())
    };
    assert_eq!(arg_of(new(huge, config()).unwrap_err()), "covariance");
    let edge = Matrix6::identity() * MAX_VARIANCE;
    assert!(new(edge, config()).is_ok());
    let mut trk = Tracker::new(&model, SE3::identity(), diag6(0.01, 0.1), config()).unwrap();
    assert_eq!(
        arg_of(trk.reset(SE3::identity(), huge).unwrap_err()),
        "covariance"
    );
    let cases: [(TrackerConfig, &str); 4] = [
        (
            TrackerConfig {
                process_noise: huge,
                ..config()
            },
            "process_noise",
        ),
        (
            TrackerConfig {
                iterations: MAX_ITERATIONS + 1,
                ..config()
            },
            "iterations",
        ),
        (
            TrackerConfig {
                ukf: artreg_core::ukf::UkfParams {
                    alpha: 1e300,
                    ..Default::default()
                },
                ..config()
            },
            "alpha",
        ),
        (
            TrackerConfig {
                gate: 1e20,
                search: SearchKind::Grid { cell: 0.005 },
                ..config()
            },
            "gate",
        ),
    ];
    for (cfg, want) in cases {
        assert_eq!(arg_of(new(diag6(0.01, 0.1), cfg).unwrap_err()), want);
    }
}
