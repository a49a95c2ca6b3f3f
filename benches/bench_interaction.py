"""Interactive perception in simulation: joint type accuracy, actions, axis and pivot errors.

Runs ``artreg explore`` trials (seeds ``--seed`` .. ``--seed + --trials - 1``) for every joint
class with one observer and prints the BENCHMARKS.md table; per-class ``results.json`` and
PNGs go into ``--out/<joint>``.

    .venv/bin/python benches/bench_interaction.py --trials 20 --observer groundtruth
    .venv/bin/python benches/bench_interaction.py --trials 20 --observer tracker
"""

from __future__ import annotations

import argparse
from pathlib import Path

from artreg.interaction.explore import run_trials

JOINTS = ("rigid", "revolute", "revolute-top", "prismatic")


def _fmt(stats: dict | None, scale: float, unit: str) -> str:
    if not stats:
        return "-"
    return f"{stats['mean'] * scale:.2f} / {stats['max'] * scale:.2f} {unit}"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=20)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--observer", choices=("tracker", "groundtruth"), default="tracker")
    ap.add_argument("--out", type=Path, default=Path("bench-out/interaction"))
    args = ap.parse_args()
    rows = []
    for joint in JOINTS:
        s = run_trials(joint, args.trials, args.seed, args.out / joint, args.observer, echo=print)
        rows.append((joint, s))
    print(
        "| joint | trials | type right | final | mean actions | axis error mean / max |"
        " pivot error mean / max |"
    )
    print("|---|---:|---:|---:|---:|---:|---:|")
    for joint, s in rows:
        print(
            f"| {joint} | {s['trials']} | {s['accuracy']:.0%} | {s['final']} | "
            f"{s['mean_actions']:.2f} | {_fmt(s['axis_error_deg'], 1.0, 'deg')} | "
            f"{_fmt(s['pivot_error_m'], 1000.0, 'mm')} |"
        )


if __name__ == "__main__":
    main()
