"""Joint type selection and joint accuracy on simulated tracks (tests/support/joint_tracks.py).

Per kind (rigid, drawer, door), seeds FIRST..END-1: the share of tracks whose type is right,
with full poses and with positions only; the median and 95th-percentile axis error and pivot
error (revolute: distance between the estimated and the true axis lines); CPU per fit. Seeds
0-999, 10000-10199 and 20000-20199 are the development range (the estimator was tuned on them
or looked at while it changed); the report range, on which the test suite asserts, is
40000-40199 (tests/test_interaction_joints_selection.py).

    .venv/bin/python benches/bench_joint_selection.py --seeds 0 400
    .venv/bin/python benches/bench_joint_selection.py --seeds 40000 40200 --frames 150 300

``--detectability`` fits nothing: per door, what its positions hold against a straight line,
from the simulated truth. ``delta`` is the true path's distance from its own best straight line
in position-noise sigmas (``sqrt(sum_k d_k^2) / sigma``, the noncentrality of the curvature):
the Neyman-Pearson bound on finding the door with positions alone by any test that misreads at
most 1 % of straight paths is ``Phi(delta - z_0.99)``; a BIC with a door's two extra parameters
misses it with the probability that a noncentral chi-square (2 degrees, ``delta^2``) stays
under ``2 log K`` (Gaussian noise, the best fits found; straight paths then read curved with
chi-square(2) above ``2 log K``: 0.3-0.7 % at 150-300 frames). Printed: those sums over the
doors, and for the lowest-delta doors the evidence this track's positions hold (``2 dLL``: the
best straight line's squared residuals less the best arc's, least squares from the true arc,
over sigma^2, frames within 5 sigma of the truth) beside ``estimate_joint``'s (the difference
of its two BICs plus ``2 log K``).

    .venv/bin/python benches/bench_joint_selection.py --seeds 20000 20200 --detectability
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from artreg.interaction.joints import axis_angle_error, estimate_joint, line_distance
from support.joint_tracks import KINDS, simulate


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", nargs=2, type=int, default=[0, 200], metavar=("FIRST", "END"))
    ap.add_argument("--frames", nargs=2, type=int, default=[150, 300], metavar=("FEWEST", "MOST"))
    ap.add_argument("--misses", action="store_true", help="print every track read wrong")
    ap.add_argument(
        "--detectability",
        action="store_true",
        help="what the doors' positions hold against a straight line (module doc); no fits",
    )
    args = ap.parse_args()
    if args.detectability:
        detectability(range(*args.seeds), tuple(args.frames))
        return
    print(
        "| kind | mode | tracks | type right | axis error median / p95 "
        "| pivot error median / p95 | CPU per fit |"
    )
    print("|---|---|---:|---:|---:|---:|---:|")
    for kind in KINDS:
        tracks = [simulate(kind, s, tuple(args.frames)) for s in range(*args.seeds)]
        for mode in ("poses", "positions"):
            right, axis_err, pivot_err, cpu = 0, [], [], 0.0
            for seed, tr in zip(range(*args.seeds), tracks, strict=True):
                data = tr.poses if mode == "poses" else tr.poses[:, :3, 3]
                t0 = time.process_time()
                est = estimate_joint(data)
                cpu += time.process_time() - t0
                ok = est.type == tr.kind
                right += ok
                if not ok and args.misses:
                    probs = {k: round(v, 3) for k, v in est.probabilities.items()}
                    print(
                        f"  miss {kind} {mode} seed {seed}: {est.type} {probs} "
                        f"travel {tr.travel:.3f} frames {len(tr.poses)}"
                    )
                if ok and kind != "rigid":
                    axis_err.append(np.degrees(axis_angle_error(est.axis, tr.axis)))
                if ok and kind == "revolute":
                    pivot_err.append(line_distance(est.pivot, est.axis, tr.pivot, tr.axis))
            n = len(tracks)

            def stats(v: list[float], scale: float, unit: str) -> str:
                if not v:
                    return "-"
                return f"{np.median(v) * scale:.2f} / {np.percentile(v, 95) * scale:.2f} {unit}"

            print(
                f"| {kind} | {mode} | {n} | {right}/{n} ({100 * right / n:.1f} %) | "
                f"{stats(axis_err, 1, 'deg')} | {stats(pivot_err, 1e3, 'mm')} | "
                f"{1e3 * cpu / n:.0f} ms |",
                flush=True,
            )


def detectability(seeds: range, frames: tuple[int, int], alpha: float = 0.01) -> None:
    """Print the doors' curvature evidence and its bounds (module doc)."""
    from scipy.stats import ncx2, norm

    rows = []
    for seed in seeds:
        tr = simulate("revolute", seed, frames)
        clean = tr.clean[:, :3, 3]
        sigma = float(np.median(np.abs(tr.poses[:, :3, 3] - clean)) / 0.6745)
        centred = clean - clean.mean(axis=0)
        off_line = np.linalg.eigvalsh(centred.T @ centred)[:2].sum()  # about the best line
        delta = float(np.sqrt(off_line) / sigma)
        k = len(clean)
        bic_miss = float(ncx2.cdf(2 * np.log(k), 2, delta**2))
        rows.append((delta, seed, np.degrees(tr.travel), sigma, k, bic_miss))
    rows.sort()
    found = sum(norm.cdf(r[0] - norm.ppf(1 - alpha)) for r in rows)
    missed = sum(r[5] for r in rows)
    print(
        f"doors {len(rows)}: Neyman-Pearson bound at {alpha:.0%} straight paths misread: "
        f"{found:.1f} found; a BIC's expected misses (Gaussian, best fits): {missed:.2f}"
    )
    for delta, seed, turn, sigma, k, miss in rows[:6]:
        tr = simulate("revolute", seed, frames)
        est = estimate_joint(tr.poses[:, :3, 3])
        fitted = est.scores["prismatic"].bic - est.scores["revolute"].bic + 2 * np.log(k)
        print(
            f"  seed {seed}: turned {turn:.1f} deg, sigma {1e3 * sigma:.1f} mm, {k} frames: "
            f"delta {delta:.2f}, P(BIC misses) {miss:.3f}; 2 dLL held {_arc_evidence(tr):.1f}, "
            f"fitted {fitted:.1f}, BIC needs {2 * np.log(k):.1f} (chose {est.type})"
        )


def _arc_evidence(tr: Any) -> float:
    """``2 dLL`` of the best arc over the best straight line for `tr`'s positions (module
    doc), from the true arc."""
    from scipy.optimize import least_squares

    clean, t = tr.clean[:, :3, 3], tr.poses[:, :3, 3]
    sigma = float(np.median(np.abs(t - clean)) / 0.6745)
    p = t[np.linalg.norm(t - clean, axis=1) < 5 * sigma]
    centred = p - p.mean(axis=0)
    line = np.linalg.eigvalsh(centred.T @ centred)[:2].sum()

    def off_circle(x: np.ndarray) -> np.ndarray:
        centre, (th, ph, r) = x[:3], x[3:]
        a = np.array([np.sin(th) * np.cos(ph), np.sin(th) * np.sin(ph), np.cos(th)])
        d = p - centre
        h = d @ a
        return np.r_[h, np.linalg.norm(d - h[:, None] * a, axis=1) - r]

    a = tr.axis
    x0 = np.r_[
        tr.pivot + ((clean[0] - tr.pivot) @ a) * a,
        np.arccos(np.clip(a[2], -1.0, 1.0)),
        np.arctan2(a[1], a[0]),
        np.linalg.norm(np.cross(clean[0] - tr.pivot, a)),
    ]
    arc = float((least_squares(off_circle, x0).fun ** 2).sum())
    return float((line - arc) / sigma**2)


if __name__ == "__main__":
    main()
