//! Bad input to `ModelIndex::build` is an error naming the argument, never a panic.

use artreg_core::nn::{ModelIndex, SearchKind};
use artreg_core::Error;

fn arg_of(e: Error) -> &'static str {
    match e {
        Error::Empty { arg } | Error::NonFinite { arg } | Error::Invalid { arg, .. } => arg,
        other => panic!("unexpected error {other:?}"),
    }
}

#[test]
fn empty_points_are_rejected() {
    for kind in [SearchKind::KdTree, SearchKind::Grid { cell: 0.002 }] {
        let e = ModelIndex::build(&[], &kind).unwrap_err();
        assert_eq!(e, Error::Empty { arg: "points" });
        assert!(e.to_string().contains("points"));
    }
}

#[test]
fn non_finite_points_are_rejected() {
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        let pts = [[0.0, 0.0, 0.0], [1.0, bad, 0.0]];
        for kind in [SearchKind::KdTree, SearchKind::Grid { cell: 0.1 }] {
            assert_eq!(
                ModelIndex::build(&pts, &kind).unwrap_err(),
                Error::NonFinite { arg: "points" }
            );
        }
    }
}

#[test]
fn bad_cells_are_rejected() {
    let pts = [[0.0, 0.0, 0.0], [0.1, 0.2, 0.3]];
    for cell in [0.0, -0.002, f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        let e = ModelIndex::build(&pts, &SearchKind::Grid { cell }).unwrap_err();
        assert_eq!(arg_of(e.clone()), "cell", "{cell}: {e}");
        assert!(e.to_string().contains("> 0"), "{e}");
    }
}

#[test]
fn grid_over_the_memory_cap_is_rejected() {
    // 0.3 m at 1e-5 m cells is ~3e13 cells; also a huge-coordinate model with a normal cell.
    let cases: [(&[[f64; 3]], f64); 3] = [
        (&[[0.0, 0.0, 0.0], [0.1, 0.2, 0.3]], 1e-5),
        (&[[-1e300, 0.0, 0.0], [1e300, 0.0, 0.0]], 0.002),
        (&[[0.0; 3], [0.1; 3]], 1e-300),
    ];
    for (pts, cell) in cases {
        let e = ModelIndex::build(pts, &SearchKind::Grid { cell }).unwrap_err();
        assert!(e.to_string().contains("memory cap"), "{e}");
        assert_eq!(arg_of(e), "cell");
        // The kd-tree has no such limit.
        assert!(ModelIndex::build(pts, &SearchKind::KdTree).is_ok());
    }
}

#[test]
fn huge_cells_and_huge_coordinates_work() {
    let pts = [[-1e150, 3.0, 0.0], [1e150, -2.0, 1.0], [0.0, 0.0, 0.0]];
    for kind in [
        SearchKind::KdTree,
        SearchKind::Grid { cell: 1e149 },
        SearchKind::Grid { cell: 1e300 },
    ] {
        let index = ModelIndex::build(&pts, &kind).unwrap();
        assert_eq!(index.nearest(&[1.0, 1.0, 1.0]).index, 2, "{kind:?}");
        assert_eq!(index.nearest(&[9e149, 0.0, 0.0]).index, 1, "{kind:?}");
    }
}
