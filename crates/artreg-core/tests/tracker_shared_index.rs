//! Trackers built on one shared model index (`Tracker::with_index`): the same tracker as one
//! that builds its own, bit for bit, in every measurement and search kind; an index of the
//! wrong kind, or normals of the wrong length, are refused naming the argument.

mod tracker_support;

use std::sync::Arc;

use artreg_core::lie::LieGroup;
use artreg_core::nn::{ModelIndex, SearchKind};
use artreg_core::tracker::{diag6, MeasurementKind, Tracker, TrackerConfig};
use artreg_core::{Error, SE3};
use nalgebra::Vector6;
use tracker_support::{BoxScene, Rng};

const MEASUREMENTS: [MeasurementKind; 4] = [
    MeasurementKind::Point,
    MeasurementKind::Plane,
    MeasurementKind::Surface {
        neighbours: 8,
        patch: f64::INFINITY,
        sigma_matches: false,
    },
    MeasurementKind::Quadric,
];

fn config(search: SearchKind, measurement: MeasurementKind) -> TrackerConfig {
    TrackerConfig {
        search,
        measurement,
        ..TrackerConfig::default()
    }
}

/// Eight frames of a moving box (600 model points, 400 scene points a frame): every
/// measurement kind's tracker on one shared index (with and without given normals) gives
/// exactly the estimates of a tracker that builds its own index, frame after frame.
#[test]
fn a_tracker_on_a_shared_index_is_the_tracker_that_builds_its_own() {
    let mut rng = Rng(11);
    let start = SE3::exp(&Vector6::new(0.3, 0.1, 0.05, 0.2, -0.1, 0.4));
    let scene = BoxScene::new(&mut rng, [0.06, 0.04, 0.025], 600, start, 8, 0.004, 0.03);
    let frames: Vec<_> = (1..8)
        .map(|k| scene.view(&mut rng, k, 400, 0.001, 0.1))
        .collect();
    // Normals off the faces' (the model's PCA ones would do too): only their use matters.
    let normals: Vec<[f64; 3]> = scene
        .model
        .iter()
        .map(|p| [p[0] + 0.1, p[1] - 0.2, p[2] + 0.3])
        .collect();
    let init = start.plus(&rng.tangent(0.003, 0.02));
    let cov = diag6(0.005, 0.05);
    for search in [SearchKind::KdTree, SearchKind::Grid { cell: 0.005 }] {
        let cfg = config(search, MeasurementKind::Point);
        let margin = cfg.gate.max(cfg.tactile_gate);
        let index = Arc::new(ModelIndex::build_with_margin(&scene.model, &search, margin).unwrap());
        for measurement in MEASUREMENTS {
            for given in [None, Some(normals.as_slice())] {
                let cfg = config(search, measurement);
                let mut own = match given {
                    Some(n) => Tracker::with_normals(&scene.model, n, init, cov, cfg.clone()),
                    None => Tracker::new(&scene.model, init, cov, cfg.clone()),
                }
                .unwrap();
                let mut shared =
                    Tracker::with_index(Arc::clone(&index), given, init, cov, cfg).unwrap();
                assert_eq!(shared.spacing(), own.spacing());
                assert_eq!(shared.model_points(), own.model_points());
                for cloud in &frames {
                    let a = own.update(cloud, &[], None).unwrap();
                    let b = shared.update(cloud, &[], None).unwrap();
                    assert_eq!(
                        a,
                        b,
                        "{search:?} {measurement:?} normals {}",
                        given.is_some()
                    );
                }
            }
        }
    }
}

#[test]
fn an_index_of_another_kind_or_normals_of_another_length_are_refused() {
    let model = tracker_support::box_surface(&mut Rng(2), [0.06, 0.04, 0.025], 200);
    let tree = Arc::new(ModelIndex::build(&model, &SearchKind::KdTree).unwrap());
    let grid = config(SearchKind::Grid { cell: 0.005 }, MeasurementKind::Plane);
    let cov = diag6(0.005, 0.05);
    match Tracker::with_index(Arc::clone(&tree), None, SE3::identity(), cov, grid) {
        Err(Error::Invalid { arg: "index", .. }) => {}
        other => panic!("a kd-tree index for a grid search: {other:?}"),
    }
    let plane = config(SearchKind::KdTree, MeasurementKind::Plane);
    let short = vec![[0.0, 0.0, 1.0]; model.len() - 1];
    match Tracker::with_index(tree, Some(&short), SE3::identity(), cov, plane) {
        Err(Error::Invalid {
            arg: "model_normals",
            ..
        }) => {}
        other => panic!("one normal too few: {other:?}"),
    }
}
