"""Joint type selection and joint accuracy on simulated tracks (tests/support/joint_tracks.py).

Per kind (rigid, drawer, door), seeds FIRST..END-1: the share of tracks whose type is right,
with full poses and with positions only; the median and 95th-percentile axis error and pivot
error (revolute: distance between the estimated and the true axis lines); CPU per fit. Seeds
0-999 and 10000-10199 are the development range (the estimator was tuned on them); the test
suite asserts on seeds 20000-20199 (tests/test_interaction_joints_selection.py).

    .venv/bin/python benches/bench_joint_selection.py --seeds 0 200
    .venv/bin/python benches/bench_joint_selection.py --seeds 20000 20200 --frames 150 300
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from artreg.interaction.joints import axis_angle_error, estimate_joint, line_distance
from support.joint_tracks import KINDS, simulate


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", nargs=2, type=int, default=[0, 200], metavar=("FIRST", "END"))
    ap.add_argument("--frames", nargs=2, type=int, default=[150, 300], metavar=("FEWEST", "MOST"))
    ap.add_argument("--misses", action="store_true", help="print every track read wrong")
    args = ap.parse_args()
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


if __name__ == "__main__":
    main()
