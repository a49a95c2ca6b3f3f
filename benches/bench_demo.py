"""The whole pipeline's figure: ``artreg demo`` (goal capture, exploration, control) over seeds.

Each run is the demo exactly as a user runs it (default configuration, the joint type from
exploration, no simulator truth in the loop); only the scoring reads the simulator. Per joint
it reports how often the exploration's joint type was right and how often every part ended
within the success tolerance of its goal, with 95 % Wilson intervals.

    python benches/bench_demo.py --split development --seeds 6      # while changing code
    python benches/bench_demo.py --split report                     # the published figure

``--split report`` runs the demo's report seeds (``artreg.splits.REPORT_SEEDS["demo"]``,
never looked at while tuning); ``development`` runs seeds from 0. Results (one record per
run, with versions and the machine) go to ``--out``/demo.json; ``--table`` prints a saved
file's table again.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import math
import multiprocessing as mp
import os
import platform
import sys
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path
from typing import Any

JOINTS = ("revolute", "revolute-top", "prismatic", "rigid")


def _one(job: tuple[str, int, str]) -> dict[str, Any]:
    joint, seed, out = job
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    from artreg.trials.demo import run_demo

    clock = time.process_time()
    log = io.StringIO()
    with contextlib.redirect_stdout(log):
        try:
            res = run_demo(joint, seed, Path(out))
        except Exception as exc:  # a crash is a failed run with its reason, not a lost batch
            res = {"error": f"{type(exc).__name__}: {exc}", "joint_right": False}
    control = res.get("control", {})
    return {
        "joint": joint,
        "seed": seed,
        "joint_right": bool(res.get("joint_right")),
        "goal_reached": bool(control.get("success")),
        "inferred_joint": res.get("explore", {}).get("inferred_joint"),
        "stop_reason": res.get("stop_reason") or control.get("stop_reason"),
        "xy_error_m": control.get("xy_error_m"),
        "error": res.get("error"),
        "cpu_seconds": time.process_time() - clock,
    }


def wilson(k: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """95 % Wilson score interval of a rate k / n."""
    if n == 0:
        return (0.0, 1.0)
    p = k / n
    d = 1 + z * z / n
    c = (p + z * z / (2 * n)) / d
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / d
    return (max(0.0, c - h), min(1.0, c + h))


def table(records: list[dict[str, Any]]) -> str:
    lines = [
        "| joint | runs | joint right | goal reached |",
        "|---|---|---|---|",
    ]
    for joint in JOINTS:
        rows = [r for r in records if r["joint"] == joint]
        if not rows:
            continue
        cells = []
        for key in ("joint_right", "goal_reached"):
            k = sum(r[key] for r in rows)
            lo, hi = wilson(k, len(rows))
            cells.append(f"{k}/{len(rows)} ({100 * k / len(rows):.0f} %, {lo:.2f}-{hi:.2f})")
        lines.append(f"| {joint} | {len(rows)} | {cells[0]} | {cells[1]} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--split", choices=("development", "report"), default="development")
    parser.add_argument("--seeds", type=int, default=20, help="runs per joint")
    parser.add_argument("--joints", default=",".join(JOINTS), help="comma-separated")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--out", type=Path, default=Path("artreg-out/bench/demo"))
    parser.add_argument("--table", type=Path, help="print the table of a saved demo.json")
    args = parser.parse_args(argv)
    if args.table is not None:
        print(table(json.loads(args.table.read_text())["records"]))
        return 0
    from artreg import __version__
    from artreg.splits import REPORT_SEEDS

    first = REPORT_SEEDS["demo"].start if args.split == "report" else 0
    seeds = range(first, first + args.seeds)
    if args.split == "report" and seeds.stop > REPORT_SEEDS["demo"].stop:
        parser.error(f"the report split has {len(REPORT_SEEDS['demo'])} seeds")
    joints = [j for j in args.joints.split(",") if j]
    jobs = [(j, s, str(args.out / f"{j}-{s}")) for j in joints for s in seeds]
    records = []
    start = time.time()
    ctx = mp.get_context("spawn")
    with ProcessPoolExecutor(args.workers, mp_context=ctx) as pool:
        futures = [pool.submit(_one, job) for job in jobs]
        for n, fut in enumerate(as_completed(futures), 1):
            r = fut.result()
            records.append(r)
            eta = (time.time() - start) / n * (len(jobs) - n)
            print(
                f"[{n}/{len(jobs)}, ETA {eta / 60:.0f} min] {r['joint']} {r['seed']}: joint "
                f"{'right' if r['joint_right'] else 'WRONG'}, goal "
                f"{'reached' if r['goal_reached'] else 'missed'} ({r['stop_reason']})",
                file=sys.stderr,
            )
    records.sort(key=lambda r: (JOINTS.index(r["joint"]), r["seed"]))
    import numpy
    import pybullet

    doc = {
        "split": args.split,
        "seeds": [seeds.start, seeds.stop - 1],
        "artreg": __version__,
        "numpy": numpy.__version__,
        "pybullet": getattr(pybullet, "__version__", "3.x"),
        "machine": f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores",
        "workers": args.workers,
        "wall_seconds": time.time() - start,
        "records": records,
    }
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "demo.json").write_text(json.dumps(doc, indent=1, default=float))
    print(table(records))
    return 0


if __name__ == "__main__":
    sys.exit(main())
