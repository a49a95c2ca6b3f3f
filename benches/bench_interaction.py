"""Interactive perception in simulation: joint type accuracy, actions, axis and pivot errors.

Runs ``artreg explore`` trials (seeds ``--seed`` .. ``--seed + --trials - 1``) for every joint
class with one observer and prints the BENCHMARKS.md table. The classes are interleaved by
seed (seed s of every class, then seed s + 1), so a run cut short still has as many trials
of each class; per-class ``results.json`` (rewritten after every trial, with each trial's CPU
seconds) and PNGs go into ``--out/<joint>``.

    .venv/bin/python benches/bench_interaction.py --trials 20 --observer tracker
    .venv/bin/python benches/bench_interaction.py --trials 20 --observer groundtruth
    .venv/bin/python benches/bench_interaction.py --out DIR --report   # table from DIR
    .venv/bin/python benches/bench_interaction.py --report --out DIR1 DIR2  # runs pooled
    .venv/bin/python benches/bench_interaction.py --joints revolute-top --trials 1 --seed 4
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from pathlib import Path

from artreg.trials.explore import plot_trial, run_trial, summarise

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
    ap.add_argument(
        "--out",
        type=Path,
        nargs="+",
        default=[Path("artreg-out/bench/interaction")],
        help="where to write (one directory); with --report, the runs to pool (one or more)",
    )
    ap.add_argument(
        "--joints",
        nargs="+",
        choices=JOINTS,
        default=list(JOINTS),
        help="the classes to run or report (default: all four)",
    )
    ap.add_argument(
        "--report",
        action="store_true",
        help="run nothing: print the table from the results.json files already in --out",
    )
    args = ap.parse_args()
    joints = [j for j in JOINTS if j in args.joints]
    rows: dict[str, list[dict]] = {j: [] for j in joints}
    if args.report:
        for joint in joints:
            for out in args.out:
                rows[joint] += json.loads((out / joint / "results.json").read_text())["trials"]
        _table(rows)
        return
    if len(args.out) != 1:
        ap.error("--out takes one directory unless --report is given")
    for i in range(args.trials):
        for joint in joints:
            s = args.seed + i
            t0 = time.process_time()
            outcome = run_trial(joint, s, args.observer, report=lambda line: print("  " + line))
            outcome.row["cpu_s"] = time.process_time() - t0
            r = outcome.row
            print(
                f"{joint} seed {s}: inferred {r['inferred_joint']} in {r['actions']} actions, "
                f"axis {r['axis_error_deg']}, pivot {r['pivot_error_m']}, "
                f"{r['cpu_s']:.1f} s CPU",
                flush=True,
            )
            rows[joint].append(r)
            out = args.out[0] / joint
            out.mkdir(parents=True, exist_ok=True)
            plot_trial(outcome, out / f"trial_{i:03d}.png")
            doc = {"summary": summarise(rows[joint]), "trials": rows[joint]}
            (out / "results.json").write_text(json.dumps(doc, indent=1))
    _table(rows)


def _row(label: str, rows: list[dict]) -> None:
    """One row of the BENCHMARKS.md table, over the trials `rows`."""
    s = summarise(rows)
    right = sum(r["inferred_joint"] == r["true_joint"] for r in rows)
    cpu = statistics.median(r["cpu_s"] for r in rows) if rows else 0.0
    # Tried: every action, those whose hand was blocked on the way (not counted) too.
    tried = statistics.mean(r.get("attempts", r["actions"]) for r in rows)
    axes = [r["axis_error_deg"] for r in rows if r.get("axis_error_deg") is not None]
    pivots = [r["pivot_error_m"] for r in rows if r.get("pivot_error_m") is not None]
    axis_ok = f"{sum(a <= 5.0 for a in axes)}/{len(axes)}" if axes else "-"
    pivot_ok = f"{sum(p <= 0.01 for p in pivots)}/{len(pivots)}" if pivots else "-"
    print(
        f"| {label} | {s['trials']} | {right}/{s['trials']} ({s['accuracy']:.0%}) | "
        f"{s['final']} | {s['mean_actions']:.2f} ({tried:.2f}) | "
        f"{_fmt(s['axis_error_deg'], 1.0, 'deg')} | {axis_ok} | "
        f"{_fmt(s['pivot_error_m'], 1000.0, 'mm')} | {pivot_ok} | {cpu:.1f} s |"
    )


def _falls(joint: str, rows: list[dict]) -> None:
    """Pairs knocked over (the simulator) against those the observer saw fall, and the worst
    fit of a view at rest (``worst_rest_fit_m``) of each group: the observer's threshold
    (``ViewConfig.unexplained_fit``) must lie between them."""
    fits = [r for r in rows if r.get("worst_rest_fit_m") is not None]
    if not fits:
        return
    fell = [r for r in fits if r.get("knocked_over")]
    stood = [r for r in fits if not r.get("knocked_over")]
    seen = sum(bool(r.get("fell_seen")) for r in fell)
    false_alarms = sum(bool(r.get("fell_seen")) for r in stood)

    def worst(group: list[dict], pick) -> str:
        return f"{1000 * pick(r['worst_rest_fit_m'] for r in group):.1f} mm" if group else "-"

    print(
        f"{joint}: knocked over {len(fell)}, seen fallen {seen} "
        f"(and {false_alarms} left standing); "
        f"worst view at rest fit: standing at most {worst(stood, max)}, "
        f"knocked over at least {worst(fell, min)}"
    )


def _table(rows: dict[str, list[dict]]) -> None:
    """The BENCHMARKS.md table (a class with pairs knocked over gets a row without them
    too), then every trial whose type was wrong or error out of target."""
    print(
        "| joint | trials | type right | final | mean actions (tried) | axis error mean / max |"
        " axis <= 5 deg | pivot error mean / max | pivot <= 1 cm | median CPU |"
    )
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for joint in rows:
        _row(joint, rows[joint])
        standing = [r for r in rows[joint] if not r.get("knocked_over")]
        if rows[joint] and len(standing) < len(rows[joint]):
            _row(f"{joint}, left standing", standing)
    for joint in rows:
        _falls(joint, rows[joint])
    for joint in rows:
        for r in rows[joint]:
            bad = r["inferred_joint"] != r["true_joint"]
            bad |= (r.get("axis_error_deg") or 0.0) > 5.0 or (r.get("pivot_error_m") or 0.0) > 0.01
            if bad:
                print(
                    f"{joint} seed {r['seed']} {r['shapes']}: inferred {r['inferred_joint']}, "
                    f"verdicts {r.get('verdicts')}, axis {r.get('axis_error_deg')}, "
                    f"pivot {r.get('pivot_error_m')}, joint ended at {r.get('true_joint_value')}, "
                    f"sim_ok {r.get('sim_ok')}, knocked over {r.get('knocked_over')} "
                    f"(seen {r.get('fell_seen')}) "
                    f"{r.get('error', '')}"
                )


if __name__ == "__main__":
    main()
