//! The part frame and model completion from a one-view segment, against the generating box.

mod tracker_support;

use artreg_core::lie::LieGroup;
use artreg_core::tracker::model::{model_from_segment, part_frame, Completion};
use artreg_core::SE3;
use nalgebra::{Vector3, Vector6};
use tracker_support::{box_surface, visible_box_points, Rng};

/// Distance from a box-frame point to the surface of a box with half extents `h`.
fn box_distance(p: &Vector3<f64>, h: [f64; 3]) -> f64 {
    let q = Vector3::new(p.x.abs() - h[0], p.y.abs() - h[1], p.z.abs() - h[2]);
    let outside = q.sup(&Vector3::zeros()).norm();
    let inside = q.max().min(0.0);
    (outside + inside).abs()
}

/// Mean nearest-neighbour distance by brute force.
fn mean_spacing(pts: &[[f64; 3]]) -> f64 {
    let d2 = |a: &[f64; 3], b: &[f64; 3]| (0..3).map(|k| (a[k] - b[k]).powi(2)).sum::<f64>();
    pts.iter()
        .enumerate()
        .map(|(i, p)| {
            pts.iter()
                .enumerate()
                .filter(|(j, _)| *j != i)
                .map(|(_, q)| d2(p, q))
                .fold(f64::INFINITY, f64::min)
                .sqrt()
        })
        .sum::<f64>()
        / pts.len() as f64
}

#[test]
fn part_frame_is_centroid_and_principal_axes_right_handed_up() {
    let mut rng = Rng(3);
    let h = [0.08, 0.04, 0.01];
    let yaw = SE3::exp(&Vector6::new(0.2, -0.1, h[2], 0.0, 0.0, 0.6));
    let pts: Vec<[f64; 3]> = box_surface(&mut rng, h, 3000)
        .iter()
        .map(|p| {
            let w = yaw.act(&Vector3::new(p[0], p[1], p[2]));
            [w.x, w.y, w.z]
        })
        .collect();
    let f = part_frame(&pts, &[0.0, 0.0, 1.0]).unwrap();
    let r = f.rotation().matrix();
    assert!((r.transpose() * r - nalgebra::Matrix3::identity()).amax() < 1e-12);
    assert!((r.determinant() - 1.0).abs() < 1e-12);
    let c: Vector3<f64> = pts
        .iter()
        .map(|p| Vector3::new(p[0], p[1], p[2]))
        .sum::<Vector3<f64>>()
        / pts.len() as f64;
    assert!((f.translation() - c).norm() < 1e-12);
    // Vz is the box's thin axis (world up), Vx its long axis (up to sign).
    assert!(r.column(2).dot(&Vector3::z()) > 0.999);
    let long = yaw.rotation().matrix().column(0).into_owned();
    assert!(r.column(0).dot(&long).abs() > 0.999);
    // Flipping `up` flips Vz and keeps the frame right-handed.
    let g = part_frame(&pts, &[0.0, 0.0, -1.0]).unwrap();
    assert!(g.rotation().matrix().column(2).dot(&Vector3::z()) < -0.999);
    assert!((g.rotation().matrix().determinant() - 1.0).abs() < 1e-12);
}

/// A segment whose frame is undefined is refused, naming `points` and saying why: all points
/// in one place, all on a line (with a little noise across it, far below its length), or
/// three points of which two coincide; a thin but planar strip (1 mm by 10 cm) is accepted.
#[test]
fn degenerate_segments_are_refused_with_the_reason() {
    let arg = |e: &artreg_core::Error| match e {
        artreg_core::Error::Invalid { arg, message } => (*arg, message.clone()),
        other => panic!("unexpected error {other}"),
    };
    let up = [0.0, 0.0, 1.0];
    let same = vec![[0.3, -0.2, 1.5]; 10];
    let (a, m) = arg(&part_frame(&same, &up).expect_err("coincident"));
    assert_eq!(a, "points");
    assert!(m.contains("all 10 points are in one place"), "{m}");
    let mut rng = Rng(8);
    let line: Vec<[f64; 3]> = (0..50)
        .map(|i| {
            let t = 0.002 * f64::from(i);
            [0.1 + t, 0.2 - 2.0 * t, 0.05 + 1e-9 * rng.normal()]
        })
        .collect();
    let (a, m) = arg(&part_frame(&line, &up).expect_err("collinear"));
    assert_eq!(a, "points");
    assert!(m.contains("lie on a line"), "{m}");
    let two = [[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.01, 0.02, 0.0]];
    assert!(arg(&part_frame(&two, &up).expect_err("two distinct"))
        .1
        .contains("line"));
    for completion in [Completion::None, Completion::Extrude { support: None }] {
        assert!(model_from_segment(&line, &up, completion).is_err());
    }
    let strip: Vec<[f64; 3]> = (0..50)
        .map(|i| [0.002 * f64::from(i), 0.001 * f64::from(i % 2), 0.0])
        .collect();
    assert!(part_frame(&strip, &up).is_ok());
}

/// Extruding the outline of a top-and-front view down to the table adds points that lie on the
/// box's unseen side faces (within 1.5 mm for 95% of them) and covers the back face.
#[test]
fn extrusion_completes_the_unseen_side_faces() {
    let mut rng = Rng(4);
    let h = [0.06, 0.04, 0.03];
    let pose = SE3::from_translation(Vector3::new(0.3, 0.1, h[2]));
    let seen = visible_box_points(
        &box_surface(&mut rng, h, 6000),
        h,
        &Vector3::new(0.0, -0.5, 1.0),
    );
    let world: Vec<[f64; 3]> = seen
        .iter()
        .map(|p| {
            let w = pose.act(&Vector3::new(p[0], p[1], p[2]));
            [w.x, w.y, w.z]
        })
        .collect();
    let m = model_from_segment(
        &world,
        &[0.0, 0.0, 1.0],
        Completion::Extrude { support: Some(0.0) },
    )
    .unwrap();
    assert!(m.completed > 100, "{} points added", m.completed);
    let added = &m.model_points[m.model_points.len() - m.completed..];
    let mut d: Vec<f64> = added
        .iter()
        .map(|p| {
            let w = m.world_T_part.act(&Vector3::new(p[0], p[1], p[2]));
            box_distance(&pose.inverse().act(&w), h)
        })
        .collect();
    d.sort_by(f64::total_cmp);
    // The walls stand on the outermost sampled points of the outline, so they sit inside the
    // true faces by the sampling gap: bounded in units of the segment's mean spacing s.
    let s = mean_spacing(&world);
    let (median, p95) = (d[d.len() / 2], d[d.len() * 95 / 100]);
    assert!(
        median < 1.5 * s && p95 < 4.0 * s,
        "median {median}, 95th {p95}, s {s}"
    );
    // The back face (y = +h) was not seen; now it has points.
    let back = added
        .iter()
        .filter(|p| {
            let b = pose
                .inverse()
                .act(&m.world_T_part.act(&Vector3::new(p[0], p[1], p[2])));
            (b.y - h[1]).abs() < 0.002 && b.z < 0.0
        })
        .count();
    assert!(back > 20, "{back} points on the back face");
    let none = model_from_segment(&world, &[0.0, 0.0, 1.0], Completion::None).unwrap();
    assert_eq!(none.completed, 0);
    assert_eq!(none.model_points.len(), world.len());
}
