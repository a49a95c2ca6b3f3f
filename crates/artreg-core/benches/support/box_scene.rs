//! The benches' box scene: a 12 x 8 x 5 cm box, model points uniform (low-discrepancy) on its
//! surface, a scene of the three faces a camera sees with ~1 mm deterministic noise. Included
//! by path from `tracker.rs` and `tracker_cpu.rs`.
#![allow(dead_code)]

use artreg_core::SE3;

const HALF: [f64; 3] = [0.06, 0.04, 0.025];

/// Deterministic low-discrepancy points on the box surface (area-weighted faces).
pub fn surface(n: usize, phase: f64, visible_only: bool) -> Vec<[f64; 3]> {
    let faces: Vec<(usize, f64)> = if visible_only {
        vec![(0, 1.0), (1, -1.0), (2, 1.0)]
    } else {
        (0..3).flat_map(|a| [(a, 1.0), (a, -1.0)]).collect()
    };
    let area = |a: usize| 4.0 * HALF[(a + 1) % 3] * HALF[(a + 2) % 3];
    let total: f64 = faces.iter().map(|f| area(f.0)).sum();
    let mut out = Vec::with_capacity(n);
    let mut i = 0usize;
    while out.len() < n {
        let t = (i as f64 + phase) * 0.618_033_988_749_895;
        let u = t.fract() * total;
        let mut acc = 0.0;
        let mut face = faces[0];
        for f in &faces {
            acc += area(f.0);
            if u <= acc {
                face = *f;
                break;
            }
        }
        let (a, b, c) = (face.0, (face.0 + 1) % 3, (face.0 + 2) % 3);
        let mut p = [0.0; 3];
        p[a] = face.1 * HALF[a];
        p[b] = HALF[b] * (2.0 * ((i as f64 + phase) * 0.754_877_666).fract() - 1.0);
        p[c] = HALF[c] * (2.0 * ((i as f64 + phase) * 0.569_840_291).fract() - 1.0);
        out.push(p);
        i += 1;
    }
    out
}

pub fn scene(q: usize, pose: &SE3) -> Vec<[f64; 3]> {
    let local = surface(q, 0.37, true);
    let mut out = vec![[0.0; 3]; q];
    pose.act_many(&local, &mut out);
    // ~1 mm deterministic noise.
    for (i, p) in out.iter_mut().enumerate() {
        p[i % 3] += 0.001 * ((i as f64 * 0.4142).fract() * 2.0 - 1.0);
    }
    out
}
