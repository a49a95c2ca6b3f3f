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
  after, under ``--verdict-noise``, default the pipeline's ``ExploreSettings.verdict_noise``),
  and the belief replayed over the same actions (the policy would have chosen the same actions
  only while the verdicts agree: a replay, not a new exploration);
- the joint of the replayed type fitted to the views at rest (``session._fit``), scored as the
  trial scores it (axis error; pivot error for hinges);
- ``estimate_joint`` choosing the type itself from all views at rest (offline fitting).

``--changes`` measures what the verdicts' noise should be: the change of the relative pose
(part 2 in part 1's frame) from each informative action's view at rest before to the one
after, in the directions the simulated joint cannot move (simulator truth): all of it for a
rigid pair; the orientation, and the position across the slide, for a slide; the orientation
about the axes across the hinge, and the position off the true circle (the tracked turn about
the true axis), for hinges. Per class: the share of changes that are zero (below 1e-6:
views at rest the observer explained as the pair keeping its pose), their median and 90th
percentile, and the rms per axis and view (the change's over sqrt(2): the noise of one view that two
independent views would give).

    nice -n 10 .venv/bin/python benches/bench_joint_refit.py --record --joints rigid revolute \\
        --seeds 0 40 --out bench-out/refit
    .venv/bin/python benches/bench_joint_refit.py --report --out bench-out/refit
    .venv/bin/python benches/bench_joint_refit.py --changes --out bench-out/refit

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


def refit(path: Path, verdict_noise: np.ndarray | None = None) -> dict[str, Any]:
    """The saved trial at `path` fitted again with the installed code (module doc), its
    verdicts under `verdict_noise` (per part; None: the noise recorded)."""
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
    belief = KinematicBelief(
        noise=noise if verdict_noise is None or noise is None else verdict_noise
    )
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


def changes(path: Path) -> dict[str, list[float]]:
    """The saved trial's view-to-view changes in the directions its joint cannot move
    (``--changes``, module doc): lists of norms, keyed ``"orientation/DIMS"`` (degrees) and
    ``"position/DIMS"`` (mm), DIMS the directions measured."""
    from artreg import se3
    from artreg.interaction.joints import models, relative_poses

    z = np.load(path)
    row = json.loads(str(z["row"]))
    out: dict[str, list[float]] = {}
    if "static" not in z:
        return out
    static, truth = z["static"], row["true_joint"]
    rel = relative_poses(static[:, 0], static[:, 1])
    # The joint's line in part 1's frame, from the view it was scored at.
    scored = static[0, 0] if bool(z["at_start"]) else static[-1, 0]
    axis = scored[:3, :3].T @ z["line_axis"]
    origin = scored[:3, :3].T @ (z["line_origin"] - scored[:3, 3])
    for i, verdict in enumerate(z["verdicts"][: len(static) - 1]):
        if str(verdict) == "void":
            continue
        w = models.rotvec(rel[i + 1, :3, :3] @ rel[i, :3, :3].T)  # part 1's frame
        dt = rel[i + 1, :3, 3] - rel[i, :3, 3]
        if truth == "rigid":
            found = {"orientation/3": w, "position/3": dt}
        elif truth == "prismatic":
            found = {"orientation/3": w, "position/2": dt - (dt @ axis) * axis}
        else:
            turn = se3.exp(np.r_[0.0, 0.0, 0.0, (w @ axis) * axis])[:3, :3]
            on_circle = origin + turn @ (rel[i, :3, 3] - origin)
            found = {
                "orientation/2": w - (w @ axis) * axis,
                "position/3": rel[i + 1, :3, 3] - on_circle,
            }
        for key, v in found.items():
            scale = np.degrees(1.0) if key.startswith("orientation") else 1e3
            out.setdefault(key, []).append(float(np.linalg.norm(v)) * scale)
    return out


def _changes_table(paths: list[Path], joints: list[str]) -> str:
    lines = [
        "| class | channel | changes | zero | median | p90 | max | rms per axis and view |",
        "|---|---|---:|---:|---:|---:|---:|---:|",
    ]
    for joint in joints:
        pooled: dict[str, list[float]] = {}
        for p in paths:
            if p.stem.rsplit("-", 1)[0] == joint:
                for key, v in changes(p).items():
                    pooled.setdefault(key, []).extend(v)
        for key in sorted(pooled):
            arr = np.array(pooled[key])
            channel, dims = key.split("/")
            unit = "deg" if channel == "orientation" else "mm"
            rms = np.sqrt((arr**2).mean() / int(dims) / 2.0)
            lines.append(
                f"| {joint} | {channel} ({dims} axes) | {len(arr)} | {(arr < 1e-6).mean():.0%} | "
                f"{np.median(arr):.2f} {unit} | {np.percentile(arr, 90):.2f} | {arr.max():.2f} | "
                f"{rms:.2f} {unit} |"
            )
    return "\n".join(lines)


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
    ap.add_argument(
        "--changes",
        action="store_true",
        help="measure the views' changes where the joint cannot move (the verdicts' noise)",
    )
    ap.add_argument(
        "--verdict-noise",
        nargs=2,
        type=float,
        metavar=("MM", "DEG"),
        help="the verdicts' noise per part for --report (default: the pipeline's)",
    )
    ap.add_argument("--joints", nargs="+", choices=JOINTS, default=list(JOINTS))
    ap.add_argument("--seeds", nargs=2, type=int, default=[0, 40], metavar=("FIRST", "END"))
    ap.add_argument("--out", type=Path, default=Path("bench-out/refit"))
    args = ap.parse_args()
    if args.record + args.report + args.changes != 1:
        ap.error("give one of --record, --report and --changes")
    if args.changes:
        print(_changes_table(sorted(args.out.glob("*.npz")), args.joints))
        return
    if args.record:
        args.out.mkdir(parents=True, exist_ok=True)
        for seed in range(*args.seeds):
            for joint in args.joints:
                row = record(joint, seed, args.out)
                print(
                    f"{joint} {seed}: {row.get('inferred_joint')} {row.get('verdicts')}", flush=True
                )
        return
    if args.verdict_noise is None:
        from artreg.pipeline import ExploreSettings

        verdict_noise = np.asarray(ExploreSettings().verdict_noise)
    else:
        mm, deg = args.verdict_noise
        verdict_noise = np.r_[np.full(3, mm * 1e-3), np.full(3, np.radians(deg))]
    print(
        f"verdict noise per part: {verdict_noise[0] * 1e3:g} mm, "
        f"{np.degrees(verdict_noise[3]):g} deg"
    )
    rows = [refit(p, verdict_noise) for p in sorted(args.out.glob("*.npz"))]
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
