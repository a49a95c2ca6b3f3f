"""artreg.se3 against the same operations written with NumPy/SciPy, side by side in one run.

Usage: .venv/bin/python benches/bench_se3.py [--sizes 1 1000 1000000] [--repeat 7]

Prints a markdown table (median wall time per call, and the NumPy/artreg ratio). The NumPy
peer is vectorised over the batch: scipy's Rotation for the rotation part and closed-form
Jacobians in NumPy for the translation part, the way a careful NumPy user would write it.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import time
from collections.abc import Callable

import numpy as np
from scipy.spatial.transform import Rotation

from artreg import se3


def hat(w: np.ndarray) -> np.ndarray:
    z = np.zeros(len(w))
    return np.stack(
        [
            np.stack([z, -w[:, 2], w[:, 1]], -1),
            np.stack([w[:, 2], z, -w[:, 0]], -1),
            np.stack([-w[:, 1], w[:, 0], z], -1),
        ],
        1,
    )


def np_exp(xi: np.ndarray) -> np.ndarray:
    v, w = xi[:, :3], xi[:, 3:]
    t = np.linalg.norm(w, axis=1)
    small = t < 1e-6
    ts = np.where(small, 1.0, t)
    b = np.where(small, 0.5, (1 - np.cos(ts)) / ts**2)
    c = np.where(small, 1 / 6, (ts - np.sin(ts)) / ts**3)
    W = hat(w)
    V = np.eye(3) + b[:, None, None] * W + c[:, None, None] * (W @ W)
    T = np.zeros((len(xi), 4, 4))
    T[:, :3, :3] = Rotation.from_rotvec(w).as_matrix()
    T[:, :3, 3] = np.einsum("nij,nj->ni", V, v)
    T[:, 3, 3] = 1
    return T


def np_log(T: np.ndarray) -> np.ndarray:
    w = Rotation.from_matrix(T[:, :3, :3]).as_rotvec()
    t = np.linalg.norm(w, axis=1)
    small = t < 1e-6
    ts = np.where(small, 1.0, t)
    d = np.where(small, 1 / 12, 1 / ts**2 - 1 / (2 * ts * np.tan(ts / 2)))
    W = hat(w)
    Vinv = np.eye(3) - 0.5 * W + d[:, None, None] * (W @ W)
    return np.hstack([np.einsum("nij,nj->ni", Vinv, T[:, :3, 3]), w])


def make_cases(xi: np.ndarray, T: np.ndarray, T2: np.ndarray, pts: np.ndarray) -> dict:
    """(artreg, NumPy) callables for each operation on the same inputs."""
    return {
        "exp": (lambda: se3.exp(xi), lambda: np_exp(xi)),
        "log": (lambda: se3.log(T), lambda: np_log(T)),
        "compose": (lambda: se3.compose(T, T2), lambda: T @ T2),
        "transform_points": (
            lambda: se3.transform_points(T[0], pts),
            lambda: pts @ T[0, :3, :3].T + T[0, :3, 3],
        ),
    }


def median_time(f: Callable[[], object], repeat: int) -> float:
    f()
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        f()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--sizes", type=int, nargs="+", default=[1, 1000, 1_000_000])
    ap.add_argument("--repeat", type=int, default=7)
    args = ap.parse_args()
    rng = np.random.default_rng(0)
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores (shared); artreg single-threaded")
    print("| op | N | artreg | NumPy/SciPy | NumPy / artreg |")
    print("|---|---:|---:|---:|---:|")
    for n in args.sizes:
        xi = np.hstack([rng.uniform(-1, 1, (n, 3)), rng.uniform(-1.7, 1.7, (n, 3))])
        T = se3.exp(xi)
        T2 = T[::-1].copy()
        pts = rng.normal(size=(n, 3))
        assert np.allclose(np_exp(xi), T) and np.allclose(np_log(T), se3.log(T))
        cases = make_cases(xi, T, T2, pts)
        for name, (ours, peer) in cases.items():
            a = median_time(ours, args.repeat)
            b = median_time(peer, args.repeat)
            print(f"| {name} | {n} | {a * 1e6:.1f} us | {b * 1e6:.1f} us | {b / a:.2f} |")


if __name__ == "__main__":
    main()
