//! criterion benches for the SE(3) primitives; sizes 1, 1e3, 1e6 with `Throughput::Elements`.

use artreg_core::lie::LieGroup;
use artreg_core::SE3;
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use nalgebra::Vector6;
use std::hint::black_box;

const SIZES: [usize; 3] = [1, 1_000, 1_000_000];

/// Deterministic tangent vectors with angles spread over (0, pi).
fn tangents(n: usize) -> Vec<Vector6<f64>> {
    (0..n)
        .map(|i| {
            let t = i as f64 * 0.618_033_988_749_895;
            let a = t.fract();
            Vector6::new(
                a - 0.5,
                (3.0 * a).fract() - 0.5,
                0.3,
                2.9 * a * (t * 1.3).cos(),
                2.9 * a * (t * 1.3).sin() * 0.5,
                0.2,
            )
        })
        .collect()
}

fn bench_se3(c: &mut Criterion) {
    let mut g = c.benchmark_group("se3");
    for &n in &SIZES {
        let xis = tangents(n);
        let xs: Vec<SE3> = xis.iter().map(SE3::exp).collect();
        let ys: Vec<SE3> = xs.iter().rev().copied().collect();
        let pts: Vec<[f64; 3]> = xis.iter().map(|x| [x[0], x[1], x[2]]).collect();
        let mut out = vec![[0.0; 3]; n];
        g.throughput(Throughput::Elements(n as u64));
        g.bench_with_input(BenchmarkId::new("exp", n), &xis, |b, xis| {
            b.iter(|| {
                xis.iter()
                    .map(|xi| SE3::exp(black_box(xi)))
                    .fold(0.0, |s, x| s + x.translation().x)
            })
        });
        g.bench_with_input(BenchmarkId::new("log", n), &xs, |b, xs| {
            b.iter(|| {
                xs.iter()
                    .map(|x| black_box(x).log())
                    .fold(0.0, |s, v| s + v[0])
            })
        });
        g.bench_with_input(BenchmarkId::new("compose", n), &xs, |b, xs| {
            b.iter(|| {
                xs.iter()
                    .zip(&ys)
                    .map(|(x, y)| black_box(x).compose(y))
                    .fold(0.0, |s, x| s + x.translation().x)
            })
        });
        g.bench_with_input(BenchmarkId::new("transform_points", n), &pts, |b, pts| {
            b.iter(|| {
                xs[0].act_many(black_box(pts), &mut out);
                out[n - 1][0]
            })
        });
    }
    g.finish();
}

criterion_group!(benches, bench_se3);
criterion_main!(benches);
