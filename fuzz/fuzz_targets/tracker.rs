//! The tracker fed arbitrary bytes: config, model, initial pose and covariance, then a few
//! frames of scene and tactile points, increments and predictions; models from segments
//! (with completion) and several parts at once. Errors are fine, panics are not. On moderate
//! inputs an accepted step must leave a finite pose and a symmetric positive definite
//! covariance.
#![no_main]

use artreg_core::lie::LieGroup;
use artreg_core::nn::SearchKind;
use artreg_core::tracker::model::{model_from_segment, Completion};
use artreg_core::tracker::{multi, MeasurementKind, PoseEstimate, Tracker, TrackerConfig};
use artreg_core::ukf::UkfParams;
use artreg_core::SE3;
use artreg_fuzz::{coarse_cell, extent, Bytes};
use libfuzzer_sys::fuzz_target;
use nalgebra::{Matrix6, Vector6};

fn config(b: &mut Bytes<'_>, raw: bool) -> TrackerConfig {
    let d = TrackerConfig::default();
    // Each field is the default, a moderate value or (raw mode) any f64, chosen by a byte.
    let mut f = |def: f64, lo: f64, hi: f64| match b.u8() % 4 {
        0 | 1 => def,
        2 => b.positive(false, lo, hi),
        _ => b.positive(raw, lo, hi),
    };
    let ukf = UkfParams {
        alpha: f(1.0, 0.5, 2.0),
        beta: f(2.0, 0.0, 3.0),
        kappa: f(0.0, 0.0, 3.0),
    };
    let st = f(0.003, 1e-4, 0.02);
    let sr = f(0.03, 1e-3, 0.2);
    let sensor_sigma = f(d.sensor_sigma, 1e-4, 0.01);
    let gate = f(d.gate, 1e-3, 0.1);
    let tactile_sigma = f(d.tactile_sigma, 1e-4, 0.01);
    let tactile_gate = f(d.tactile_gate, 1e-3, 0.1);
    let min_inlier_fraction = f(d.min_inlier_fraction, 0.0, 1.0);
    let lost_t = f(d.lost_translation_variance, 1e-4, 0.1);
    let lost_r = f(d.lost_rotation_variance, 1e-3, 1.0);
    let iterations = usize::from(b.u8() % 5); // 0 is refused by validate()
    let step_tolerance = f(d.step_tolerance, 0.0, 0.01);
    let point_first = b.u8() % 2 == 0;
    let lost_after = usize::from(b.u8() % 5);
    // Mostly kd-trees; grids no finer than 1/4 of the model (see `coarse_cell`, set later).
    let search = match b.u8() % 8 {
        0..=4 => SearchKind::KdTree,
        5 => SearchKind::Grid { cell: 0.002 },
        6 => SearchKind::Grid { cell: 0.01 },
        _ => SearchKind::Grid {
            cell: if raw { b.raw() } else { 0.005 },
        },
    };
    let measurement = if b.u8() % 2 == 0 {
        MeasurementKind::Point
    } else {
        MeasurementKind::Plane
    };
    TrackerConfig {
        ukf,
        process_noise: artreg_core::tracker::diag6(st, sr),
        sensor_sigma,
        gate,
        tactile_sigma,
        tactile_gate,
        iterations,
        step_tolerance,
        point_first,
        min_inlier_fraction,
        lost_after,
        lost_translation_variance: lost_t,
        lost_rotation_variance: lost_r,
        search,
        measurement,
    }
}

fn covariance(b: &mut Bytes<'_>, raw: bool) -> Matrix6<f64> {
    match b.u8() % 4 {
        // A full raw matrix: mostly refused (asymmetric, indefinite, NaN).
        0 => Matrix6::from_row_slice(&b.array::<36>(true, 1.0)),
        // A + A^T + c I from moderate entries: symmetric, sometimes indefinite.
        1 => {
            let a = Matrix6::from_row_slice(&b.array::<36>(false, 1e-3));
            a + a.transpose() + Matrix6::identity() * b.positive(raw, 1e-6, 1e-2)
        }
        _ => artreg_core::tracker::diag6(b.positive(raw, 1e-4, 0.02), b.positive(raw, 1e-3, 0.2)),
    }
}

fn pose(b: &mut Bytes<'_>, raw: bool) -> SE3 {
    let v = b.array::<3>(raw, 0.2);
    let w = b.array::<3>(raw, 1.7);
    SE3::exp(&Vector6::new(v[0], v[1], v[2], w[0], w[1], w[2]))
}

fn check(est: &PoseEstimate, moderate: bool) {
    if !moderate {
        return;
    }
    let m = est.world_T_part.to_matrix();
    assert!(m.iter().all(|x| x.is_finite()), "pose not finite: {m}");
    let p = &est.covariance;
    assert!(
        p.iter().all(|x| x.is_finite()),
        "covariance not finite: {p}"
    );
    assert!(
        (p - p.transpose()).amax() <= 1e-12 * p.amax(),
        "covariance not symmetric: {p}"
    );
    assert!(
        p.cholesky().is_some(),
        "covariance not positive definite: {p}"
    );
    assert!((0.0..=1.0).contains(&est.inlier_fraction));
}

fuzz_target!(|data: &[u8]| {
    let mut b = Bytes::new(data);
    let raw = b.u8() & 1 == 1;
    let cfg = config(&mut b, raw);
    let scale = if raw { 1.0 } else { 0.05 };
    let model = b.points(32, raw, scale);
    let mut cfg = cfg;
    if let SearchKind::Grid { cell } = cfg.search {
        // The grid reaches one gate beyond the model, and completion adds points below the
        // segment (allow for twice its extent).
        let gate = if cfg.gate.is_finite() { cfg.gate } else { 0.0 };
        cfg.search = SearchKind::Grid {
            cell: coarse_cell(cell, 2.0 * extent(&model) + 2.0 * gate.abs()),
        };
    }
    let start = pose(&mut b, raw);
    let cov = covariance(&mut b, raw);
    let from_segment = b.u8() % 3;
    let tracker = if from_segment == 0 {
        Tracker::new(&model, start, cov, cfg.clone())
    } else {
        let up = if b.u8() & 1 == 0 {
            [0.0, 0.0, 1.0]
        } else {
            b.array::<3>(raw, 1.0)
        };
        let completion = if from_segment == 1 {
            Completion::None
        } else {
            Completion::Extrude {
                support: match b.u8() % 3 {
                    0 => None,
                    1 => Some(b.value(raw, 0.1)),
                    _ => Some(b.raw()),
                },
            }
        };
        model_from_segment(&model, &up, completion)
            .and_then(|m| Tracker::new(&m.model_points, m.world_T_part, cov, cfg.clone()))
    };
    let Ok(mut trk) = tracker else { return };
    let mut other = trk.clone();
    // A handful of frames: scene points near the model (moved by the pose) or anywhere.
    let frames = 1 + usize::from(b.u8() % 3);
    for _ in 0..frames {
        let kind = b.u8();
        let scene = b.points(24, raw, scale);
        let touch = b.points(8, raw, scale);
        let inc = (kind & 2 == 2).then(|| pose(&mut b, raw));
        let moderate = !raw && model.iter().flatten().all(|x| x.is_finite());
        match kind % 4 {
            0 => trk.predict(inc.as_ref()),
            1 => {
                // Several parts at once, the same points split between them.
                let mut both = vec![trk.clone(), other.clone()];
                let incs = [inc, None];
                if let Ok(out) = multi::update(&mut both, &[scene.clone()], &touch, Some(&incs)) {
                    for e in &out.estimates {
                        check(e, moderate);
                    }
                    assert_eq!(
                        out.unclaimed.len()
                            + out.estimates.iter().map(|e| e.inliers).sum::<usize>()
                            <= scene.len() + out.estimates.len() * scene.len(),
                        true
                    );
                    other = both.pop().expect("two trackers");
                    trk = both.pop().expect("two trackers");
                }
            }
            _ => {
                // The scene as the model seen at the current pose, plus the fuzzer's points.
                let mut seen = vec![[0.0; 3]; trk.model_points().len()];
                trk.pose().act_many(trk.model_points(), &mut seen);
                seen.extend_from_slice(&scene);
                if let Ok(e) = trk.update(&seen, &touch, inc.as_ref()) {
                    check(&e, moderate);
                }
            }
        }
    }
    let _ = trk.pose().log();
});
