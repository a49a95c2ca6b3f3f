"""Does the tracker's covariance match its errors, and do contacts fix what the camera cannot
see? The default measurement (quadric) against the default before issue 24 (point, paper eq.
12) and plane, side by side on identical frames.

Usage: .venv/bin/python benches/bench_consistency.py [--part all|slab|nees|accuracy]
       [--seeds 40] [--slab-seeds 10] [--accuracy-seeds 6] [--frames 40]

Prints markdown tables (pasted into BENCHMARKS.md, section "Covariance consistency"):

* slab: the issue's case (``tests/support/degenerate.py``: a 30 x 30 x 5 cm slab sliding 2 mm a
  frame along x, the camera seeing a 12 cm window of its top face, 8 contacts a frame on its +x
  edge, 30 frames, 1 mm noise): the x error at the last frame without and with the contacts,
  their ratio, and the error over the reported x sigma without contacts;
* nees: the last frame's NEES over seeded sequences (mean, median, the chi-square 95 % band of
  the mean): the accuracy benchmark's shapes (one view, hidden points removed, 10 % outliers,
  500 points a frame, 8 frames, 1 mm noise in every coordinate) and the scenes whose view
  leaves directions unseen, random-walking there with the tracker's process noise (slab
  through its window, flat cylinder seen on its round side, half-seen sphere);
* accuracy: ``benches/bench_tracker.py --part accuracy`` for the artreg variants, in the
  default and hard scenarios.
"""

from __future__ import annotations

import argparse
import datetime
import os
import platform
import sys
from collections.abc import Callable
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np
from scipy.stats import chi2

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))
sys.path.insert(0, str(Path(__file__).resolve().parent))

import artreg
from artreg import Tracker, TrackerConfig, se3
from support import degenerate as dg
from support import reference_ukf as ref
from support import scenes

MEASUREMENTS = {
    "quadric (default)": "quadric",
    "point (the default before)": "point",
    "plane": "plane",
}


def _run(seq: dg.Sequence, cfg: TrackerConfig, touch: bool) -> list:
    trk = Tracker(seq.model, seq.poses[0], cfg)
    return [
        trk.update(seq.clouds[k], seq.contacts[k] if touch else None)
        for k in range(1, len(seq.poses))
    ]


def _cell(v: np.ndarray, fmt: str = ".2f") -> str:
    """``mean [min, max]``."""
    return f"{v.mean():{fmt}} [{v.min():{fmt}}, {v.max():{fmt}}]"


def slab(seeds: int) -> None:
    print(
        "\n### The slab of the issue: x error at frame 30 (mm), "
        f"mean [min, max] over {seeds} seeds\n"
    )
    print(
        "| measurement | without contacts | with contacts | ratio | error / reported sigma, "
        "without |"
    )
    print("|---|---:|---:|---:|---:|")
    for name, m in MEASUREMENTS.items():
        cfg = TrackerConfig(measurement=m)
        rows = []
        for seed in range(seeds):
            out = []
            for touch in (False, True):
                seq = dg.slab(seed, touch=touch)
                est = _run(seq, cfg, touch)[-1]
                err = abs(est.world_T_part[0, 3] - seq.poses[-1][0, 3])
                out.append((err, np.sqrt(est.covariance[0, 0])))
            rows.append((out[0][0], out[1][0], out[0][0] / out[1][0], out[0][0] / out[0][1]))
        a = np.array(rows)
        print(
            f"| {name} | {_cell(a[:, 0] * 1e3)} | {_cell(a[:, 1] * 1e3)} "
            f"| {_cell(a[:, 2], '.0f')} | {_cell(a[:, 3], '.1f')} |"
        )


def _benchmark_sequence(shape: str, seed: int, cfg: TrackerConfig, frames: int = 8):
    sc = scenes.make_scene(seed, shape, frames=frames)
    rng = np.random.default_rng(1000 + seed)
    T0 = sc.poses[0] @ ref.exp(rng.normal(0, [0.003] * 3 + [0.02] * 3))
    trk = Tracker(sc.model, T0, cfg)
    for k in range(1, frames):
        est = trk.update(sc.view(k, n=500, outliers=0.1, isotropic=True))
    return sc.poses[-1], est


def _walk_sequence(make: Callable) -> Callable:
    def run(_shape: str, seed: int, cfg: TrackerConfig):
        seq = make(seed, frames=8, walk=True)
        return seq.poses[-1], _run(seq, cfg, False)[-1]

    return run


def nees(seeds: int) -> None:
    cases = [
        ("box", _benchmark_sequence, list(range(6))),
        ("L-shaped prism", _benchmark_sequence, list(range(6))),
        ("cylinder, 5 directions (not its axis turn)", _benchmark_sequence, [0, 1, 2, 3, 4]),
        ("cylinder, all 6", _benchmark_sequence, list(range(6))),
        ("slab through a window (x, y, yaw unseen)", _walk_sequence(dg.slab), list(range(6))),
        (
            "flat cylinder, round side (turn, axial slide unseen)",
            _walk_sequence(dg.flat_cylinder),
            list(range(6)),
        ),
        ("sphere, half seen (turns unseen)", _walk_sequence(dg.sphere), list(range(6))),
    ]
    shape_of = {"box": "box", "L-shaped prism": "l_shape"}
    print(f"\n### NEES at the last frame, {seeds} seeded sequences each (mean / median)\n")
    print("| scene | dof | 95 % band of the mean | " + " | ".join(MEASUREMENTS) + " |")
    print("|---|---:|---:|" + "---:|" * len(MEASUREMENTS))
    for label, run, keep in cases:
        shape = shape_of.get(label, "cylinder")
        d = len(keep)
        lo, hi = chi2.ppf(0.025, d * seeds) / seeds, chi2.ppf(0.975, d * seeds) / seeds
        cells = []
        for m in MEASUREMENTS.values():
            cfg = TrackerConfig(measurement=m, search="kdtree")
            vals = []
            for seed in range(seeds):
                truth, est = run(shape, seed, cfg)
                e = se3.minus(truth, est.world_T_part)[keep]
                vals.append(e @ np.linalg.solve(est.covariance[np.ix_(keep, keep)], e))
            cells.append(f"{np.mean(vals):.2f} / {np.median(vals):.2f}")
        print(f"| {label} | {d} | {lo:.2f} - {hi:.2f} | " + " | ".join(cells) + " |")


def accuracy(seeds: int, frames: int) -> None:
    import bench_tracker

    for scenario in ("default", "hard"):
        bench_tracker.accuracy(seeds, frames, scenario, methods="artreg")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--part", choices=["all", "slab", "nees", "accuracy"], default="all")
    ap.add_argument("--seeds", type=int, default=40, help="sequences per NEES row")
    ap.add_argument("--slab-seeds", type=int, default=10)
    ap.add_argument("--accuracy-seeds", type=int, default=6)
    ap.add_argument("--frames", type=int, default=40, help="frames of the accuracy runs")
    args = ap.parse_args()
    load = os.getloadavg() if hasattr(os, "getloadavg") else (float("nan"),) * 3
    print(
        f"{datetime.datetime.now(datetime.UTC):%Y-%m-%d %H:%M} UTC, {platform.machine()}, "
        f"{os.cpu_count()} cores (load average {load[0]:.1f}), Python "
        f"{platform.python_version()}, NumPy {np.__version__}, artreg {artreg.__version__}"
    )
    print(f"command: {' '.join(sys.argv)}")
    if args.part in ("all", "slab"):
        slab(args.slab_seeds)
    if args.part in ("all", "nees"):
        nees(args.seeds)
    if args.part in ("all", "accuracy"):
        accuracy(args.accuracy_seeds, args.frames)


if __name__ == "__main__":
    main()
