"""The interaction trials' tracks, saved once, fitted again: verdicts and joint types.

``--record`` runs exploration trials (``explore.run_trial``, the tracker observer) and saves,
per trial, what the joint fits see into ``--out/CLASS-SEED.npz``: the views at rest (both
parts' ``world_T_part``, raw and as the final fit used them), every tracked frame, each
action's kind, part and verdict, the observer's look-alikes and noise, and the simulator's
joint line (simulator truth: this is a benchmark). The trial's own verdicts, joint type and
axis / pivot errors are saved beside them: those are the estimator the trial ran with.

``--report`` fits the saved tracks again with the installed code and prints, per class, the
verdicts and final types against the truth, old (as recorded) beside new:

- the per-action verdicts again (``belief.verdict`` on each action's views at rest before and
  after), and the belief replayed over the same actions (the policy would have chosen the
  same actions only while the verdicts agree: a replay, not a new exploration);
- the joint of the replayed type fitted to the views at rest (``session._fit``), scored as the
  trial scores it (axis error; pivot error for hinges);
- ``estimate_joint`` choosing the type itself from all views at rest (offline fitting).

    nice -n 10 .venv/bin/python benches/bench_joint_refit.py --record --joints rigid revolute \\
        --seeds 0 40 --out bench-out/refit
    .venv/bin/python benches/bench_joint_refit.py --report --out bench-out/refit

Record with the code whose verdicts are the baseline (a copy of the installed package on
``PYTHONPATH``, say), report with the code under test.
"""

from __future__ import annotations

import argparse
import json
import time
from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np

JOINTS = ("rigid", "revolute", "revolute-top", "prismatic")


def record(joint: str, seed: int, out: Path) -> dict[str, Any]:
    """Run trial `seed` of `joint` and save its tracks and outcome to ``out/JOINT-SEED.npz``."""
    from artreg.interaction import session
    from artreg.trials import explore

    seen: dict[str, Any] = {}
    fit, score = session._fit, explore._score

    def recorded_fit(static, kind, alts, noise, robust=True):
        seen["fit"] = (np.array(static), alts, noise)  # the last call is the final fit
        return fit(static, kind, alts, noise, robust)

    def recorded_score(joint_, obj, res, at_start=None):
        info = obj.joint_info()[0] if at_start is None else at_start
        seen["line"] = (np.asarray(info.origin, float), np.asarray(info.axis, float))
        seen["at_start"] = at_start is not None
        return score(joint_, obj, res, at_start)

    session._fit, explore._score = recorded_fit, recorded_score
    try:
        t0 = time.process_time()
        outcome = explore.run_trial(joint, seed)
        cpu = time.process_time() - t0
    finally:
        session._fit, explore._score = fit, score
    row, res = outcome.row, outcome.result
    save: dict[str, Any] = {"row": json.dumps(row), "cpu": cpu}
    if res is not None:
        static, alts, noise = seen["fit"]
        save.update(
            static=static,
            rest_poses=res.rest_poses,
            used=res.used,
            poses=res.poses,
            kinds=np.array([s.decision.kind for s in res.steps]),
            parts=np.array([s.decision.part for s in res.steps]),
            verdicts=np.array([s.verdict for s in res.steps]),
            noise=np.zeros(0) if noise is None else np.asarray(noise),
            line_origin=seen.get("line", (np.zeros(3), np.zeros(3)))[0],
            line_axis=seen.get("line", (np.zeros(3), np.zeros(3)))[1],
            at_start=bool(seen.get("at_start", False)),
            fell=res.fell,
            old_std=np.array([res.estimate.axis_std_deg, res.estimate.pivot_std]),
        )
        if alts is not None:
            save.update(alts0=alts[0], alts1=alts[1])
    np.savez_compressed(out / f"{joint}-{seed}.npz", **save)
    return row


def refit(path: Path) -> dict[str, Any]:
    """The saved trial at `path` fitted again with the installed code (module doc)."""
    from artreg.interaction import session
    from artreg.interaction.belief import KinematicBelief
    from artreg.interaction.joints import (
        axis_angle_error,
        estimate_joint,
        line_distance,
        relative_poses,
    )

    z = np.load(path)
    row = json.loads(str(z["row"]))
    truth = row["true_joint"]
    out: dict[str, Any] = {
        "joint": row["sim_joint"],
        "seed": row["seed"],
        "truth": truth,
        "old_type": row.get("inferred_joint"),
        "old_verdicts": list(row.get("verdicts", [])),
        "old_axis": row.get("axis_error_deg"),
        "old_pivot": row.get("pivot_error_m"),
        "old_final": bool(row.get("final")),
        "new_final": False,
    }
    if "static" not in z:
        out.update(new_type=None, new_verdicts=[], new_axis=None, new_pivot=None, offline=None)
        return out
    static, noise = z["static"], (z["noise"] if len(z["noise"]) else None)
    alts = [z["alts0"], z["alts1"]] if "alts0" in z else None
    belief = KinematicBelief(noise=noise)
    verdicts = []
    for i, (kind, part, old) in enumerate(zip(z["kinds"], z["parts"], z["verdicts"], strict=True)):
        if i + 1 >= len(static) or old == "void":  # void: nothing moved, or the view fell
            still = relative_poses(static[:1, 0], static[:1, 1])[[0, 0]]
            belief.update(str(kind), int(part), still, False)
            verdicts.append("void")
            continue
        rel = relative_poses(static[i : i + 2, 0], static[i : i + 2, 1])
        belief.update(str(kind), int(part), rel, True)
        verdicts.append(belief.history[-1].verdict)
    kind = belief.joint_type()
    out["new_final"] = belief.final
    views = static if len(static) >= 2 else np.concatenate([static, static])
    est, rest, _ = session._fit(views, kind, alts, noise)
    offline = estimate_joint(relative_poses(views[:, 0], views[:, 1]), noise=noise)
    out.update(new_type=kind, new_verdicts=verdicts, offline=offline.type, new_axis=None)
    out["new_pivot"] = None
    if kind == truth and truth != "rigid":
        pose = rest[0, 0] if bool(z["at_start"]) else rest[-1, 0]
        point, axis = est.in_world(pose)
        origin, true_axis = z["line_origin"], z["line_axis"]
        out["new_axis"] = float(np.degrees(axis_angle_error(axis, true_axis)))
        if truth == "revolute":
            out["new_pivot"] = float(line_distance(point, axis, origin, true_axis))
    return out


def _table(rows: list[dict[str, Any]]) -> str:
    lines = [
        "| class | trials | verdicts changed | type right old / new | final old / new "
        "| offline type right | axis <= 5 deg old / new | pivot <= 1 cm old / new |",
        "|---|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for joint in JOINTS:
        rs = [r for r in rows if r["joint"] == joint]
        if not rs:
            continue
        changed = sum(
            a != b for r in rs for a, b in zip(r["old_verdicts"], r["new_verdicts"], strict=False)
        )
        n_verdicts = sum(len(r["old_verdicts"]) for r in rs)

        def right(key: str, rows_: list[dict[str, Any]] = rs) -> int:
            return sum(r[key] == r["truth"] for r in rows_)

        def within(key: str, limit: float, rows_: list[dict[str, Any]] = rs) -> str:
            v = [r[key] for r in rows_ if r[key] is not None]
            return f"{sum(x <= limit for x in v)}/{len(v)}" if v else "-"

        lines.append(
            f"| {joint} | {len(rs)} | {changed}/{n_verdicts} | {right('old_type')} / "
            f"{right('new_type')} | {sum(r['old_final'] for r in rs)} / "
            f"{sum(r['new_final'] for r in rs)} | {right('offline')} | {within('old_axis', 5.0)} / "
            f"{within('new_axis', 5.0)} | {within('old_pivot', 0.01)} / "
            f"{within('new_pivot', 0.01)} |"
        )
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--record", action="store_true", help="run the trials and save their tracks")
    ap.add_argument("--report", action="store_true", help="fit the saved tracks again")
    ap.add_argument("--joints", nargs="+", choices=JOINTS, default=list(JOINTS))
    ap.add_argument("--seeds", nargs=2, type=int, default=[0, 40], metavar=("FIRST", "END"))
    ap.add_argument("--out", type=Path, default=Path("bench-out/refit"))
    args = ap.parse_args()
    if args.record == args.report:
        ap.error("give one of --record and --report")
    if args.record:
        args.out.mkdir(parents=True, exist_ok=True)
        for seed in range(*args.seeds):
            for joint in args.joints:
                row = record(joint, seed, args.out)
                print(
                    f"{joint} {seed}: {row.get('inferred_joint')} {row.get('verdicts')}", flush=True
                )
        return
    rows = [refit(p) for p in sorted(args.out.glob("*.npz"))]
    rows = [r for r in rows if r["joint"] in args.joints]
    print(_table(rows))
    print()
    for r in rows:
        if r["old_verdicts"] != r["new_verdicts"] or r["old_type"] != r["new_type"]:
            print(
                f"{r['joint']} {r['seed']}: truth {r['truth']}; old {r['old_type']} "
                f"{r['old_verdicts']}; new {r['new_type']} {r['new_verdicts']}; "
                f"offline {r['offline']}"
            )
    counts = Counter((r["truth"], r["offline"]) for r in rows)
    print(
        "\noffline (truth, chosen): "
        + ", ".join(f"{k}: {v}" for k, v in sorted(counts.items(), key=str))
    )


if __name__ == "__main__":
    main()
