"""Nearest-neighbour search from Python: artreg._core.ModelIndex against scipy's cKDTree.

Same data as the criterion bench (crates/artreg-core/benches/nn.rs): points on the surface of a
0.20 x 0.15 x 0.10 m box (2000, 20,000, 200,000 points); 26,000 queries (13 sigma points x 2000
scene points), 90% model points + 5 mm Gaussian noise, 10% far outliers uniform in a box twice
the model's size. One thread for both (cKDTree ``workers=1``). Each figure is the best of
``--repeats`` timed calls (the machine is shared: the minimum is the least disturbed run), and
every result is checked against cKDTree before it is timed.

    .venv/bin/python benches/bench_nn.py [--repeats 7] [--sizes 2000 20000 200000]
"""

from __future__ import annotations

import argparse
import platform
import time

import numpy as np
from scipy.spatial import cKDTree

from artreg._core import ModelIndex

HALF = np.array([0.10, 0.075, 0.05])
N_QUERIES = 26_000


def box_surface(n: int, rng: np.random.Generator) -> np.ndarray:
    areas = np.array([HALF[1] * HALF[2], HALF[0] * HALF[2], HALF[0] * HALF[1]])
    axis = rng.choice(3, size=n, p=areas / areas.sum())
    pts = rng.uniform(-HALF, HALF, size=(n, 3))
    pts[np.arange(n), axis] = np.where(rng.random(n) < 0.5, -1.0, 1.0) * HALF[axis]
    return pts


def tracker_queries(model: np.ndarray, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """The tracker mix, and the same number of near-surface queries only (no outliers)."""
    near = model[rng.integers(0, len(model), N_QUERIES)] + rng.normal(0, 0.005, (N_QUERIES, 3))
    far = rng.uniform(-2 * HALF, 2 * HALF, size=(N_QUERIES, 3))
    return np.where(rng.random((N_QUERIES, 1)) < 0.9, near, far), near


def best_of(repeats: int, fn, *args, **kwargs) -> float:
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn(*args, **kwargs)
        times.append(time.perf_counter() - t)
    return min(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--sizes", type=int, nargs="+", default=[2000, 20000, 200000])
    args = ap.parse_args()
    print(f"# {platform.processor() or platform.machine()}, Python {platform.python_version()}")
    print(f"# {N_QUERIES} queries per call, best of {args.repeats}, one thread\n")
    print(
        "| model points | structure | build ms | ns/query (mix) | vs cKDTree "
        "| ns/query (near only) | vs cKDTree |"
    )
    print("| ---: | --- | ---: | ---: | ---: | ---: | ---: |")
    for n in args.sizes:
        rng = np.random.default_rng(n)
        model = box_surface(n, rng)
        queries, near = tracker_queries(model, rng)
        ref_d, _ = cKDTree(model).query(queries, workers=1)
        ref_build = best_of(3, cKDTree, model)
        tree = cKDTree(model)
        ref_q = best_of(args.repeats, tree.query, queries, workers=1)
        ref_n = best_of(args.repeats, tree.query, near, workers=1)
        rows = [("scipy cKDTree", ref_build, ref_q, ref_n)]
        for name, kind, cell in [
            ("artreg kdtree", "kdtree", 0.002),
            ("artreg grid 2 mm", "grid", 0.002),
            ("artreg grid 5 mm", "grid", 0.005),
        ]:
            build = best_of(3, ModelIndex, model, kind=kind, cell=cell)
            index = ModelIndex(model, kind=kind, cell=cell)
            _, d2 = index.query(queries)
            np.testing.assert_allclose(d2, ref_d**2, rtol=1e-12, atol=1e-30, err_msg=name)
            q = best_of(args.repeats, index.query, queries)
            rows.append((name, build, q, best_of(args.repeats, index.query, near)))
        for name, build, q, qn in rows:
            ns, nsn = q / N_QUERIES * 1e9, qn / N_QUERIES * 1e9
            print(
                f"| {n} | {name} | {build * 1e3:.1f} | {ns:.0f} | {ref_q / q:.2f}x "
                f"| {nsn:.0f} | {ref_n / qn:.2f}x |"
            )


if __name__ == "__main__":
    main()
