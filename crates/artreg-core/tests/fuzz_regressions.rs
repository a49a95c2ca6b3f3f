//! Inputs the fuzz targets (`fuzz/`, see fuzz/README.md) found to crash or exhaust memory,
//! kept as tests: each must now be refused with an error naming the argument.

use artreg_core::tracker::model::{complete_by_extrusion, model_from_segment, Completion};
use artreg_core::Error;

/// A flat 2 x 2 cm square of 5 x 5 points at 5 mm spacing, 1 cm above z = 0.
fn square() -> Vec<[f64; 3]> {
    let mut pts = Vec::new();
    for i in 0..5 {
        for j in 0..5 {
            pts.push([0.005 * f64::from(i), 0.005 * f64::from(j), 0.01]);
        }
    }
    pts
}

fn arg_of(e: &Error) -> &'static str {
    match e {
        Error::Invalid { arg, .. } | Error::NonFinite { arg } | Error::Empty { arg } => arg,
        Error::ZeroNorm { arg, .. } | Error::NotRotation { arg, .. } => arg,
        Error::NotHomogeneous { arg, .. } => arg,
    }
}

#[test]
fn a_support_plane_far_below_the_segment_is_refused_not_extruded_forever() {
    // fuzz/tracker found this as a 3 GiB allocation: one point per 5 mm down to -1e6 m.
    // (25 points: the cap is the floor of 4096 extra points.)
    for support in [-1e6, -1e300] {
        let e = model_from_segment(
            &square(),
            &[0.0, 0.0, 1.0],
            Completion::Extrude {
                support: Some(support),
            },
        )
        .expect_err("refused");
        assert_eq!(arg_of(&e), "support", "{e}");
        assert!(e.to_string().contains("more than 4096 points"), "{e}");
    }
    // A plane 1 cm down (two spacings) still completes: one point per outline column.
    let m = model_from_segment(
        &square(),
        &[0.0, 0.0, 1.0],
        Completion::Extrude { support: Some(0.0) },
    )
    .expect("completes");
    assert!(
        m.completed > 0 && m.completed <= square().len(),
        "{}",
        m.completed
    );
}

#[test]
fn a_segment_spread_too_wide_for_the_outline_grid_is_refused() {
    // Two tight clusters 1000 km apart: the outline grid (cells of 3x the 1 mm spacing) would
    // need ~1e17 cells.
    let mut pts = Vec::new();
    for k in 0..4 {
        let x = 0.001 * f64::from(k);
        pts.push([x, 0.0, 0.0]);
        pts.push([x + 1e6, 1e6, 0.0]);
    }
    let e = complete_by_extrusion(&pts, &[0.0, 0.0, 1.0], -0.01).expect_err("refused");
    assert_eq!(arg_of(&e), "points", "{e}");
}

#[test]
fn coordinates_near_f64_max_are_refused_without_panicking() {
    let pts: Vec<[f64; 3]> = (0..6)
        .map(|k| [1e308 * (1.0 - 0.1 * f64::from(k)), -1e308, 1e308])
        .collect();
    for completion in [Completion::None, Completion::Extrude { support: None }] {
        let e = model_from_segment(&pts, &[0.0, 0.0, 1.0], completion).expect_err("refused");
        assert_eq!(arg_of(&e), "points", "{e}");
    }
}

#[test]
fn quaternions_of_any_finite_size_give_the_same_rotation() {
    // |q|^2 overflowed for entries ~1e200 and made every such quaternion the identity.
    use artreg_core::SO3;
    let unit = SO3::from_quaternion([0.5, 0.5, 0.5, 0.5], "q").expect("unit");
    for s in [1e-6, 1.0, 1e200, 1e300, 1.7e308] {
        let r = SO3::from_quaternion([s, s, s, s], "q").expect("finite, non-zero");
        assert!(
            (r.matrix() - unit.matrix()).amax() < 1e-15,
            "scale {s}: {}",
            r.matrix()
        );
    }
    let tiny = SO3::from_quaternion([1e-13, 0.0, 0.0, 0.0], "q").expect_err("near zero");
    assert_eq!(arg_of(&tiny), "q");
}

#[test]
fn duplicated_points_cannot_inflate_the_completion() {
    // fuzz/tracker: a segment of near-duplicates has a tiny mean spacing, so a plane 10 cm
    // down meant ~10^4 points per outline column (a 2^18-point model, 7 s per update).
    let mut pts = square();
    for p in square() {
        pts.push([p[0] + 1e-7, p[1], p[2]]);
    }
    let e = model_from_segment(
        &pts,
        &[0.0, 0.0, 1.0],
        Completion::Extrude {
            support: Some(-0.1),
        },
    )
    .expect_err("refused");
    // Refused by the column cap or, as here, by the outline grid the tiny spacing needs.
    assert!(["support", "points"].contains(&arg_of(&e)), "{e}");
}
