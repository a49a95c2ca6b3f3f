"""``artreg demo``: the main job in simulation, in one continuous scene, scored at the end.

One simulated articulated pair (the paper's 3D-printed shapes) on the table, seen by the
wrist camera. The library's pipeline runs on the simulated robot exactly as on a real one
(:mod:`artreg.pipeline`, default configuration), and only the scoring reads the simulator:

1. goal capture: one frame of the pair where it stands, segmented into its parts (the part
   count comes from perception); this is the goal configuration;
2. interactive perception: push and hold-pull until the kinematic belief is final; the joint
   type, axis and pivot are estimated and exported as URDF. The actions move the pair away
   from its goal (and open its joint);
3. goal-driven control, in the same world with the same trackers: each part's goal pose is
   registered from the goal frame, and the parts are pushed, dragged, folded about the hinge
   or hold-pulled until every part is within tolerance of its goal.

Results go to ``--out``: ``results.json`` (the scene, each stage's outcome against the
simulator's truth, and why the control stage stopped), ``explore.png``, ``control.png``,
``joint.urdf`` and the camera's views before and after (``scene_start.png``,
``scene_end.png``). Exit status: 0 when the joint is right and the goal reached, 1 when the
run finished but missed either.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import Any

from artreg.cli import require
from artreg.viz import add_viz_argument, session

DEFAULT_OUT = Path("artreg-out/demo")
JOINTS = ("revolute", "revolute-top", "prismatic", "rigid")


def configure(parser: argparse.ArgumentParser) -> None:
    """Add the demo's options to its subcommand parser."""
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT, help="output folder")
    parser.add_argument("--seed", type=int, default=5, help="random seed of the scene")
    parser.add_argument(
        "--joint", choices=JOINTS, default="revolute", help="the simulated pair's true joint"
    )
    add_viz_argument(parser)


def _stage(title: str) -> float:
    print(f"\n== {title}", flush=True)
    return time.perf_counter()


def run(args: argparse.Namespace) -> int:
    """Run the three stages in one world; write ``results.json`` and PNGs into ``args.out``
    (and ``demo.rrd`` with ``--viz rerun``)."""
    require("pybullet", "open3d", "matplotlib")  # the stages plot their PNGs at the end
    args.out.mkdir(parents=True, exist_ok=True)
    with session(args.viz, args.out / "demo.rrd"):
        results = run_demo(args.joint, args.seed, args.out)
    ok = results.get("joint_right") and results.get("control", {}).get("success")
    return 0 if ok else 1


def run_demo(joint: str, seed: int, out: Path) -> dict[str, Any]:
    """The demo's three stages (module doc); returns what it writes to ``results.json``."""
    import numpy as np

    from artreg import __version__
    from artreg.pipeline import capture_goal, drive_to_goal, explore_object
    from artreg.sim.png import write_png
    from artreg.trials.control import SUCCESS_TOLERANCE, plot_trial
    from artreg.trials.explore import TrialOutcome, _score, sim_robot
    from artreg.trials.explore import plot_trial as plot_explore
    from artreg.trials.scenes import TRUE_TYPES, trial_world
    from artreg.trials.truth import link_of

    out.mkdir(parents=True, exist_ok=True)
    results: dict[str, Any] = {"artreg_version": __version__, "seed": seed}
    true_joint = TRUE_TYPES[joint]

    def finish(**fields: Any) -> dict[str, Any]:
        results.update(fields)
        (out / "results.json").write_text(json.dumps(results, indent=2, default=float))
        return results

    with trial_world(joint, seed) as (world, obj, spec, _):
        results["scene"] = {"joint": joint, "shapes": [spec.first.shape, spec.second.shape]}
        robot, tap = sim_robot(world)
        t0 = _stage(f"1/3 goal capture: a {spec.first.shape} and a {spec.second.shape}")
        try:
            goal = capture_goal(robot)
        except RuntimeError as exc:
            print(f"no goal: {exc}")
            return finish(error=str(exc), stop_reason="no goal", joint_right=False)
        write_png(out / "scene_start.png", goal.frame.rgb)
        truth_goal = obj.link_poses()
        print(f"segmented {len(goal.parts)} part(s); their poses are the goal")

        t1 = _stage(f"2/3 interactive perception: what joins the parts? (true: {true_joint})")
        first = len(tap.truths)
        try:
            found = explore_object(robot, goal, report=print)
        except RuntimeError as exc:
            print(f"exploration could not start: {exc}")
            return finish(error=str(exc), stop_reason="segmentation failed", joint_right=False)
        inferred = found.joint_type
        res = found.result
        explore_row: dict[str, Any] = {
            "true_joint": true_joint,
            "inferred_joint": inferred,
            "parts_seen": len(goal.parts),
            "final": bool(res.final) if res is not None else False,
            "actions": res.actions if res is not None else 0,
            "stop_reason": res.stop_reason if res is not None else "one part: nothing to explore",
            "seconds": time.perf_counter() - t1,
        }
        if res is not None:
            explore_row.update(_score(joint, obj, res))
            if inferred in ("revolute", "prismatic"):
                (out / "joint.urdf").write_text(res.urdf())
                explore_row["urdf"] = str(out / "joint.urdf")
            outcome = TrialOutcome({"seed": seed, **explore_row}, res)
            plot_explore(outcome, out / "explore.png")
        results["explore"] = explore_row
        results["joint_right"] = inferred == true_joint
        n = explore_row["actions"]
        print(f"inferred joint: {inferred} (true: {true_joint}) after {n} actions")

        t2 = _stage(f"3/3 goal-driven control: bring the {inferred} object back to its goal")
        # Ground truth of each tracked part frame, carried by its link from the start.
        links = [link_of(tap.truths[first], p) for p in found.observer.parts]
        link_T_part = [
            np.linalg.inv(truth_goal[k]) @ p.world_T_part
            for k, p in zip(links, found.observer.parts, strict=True)
        ]

        def truth_now() -> Any:
            poses = obj.link_poses()
            return np.array([poses[k] @ L for k, L in zip(links, link_T_part, strict=True)])

        gt_goal = np.array([truth_goal[k] @ L for k, L in zip(links, link_T_part, strict=True)])
        gt_start = truth_now()
        try:
            ctl = drive_to_goal(robot, goal, found, progress=print)
        except ValueError as exc:
            print(f"control could not start: {exc}")
            return finish(error=str(exc), stop_reason="parts differ")
        gt_end = truth_now()
        write_png(out / "scene_end.png", world.camera.capture().rgb)
    errors = [
        float(np.linalg.norm(e[:2, 3] - g[:2, 3])) for e, g in zip(gt_end, gt_goal, strict=True)
    ]
    start_errors = [
        float(np.linalg.norm(s[:2, 3] - g[:2, 3])) for s, g in zip(gt_start, gt_goal, strict=True)
    ]
    row = {
        "seed": seed,
        "object": inferred,
        "condition": "standard",
        "steps": len(ctl.steps),
        "success": bool(all(e <= SUCCESS_TOLERANCE for e in errors)),
        "xy_error_m": errors,
        "start_error_m": start_errors,
        "tracked_error_m": [float(x) for x in ctl.distances],
        "stop_reason": ctl.stop_reason,
        "actions": [s.kind for s in ctl.steps],
        "stopped_by": [s.stopped_by for s in ctl.steps],
        "seconds": time.perf_counter() - t2,
    }
    plot_trial(row, ctl, gt_start, gt_goal, gt_end, out / "control.png")
    finish(control=row, stop_reason=ctl.stop_reason, seconds=time.perf_counter() - t0)
    print(
        f"\njoint {'right' if inferred == true_joint else 'WRONG'} ({inferred}); goal "
        f"{'reached' if row['success'] else 'NOT reached'} after {row['steps']} control steps "
        f"(the loop stopped: {ctl.stop_reason}); final XY errors (true): "
        + ", ".join(f"{100 * e:.1f} cm" for e in errors)
        + " (started "
        + ", ".join(f"{100 * e:.1f}" for e in start_errors)
        + " cm away)"
    )
    print(f"wrote {out / 'results.json'} and PNGs ({results['seconds']:.0f} s)")
    return results
