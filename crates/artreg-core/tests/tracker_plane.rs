//! Point-to-plane measurement (`MeasurementKind::Plane`): the model normals against the exact
//! normals of a box, and tracking accuracy against ground truth where point-to-point has a
//! floor (a large flat-faced part whose model is sampled far more coarsely than the scene).

mod tracker_support;

use artreg_core::lie::LieGroup;
use artreg_core::nn::{ModelIndex, SearchKind};
use artreg_core::tracker::{diag6, MeasurementKind, Tracker, TrackerConfig};
use artreg_core::SE3;
use nalgebra::Vector6;
use tracker_support::{box_surface, pose_error, BoxScene, Rng};

/// On a box surface, every model point whose neighbourhood lies on one face (farther than the
/// neighbourhood's radius from an edge) gets that face's normal, up to sign, to rounding.
#[test]
fn normals_of_box_faces_are_exact() {
    let h = [0.06, 0.04, 0.025];
    let model = box_surface(&mut Rng(3), h, 3000);
    let index = ModelIndex::build(&model, &SearchKind::KdTree).unwrap();
    let normals = index.normals();
    assert_eq!(normals.len(), model.len());
    let mut checked = 0;
    for (p, n) in model.iter().zip(normals) {
        let norm = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
        assert!((norm - 1.0).abs() < 1e-12);
        let face = (0..3).find(|&k| p[k].abs() == h[k]).unwrap();
        // Neighbourhood radius: 12 points at this density lie within ~1 cm.
        let margin = 0.012;
        if (0..3).all(|k| k == face || p[k].abs() < h[k] - margin) {
            assert!(1.0 - n[face].abs() < 1e-12, "point {p:?}: normal {n:?}");
            checked += 1;
        }
    }
    assert!(checked > 1000, "{checked} interior points");
}

/// Mean translation and rotation error of one seeded run.
fn run(seed: u64, measurement: MeasurementKind) -> (f64, f64) {
    let mut rng = Rng(seed);
    let start = SE3::exp(&Vector6::new(0.4, 0.1, 0.05, 0.3, -0.2, 0.6));
    // A 30 x 20 x 4 cm slab: two large faces. Model: 600 points (~1.6 cm apart); each frame's
    // scene: 800 fresh points of the visible faces, 1 mm depth noise, 10% outliers.
    let scene = BoxScene::new(&mut rng, [0.15, 0.10, 0.02], 600, start, 10, 0.002, 0.01);
    let init = start.plus(&rng.tangent(0.003, 0.02));
    let config = TrackerConfig {
        search: SearchKind::KdTree,
        measurement,
        ..TrackerConfig::default()
    };
    let mut trk = Tracker::new(&scene.model, init, diag6(0.005, 0.05), config).unwrap();
    let (mut st, mut sr) = (0.0, 0.0);
    for k in 1..10 {
        let cloud = scene.view(&mut rng, k, 800, 0.001, 0.1);
        let est = trk.update(&cloud, &[], None).unwrap();
        let (et, er) = pose_error(&est.world_T_part, &scene.poses[k]);
        st += et;
        sr += er;
    }
    (st / 9.0, sr / 9.0)
}

/// Same seeds, same frames: point-to-plane beats point-to-point on a coarse model of a flat
/// part, where the nearest-point residual is quantised by the model spacing.
#[test]
fn plane_beats_point_on_a_coarse_model_of_a_flat_part() {
    let seeds = 100..104;
    let mean = |m: MeasurementKind| {
        let runs: Vec<(f64, f64)> = seeds.clone().map(|s| run(s, m)).collect();
        let n = runs.len() as f64;
        (
            runs.iter().map(|r| r.0).sum::<f64>() / n,
            runs.iter().map(|r| r.1).sum::<f64>() / n,
        )
    };
    let (pt, pr) = mean(MeasurementKind::Point);
    let (lt, lr) = mean(MeasurementKind::Plane);
    eprintln!("point: {pt:.5} m {pr:.5} rad; plane: {lt:.5} m {lr:.5} rad");
    assert!(lt < pt, "plane {lt} vs point {pt}");
    assert!(lr <= pr * 1.05, "plane {lr} rad vs point {pr} rad");
}

/// Exact normals of a box's faces (outward), one per surface point.
fn box_normals(model: &[[f64; 3]], h: [f64; 3]) -> Vec<[f64; 3]> {
    model
        .iter()
        .map(|p| {
            let k = (0..3).find(|&k| (p[k].abs() - h[k]).abs() < 1e-12).unwrap();
            let mut n = [0.0; 3];
            n[k] = p[k].signum();
            n
        })
        .collect()
}

/// At the true pose the surface match's rows nearly vanish and the nearest point's plane's do
/// not: a box seen from a corner, exact scene points on its visible faces (fresh samples, not
/// the model's), the exact face normals, the filter started at the true pose with a small
/// prior (so the sigma points' curvature adds little). A scene point within about half the
/// model spacing of an edge is often nearest to a model point on the other face, whose plane
/// it is off by up to that much, and point to plane moves off the truth; among its 8 nearest
/// model points one usually lies on its own face, whose plane passes through it, so the
/// surface match moves an order of magnitude less (what is left: points whose own face has
/// no model point near them in this random sampling).
#[test]
fn surface_match_keeps_the_true_pose_where_the_nearest_plane_moves() {
    let h = [0.15, 0.10, 0.06];
    let mut rng = Rng(11);
    let model = box_surface(&mut rng, h, 1500);
    let normals = box_normals(&model, h);
    let towards = nalgebra::Vector3::new(0.6, -0.5, 0.8);
    let scene_local =
        tracker_support::visible_box_points(&box_surface(&mut rng, h, 4000), h, &towards);
    let truth = SE3::exp(&Vector6::new(0.2, -0.1, 0.4, 0.3, -0.2, 0.5));
    let scene = tracker_support::observe(&mut rng, &truth, &scene_local, 0.0);
    let moved = |measurement: MeasurementKind| {
        let config = TrackerConfig {
            search: SearchKind::KdTree,
            measurement,
            iterations: 3,
            ..TrackerConfig::default()
        };
        let mut trk =
            Tracker::with_normals(&model, &normals, truth, diag6(1e-4, 1e-3), config).unwrap();
        let est = trk.correct(&scene, &[]).unwrap();
        pose_error(&est.world_T_part, &truth)
    };
    let (st, sr) = moved(MeasurementKind::Surface {
        neighbours: 8,
        patch: f64::INFINITY,
        sigma_matches: false,
    });
    let (pt, pr) = moved(MeasurementKind::Plane);
    eprintln!("surface: {st:e} m {sr:e} rad; plane: {pt:e} m {pr:e} rad");
    assert!(pt > 2e-5 && pr > 2e-4, "plane moved only {pt} m {pr} rad");
    assert!(
        st < 0.1 * pt && sr < 0.1 * pr,
        "surface moved {st} m {sr} rad"
    );
}
