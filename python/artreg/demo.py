"""Run the main job in simulation, in one continuous scene: segment, detect the joint, push
the object back to its goal.

One simulated articulated pair (the paper's 3D-printed shapes) on the table, seen by the
wrist camera; everything below goes through perception and the ArtReg tracker and is scored
against the simulator's ground truth at the end:

1. goal capture: one frame of the pair where it stands, segmented into its parts; this is
   the goal configuration;
2. interactive perception (as ``artreg explore``): push and hold-pull until the kinematic
   belief is final; the joint type, axis and pivot are estimated and exported as URDF. The
   actions move the pair away from its goal (and open its joint);
3. goal-driven control (as ``artreg control``), in the same world with the same trackers:
   each part's goal pose is registered from the goal frame, and the parts are pushed (or a
   slide hold-pulled) until every part is within tolerance of its goal.

A slide explored by hold-pull ends more open than its goal, and a pull cannot close it, so
for a prismatic pair stage 3 reports the goal out of reach. Results go to ``--out``:
``results.json``, ``explore.png``, ``control.png``, ``joint.urdf`` and the camera's
views before and after (``scene_start.png``, ``scene_end.png``).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import Any

from artreg.viz import add_viz_argument, session

DEFAULT_OUT = Path("artreg-out/demo")
JOINTS = ("revolute", "revolute-top", "prismatic", "rigid")
#: The control loop's joint for each inferred joint type.
CONTROL_JOINT = {"revolute": "revolute", "prismatic": "prismatic", "rigid": "rigid"}
#: Action budgets: exploration (as ``artreg explore``) and control.
EXPLORE_ACTIONS = 8
CONTROL_STEPS = 24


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
    args.out.mkdir(parents=True, exist_ok=True)
    with session(args.viz, args.out / "demo.rrd"):
        return _stages(args)


def _stages(args: argparse.Namespace) -> int:
    import numpy as np

    from artreg import __version__, se3
    from artreg.control.goal import consistent_goals, goal_poses, match_parts, relocate
    from artreg.control.observer import SegmentTracker
    from artreg.control.trials import SUCCESS_TOLERANCE, drive, plot_trial
    from artreg.interaction.explore import (
        EXPLORE_CONFIG,
        TRUE_TYPES,
        TrackerObserver,
        TrialOutcome,
        random_pair,
    )
    from artreg.interaction.explore import plot_trial as plot_explore
    from artreg.interaction.joints import axis_angle_error, line_distance
    from artreg.interaction.session import explore_pair
    from artreg.perception import segment
    from artreg.sim import AZURE_KINECT, World
    from artreg.sim.png import write_png

    args.out.mkdir(parents=True, exist_ok=True)
    results: dict[str, Any] = {"artreg_version": __version__, "seed": args.seed}
    rng = np.random.default_rng(np.random.SeedSequence([int(args.seed), 7]))
    spec, pose = random_pair(rng, args.joint)
    true_joint = TRUE_TYPES[args.joint]
    results["scene"] = {"joint": args.joint, "shapes": [spec.first.shape, spec.second.shape]}
    with World(seed=int(args.seed), intrinsics=AZURE_KINECT.scaled(0.5)) as world:
        obj = world.add_object(spec, pose)
        world.settle()

        def states() -> list[Any]:
            return [a.state() for a in world.arms.values()]

        t0 = _stage(f"1/3 goal capture: a {spec.first.shape} and a {spec.second.shape}")
        goal_frame = world.camera.capture()
        write_png(args.out / "scene_start.png", goal_frame.rgb)
        goal_parts = sorted(segment(goal_frame, states()), key=len, reverse=True)[:2]
        truth_goal = obj.link_poses()
        print(f"segmented {len(goal_parts)} part(s); their poses are the goal")
        if len(goal_parts) < 2:
            results["error"] = "segmentation did not find two parts at the goal"
            (args.out / "results.json").write_text(json.dumps(results, indent=2))
            print(results["error"])
            return 1

        t1 = _stage(f"2/3 interactive perception: what joins the parts? (true: {true_joint})")
        explorer = TrackerObserver(world, obj, world.tactile)
        res = explore_pair(
            explorer,
            world.arms["tactile"],
            world.tactile,
            world.arms["camera"],
            max_actions=EXPLORE_ACTIONS,
            report=print,
            config=EXPLORE_CONFIG,  # as artreg explore's trials
            settle_frames=2,
        )
        inferred = res.joint_type
        explore_row: dict[str, Any] = {
            "true_joint": true_joint,
            "inferred_joint": inferred,
            "final": res.final,
            "actions": res.actions,
            "seconds": time.perf_counter() - t1,
        }
        info = obj.joint_info()[0]
        if inferred == true_joint and inferred != "rigid":
            point, axis = res.estimate.in_world(res.final_pose)
            explore_row["axis_error_deg"] = float(np.degrees(axis_angle_error(axis, info.axis)))
            if inferred == "revolute":
                explore_row["pivot_error_m"] = float(
                    line_distance(point, axis, info.origin, info.axis)
                )
        if inferred in ("revolute", "prismatic"):
            (args.out / "joint.urdf").write_text(res.urdf())
            explore_row["urdf"] = str(args.out / "joint.urdf")
        plot_explore(
            TrialOutcome({"seed": args.seed, **explore_row}, res), args.out / "explore.png"
        )
        results["explore"] = explore_row
        print(f"inferred joint: {inferred} (true: {true_joint}) after {res.actions} actions")

        t2 = _stage(f"3/3 goal-driven control: push the {inferred} pair back to its goal")
        # The same trackers carry on; the goal frame's segments go to the tracked parts
        # whose first tracked poses (taken at the goal) lie nearest.
        first = res.poses[0]
        mapping: dict[int, int] = {}
        for g, part in enumerate(goal_parts):
            d = [np.linalg.norm(part.world_T_part[:2, 3] - first[k, :2, 3]) for k in (0, 1)]
            mapping[g] = int(np.argmin(d))
        if sorted(mapping.values()) != [0, 1]:
            mapping = {0: 0, 1: 1}
        observer = SegmentTracker(world.camera, states, world.tactile, 2)
        observer.adopt(explorer.trackers)
        goal_T = consistent_goals(goal_poses(observer.trackers, goal_parts, mapping), first)
        # The exploration's actions can leave a track centimetres off (a hinge swung fast,
        # a hold-pull with no frames): register each model afresh onto this view's segment
        # of the same part (paired with the goal's by colour and size) before driving.
        try:
            _, current = observer.segment()
            to_current = match_parts(goal_parts, current)
            mine = {k: current[to_current[g]] for g, k in mapping.items()}
            relocate(observer.trackers, [mine[k] for k in (0, 1)])
            print("tracks re-registered on the current view")
        except (RuntimeError, ValueError, IndexError) as exc:
            print(f"kept the exploration's tracks ({exc})")
        now = np.array(observer.track())
        boxes = [b.moved(now[k] @ se3.inverse(first[k])) for k, b in enumerate(res.boxes)]
        links = list(explorer.links)
        link_T_part = [se3.inverse(truth_goal[k]) @ first[i] for i, k in enumerate(links)]
        gt_goal = np.array([truth_goal[k] @ L for k, L in zip(links, link_T_part, strict=True)])
        start_truth = obj.link_poses()
        gt_start = np.array([start_truth[k] @ L for k, L in zip(links, link_T_part, strict=True)])
        ctl = drive(world, observer, boxes, goal_T, CONTROL_JOINT[inferred], CONTROL_STEPS, print)
        end_truth = obj.link_poses()
        gt_end = np.array([end_truth[k] @ L for k, L in zip(links, link_T_part, strict=True)])
        write_png(args.out / "scene_end.png", world.camera.capture().rgb)
    errors = [
        float(np.linalg.norm(e[:2, 3] - g[:2, 3])) for e, g in zip(gt_end, gt_goal, strict=True)
    ]
    start_errors = [
        float(np.linalg.norm(s[:2, 3] - g[:2, 3])) for s, g in zip(gt_start, gt_goal, strict=True)
    ]
    row = {
        "seed": args.seed,
        "object": inferred,
        "condition": "standard",
        "steps": len(ctl.steps),
        "success": bool(all(e <= SUCCESS_TOLERANCE for e in errors)),
        "xy_error_m": errors,
        "start_error_m": start_errors,
        "tracked_error_m": [float(x) for x in ctl.distances],
        "actions": [s.kind for s in ctl.steps],
        "stopped_by": [s.stopped_by for s in ctl.steps],
        "seconds": time.perf_counter() - t2,
    }
    plot_trial(row, ctl, gt_start, gt_goal, gt_end, args.out / "control.png")
    results["control"] = row
    results["seconds"] = time.perf_counter() - t0
    (args.out / "results.json").write_text(json.dumps(results, indent=2, default=float))
    print(
        f"\njoint {'right' if inferred == true_joint else 'WRONG'} ({inferred}); goal "
        f"{'reached' if row['success'] else 'NOT reached'} after {row['steps']} control steps; "
        "final XY errors (true): "
        + ", ".join(f"{100 * e:.1f} cm" for e in errors)
        + " (started "
        + ", ".join(f"{100 * e:.1f}" for e in start_errors)
        + " cm away)"
    )
    print(f"wrote {args.out / 'results.json'} and PNGs ({results['seconds']:.0f} s)")
    return 0
