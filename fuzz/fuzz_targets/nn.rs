//! Nearest-neighbour search fed arbitrary clouds and queries (duplicates, NaN, inf, 1e308):
//! building may refuse (errors are fine), nothing may panic, and every answer for a finite
//! query must equal a brute-force scan: the same lowest index on ties, the same squared
//! distance; the gated query must agree with it.
#![no_main]

use artreg_core::nn::{ModelIndex, Nearest, SearchKind};
use artreg_fuzz::{coarse_cell, extent, Bytes};
use libfuzzer_sys::fuzz_target;

fn dist_sq(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    (0..3).map(|k| (a[k] - b[k]) * (a[k] - b[k])).sum()
}

/// Lowest index among the exactly nearest points.
fn brute(points: &[[f64; 3]], q: &[f64; 3]) -> (usize, f64) {
    let mut best = (0, dist_sq(&points[0], q));
    for (i, p) in points.iter().enumerate().skip(1) {
        let d = dist_sq(p, q);
        if d < best.1 {
            best = (i, d);
        }
    }
    best
}

fuzz_target!(|data: &[u8]| {
    let mut b = Bytes::new(data);
    let raw = b.u8() & 1 == 1;
    let scale = if raw { 1.0 } else { 0.05 };
    let points = b.points(48, raw, scale);
    let size = extent(&points);
    // Most inputs search a kd-tree alone; one in four a coarse grid with its kd-tree fallback
    // (an instrumented grid build costs ~10 ms, a kd-tree input ~0.1 ms).
    let kind = match b.u8() % 8 {
        0..=5 => SearchKind::KdTree,
        6 => SearchKind::Grid {
            cell: coarse_cell(b.positive(false, 1e-4, 0.05), size),
        },
        _ => SearchKind::Grid {
            cell: coarse_cell(if raw { b.raw() } else { 0.004 }, size),
        },
    };
    let Ok(index) = ModelIndex::build(&points, &kind) else {
        return;
    };
    let _ = index.mean_spacing();
    let mut queries = b.points(24, raw, 1.5 * scale);
    // Queries on the model points themselves: exact ties with duplicates.
    queries.extend(points.iter().take(8).copied());
    let mut out = vec![Nearest::default(); queries.len()];
    index.nearest_many(&queries, &mut out);
    let gate = b.positive(raw, 0.0, 0.02);
    for (q, got) in queries.iter().zip(&out) {
        let within = index.nearest_within(q, gate * gate);
        if !q.iter().all(|x| x.is_finite()) {
            continue;
        }
        let (i, d) = brute(&points, q);
        if !d.is_finite() {
            continue; // distances overflowed: every point is "infinitely" far, no order to check
        }
        assert_eq!(
            got.dist_sq, d,
            "distance: query {q:?}, got {got:?}, brute ({i}, {d})"
        );
        assert_eq!(
            got.index, i,
            "index: query {q:?}, got {got:?}, brute ({i}, {d})"
        );
        if gate.is_finite() && gate >= 0.0 {
            match within {
                Some(w) => assert!(w.dist_sq <= gate * gate && w.index == i && w.dist_sq == d),
                None => assert!(
                    d > gate * gate,
                    "gated query missed ({i}, {d}) within {gate}"
                ),
            }
        }
    }
});
