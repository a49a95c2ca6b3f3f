"""Goal-driven control trials in the simulated world, end to end, scored against its truth.

The runner behind ``artreg control`` (paper Sec. 4.3). Each trial puts the object in its goal
configuration and runs the library's pipeline on the simulated robot as a real robot would:
:func:`~artreg.pipeline.capture_goal` segments one frame there (the part count comes from
perception); the object is moved to a start pose; :func:`~artreg.pipeline.explore_object`
finds its joint by pushes and hold-pulls (a single part is rigid); and
:func:`~artreg.pipeline.drive_to_goal` pushes, drags or hold-pulls it back until every part is
within tolerance of its goal or the budget is spent. ``joint_from="oracle"`` is an
ablation: the trackers start at the start view and the loop is told the simulator's joint,
with no exploration.

Each part's final XY and yaw error is measured from the simulator's link poses, not the
tracker: a part's frame is carried by its link's true motion from the start (which link a
tracked part is comes from the truth masks of the frame it was segmented in), and compared
with where the same link-fixed frame sits in the goal configuration.

Objects: ``single`` (one of the paper's shapes), ``revolute`` (a side-hinged pair, moved as a
whole), ``prismatic`` (a slide, moved and set to its goal opening). Conditions:
``standard``, ``com`` (centre of mass shifted to a third of a part's length), ``background``
(the challenging textured table), ``lowlight``.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from artreg import se3
from artreg.control.loop import ControlResult
from artreg.pipeline import (
    Exploration,
    PipelineConfig,
    capture_goal,
    drive_to_goal,
    explore_object,
)
from artreg.robots.robot import Robot
from artreg.splits import seed_split
from artreg.trials.explore import sim_robot
from artreg.trials.scenes import TRIAL_EYE, control_layout
from artreg.trials.truth import link_of, xy_yaw_error

__all__ = [
    "CONDITIONS",
    "JOINT_SOURCES",
    "OBJECTS",
    "SUCCESS_TOLERANCE",
    "run_trial",
    "run_trials",
    "summarise",
]

Array = NDArray[np.float64]
OBJECTS = ("single", "revolute", "prismatic")
CONDITIONS = ("standard", "com", "background", "lowlight")
#: Where the loop's joint type comes from: the exploration (the pipeline) or the simulator
#: (an ablation, reported apart).
JOINT_SOURCES = ("exploration", "oracle")
#: Success is every part within 2 cm of its goal (the simulator's truth).
SUCCESS_TOLERANCE = 0.02


def _oracle(robot: Robot, kind: str, config: PipelineConfig) -> Exploration:
    """The ablation's "exploration": trackers started at the start view, the true joint."""
    from artreg.control.observer import SegmentTracker

    n = 1 if kind == "single" else 2
    observer = SegmentTracker(robot, n, config.observer, config.segmentation)
    boxes = observer.start()
    return Exploration("rigid" if kind == "single" else kind, None, observer, boxes)


def run_trial(
    object_kind: str,
    condition: str,
    seed: int,
    out_dir: str | Path | None = None,
    progress: Callable[[str], None] | None = None,
    joint_from: str = "exploration",
    config: PipelineConfig | None = None,
    robot: Callable[[Robot], Robot] | None = None,
) -> dict[str, Any]:
    """One seeded goal-driven trial in simulation, scored against the simulator's truth.

    Parameters
    ----------
    object_kind : {"single", "revolute", "prismatic"}
    condition : {"standard", "com", "background", "lowlight"}
    seed : int
        Seeds the object, its goal and start poses and the world.
    out_dir : str or Path, optional
        Writes ``trial_<kind>_<condition>_<seed>.png`` (start, path, goal) there.
    progress : callable(str), optional
        A line per stage and per action.
    joint_from : {"exploration", "oracle"}
    config : PipelineConfig, optional
        The pipeline's configuration (default: the library's).
    robot : callable(Robot) -> Robot, optional
        Wraps the simulated robot before the pipeline gets it.

    Returns
    -------
    dict
        The results.json row: ``seed``, ``split``, ``object``, ``condition``, ``shapes``,
        ``joint_from``, ``parts_seen`` (perception's count at the goal), ``inferred_joint``,
        ``explore_actions``, ``steps``, ``success`` (every part within 2 cm of its goal,
        ground truth), per part ``xy_error_m`` and ``yaw_error_deg`` (ground truth),
        ``start_error_m`` (after the exploration), ``goal_registration_error_m``,
        ``tracked_error_m`` (what the tracker believed), ``stop_reason``, ``stopped_by``
        per step, and ``error`` when the trial could not run (e.g. segmentation missed a
        part).
    """
    from artreg.sim import AZURE_KINECT, World, look_at

    if object_kind not in OBJECTS:
        raise ValueError(f"object_kind must be one of {OBJECTS}, got {object_kind!r}")
    if condition not in CONDITIONS:
        raise ValueError(f"condition must be one of {CONDITIONS}, got {condition!r}")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)):
        raise TypeError(f"seed must be an int, got {type(seed).__name__}")
    if joint_from not in JOINT_SOURCES:
        raise ValueError(f"joint_from must be one of {JOINT_SOURCES}, got {joint_from!r}")
    config = config or PipelineConfig()
    say = progress or (lambda line: None)
    clock = time.process_time()
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), 8]))
    lay = control_layout(rng, object_kind, condition == "com")
    spec = lay["spec"]
    n = 1 if object_kind == "single" else 2
    row: dict[str, Any] = {
        "seed": int(seed),
        "split": seed_split("control", [seed]),
        "object": object_kind,
        "condition": condition,
        "joint_from": joint_from,
        "shapes": [spec.shape] if n == 1 else [spec.first.shape, spec.second.shape],
    }
    world_kw: dict[str, Any] = {
        "background": "challenging" if condition == "background" else "plain",
        "lighting": "low" if condition == "lowlight" else "normal",
    }
    # Half the wrist camera's resolution, as every trial: a 6 cm part still spans ~30
    # pixels, at a quarter of the rendering and segmentation time.
    with World(seed=int(seed), intrinsics=AZURE_KINECT.scaled(0.5), **world_kw) as world:
        if not world.point_camera(look_at(TRIAL_EYE, (0.0, 0.0, 0.0), up=(0.0, -1.0, 0.0))):
            raise RuntimeError(f"the camera arm does not reach the trial view {TRIAL_EYE}")
        obj = world.add_object(spec, lay["goal"])
        if n == 2:
            obj.set_joint_positions({0: lay["q_goal"]})
        world.settle()
        sim, tap = sim_robot(world)
        bot = robot(sim) if robot is not None else sim
        try:
            goal = capture_goal(bot, config)
        except RuntimeError as exc:
            row.update(success=False, steps=0, error=f"goal: {exc}", stop_reason="no goal")
            return row
        row["parts_seen"] = len(goal.parts)
        truth_goal = obj.link_poses()
        obj.set_pose(lay["start"])
        if n == 2:
            obj.set_joint_positions({0: lay["q_start"]})
        world.settle()
        truth_start = obj.link_poses()
        first = len(tap.truths)
        try:
            if joint_from == "oracle":
                found = _oracle(bot, object_kind, config)
            else:
                found = explore_object(bot, goal, config, say)
        except Exception as exc:
            # Segmentation missed a part or raised on the frame (seen in low light): the
            # trial counts as a failure, with the reason in the row, and the run goes on.
            row.update(success=False, steps=0, error=f"{type(exc).__name__}: {exc}")
            row["stop_reason"] = "segmentation failed"
            return row
        row["inferred_joint"] = found.joint_type
        row["explore_actions"] = found.result.actions if found.result is not None else 0
        row["explore_stop"] = found.result.stop_reason if found.result is not None else None
        say(f"{len(goal.parts)} part(s) at the goal; joint {found.joint_type} ({joint_from})")
        # Ground truth of each tracked part frame, carried by its link.
        links = [link_of(tap.truths[first], p) for p in found.observer.parts]
        start_frames = [p.world_T_part for p in found.observer.parts]
        link_T_part = [
            se3.inverse(truth_start[k]) @ P for k, P in zip(links, start_frames, strict=True)
        ]

        def truth_now() -> Array:
            poses = obj.link_poses()
            return np.array([poses[k] @ L for k, L in zip(links, link_T_part, strict=True)])

        gt_goal = np.array([truth_goal[k] @ L for k, L in zip(links, link_T_part, strict=True)])
        gt_start = truth_now()  # after the exploration: where control starts from
        true_distances: list[list[float]] = []

        def step_done(line: str) -> None:
            # The truth after each action, for the row (the loop itself never sees it).
            d = [
                float(np.linalg.norm(a[:2, 3] - g[:2, 3]))
                for a, g in zip(truth_now(), gt_goal, strict=True)
            ]
            true_distances.append(d)
            say(line + " [truth " + ", ".join(f"{100 * x:.1f}" for x in d) + " cm]")

        try:
            res = drive_to_goal(bot, goal, found, config, step_done)
        except ValueError as exc:  # the goal's part count is not the exploration's
            row.update(success=False, steps=0, error=str(exc), stop_reason="parts differ")
            return row
        gt_end = truth_now()
    errs = [xy_yaw_error(e, g) for e, g in zip(gt_end, gt_goal, strict=True)]
    row.update(
        steps=len(res.steps),
        success=bool(all(e[0] <= SUCCESS_TOLERANCE for e in errs)),
        xy_error_m=[e[0] for e in errs],
        yaw_error_deg=[e[1] for e in errs],
        start_error_m=[
            float(np.linalg.norm(s[:2, 3] - g[:2, 3]))
            for s, g in zip(gt_start, gt_goal, strict=True)
        ],
        goal_registration_error_m=[
            float(np.linalg.norm(t[:2, 3] - g[:2, 3]))
            for t, g in zip(res.goals, gt_goal, strict=True)
        ],
        tracked_error_m=[float(x) for x in res.distances],
        tracked_reached=res.reached,
        stop_reason=res.stop_reason,
        stopped_by=[s.stopped_by for s in res.steps],
        actions=[s.kind for s in res.steps],
        blocked_plans=res.blocked,
        cpu_seconds=time.process_time() - clock,
        true_distances_m=true_distances,
        failed_frames=found.observer.failed_frames,
        waited_frames=res.waited,
        halted=res.halted,
        rechecks=res.rechecks,
    )
    if out_dir is not None:
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        name = f"trial_{object_kind}_{condition}_{seed}.png"
        plot_trial(row, res, gt_start, gt_goal, gt_end, out / name)
    say(
        f"{'reached' if row['success'] else 'missed'} the goal: "
        + ", ".join(f"{100 * e:.1f} cm" for e in row["xy_error_m"])
        + f" in {row['steps']} steps ({row['stop_reason']})"
    )
    return row


def plot_trial(
    row: dict[str, Any], res: ControlResult, start: Array, goal: Array, end: Array, path: Path
) -> None:
    """PNG of one trial: tracked paths of the part origins; true start, goal and end."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5, 5))
    for i, colour in enumerate(("tab:red", "tab:blue")[: len(goal)]):
        track = res.poses[:, i, :3, 3]
        ax.plot(track[:, 0], track[:, 1], ".-", color=colour, ms=3, lw=1, label=f"part {i} tracked")
        ax.plot(*start[i, :2, 3], "o", color=colour, mfc="none", ms=9, label=f"part {i} start")
        ax.plot(*goal[i, :2, 3], "*", color=colour, ms=14, label=f"part {i} goal")
        ax.plot(*end[i, :2, 3], "x", color="k", ms=8)
        circle = plt.Circle(tuple(goal[i, :2, 3]), 0.02, color=colour, fill=False, ls="--")
        ax.add_patch(circle)
    ax.set_title(
        f"{row['object']} / {row['condition']} seed {row['seed']}: "
        f"{'success' if row['success'] else 'miss'}, {row['steps']} steps"
    )
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.legend(fontsize=6)
    fig.savefig(path, dpi=80)
    plt.close(fig)


def summarise(rows: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """Success rate, mean / median / max final XY error and mean yaw error (every part of
    every trial that ran), mean steps and CPU seconds per trial.

    ``python -c "import json, sys; from artreg.trials.control import summarise;
    print(summarise(json.load(open(sys.argv[1]))['trials']))" DIR/results.json`` recomputes
    it from a results file."""
    ran = [r for r in rows if "xy_error_m" in r]
    errs = [e for r in ran for e in r["xy_error_m"]]
    joint_rows = [r for r in rows if r["object"] != "single" and "inferred_joint" in r]
    return {
        "trials": len(rows),
        "split": seed_split("control", [r["seed"] for r in rows]),
        "joint_from": sorted({r.get("joint_from", "exploration") for r in rows}),
        # Pairs only: the joint the loop was given was the simulator's.
        "joint_right": (
            float(np.mean([r["inferred_joint"] == r["object"] for r in joint_rows]))
            if joint_rows
            else None
        ),
        "stop_reasons": {
            k: sum(str(r.get("stop_reason")) == k for r in rows)
            for k in sorted({str(r.get("stop_reason")) for r in rows})
        },
        "ran": len(ran),
        "success_rate": float(np.mean([bool(r.get("success")) for r in rows])) if rows else 0.0,
        "mean_xy_error_m": float(np.mean(errs)) if errs else None,
        "median_xy_error_m": float(np.median(errs)) if errs else None,
        "mean_yaw_error_deg": (
            float(np.mean([y for r in ran for y in r["yaw_error_deg"]])) if ran else None
        ),
        "max_xy_error_m": float(np.max(errs)) if errs else None,
        "mean_steps": float(np.mean([r["steps"] for r in ran])) if ran else None,
        "mean_cpu_seconds": float(np.mean([r["cpu_seconds"] for r in ran])) if ran else None,
    }


def trial_task(object_kind: str, condition: str, seed: int, joint_from: str) -> dict[str, Any]:
    """One trial of a batch, on a worker: its row, the lines it reported, its PNG."""
    from artreg.trials.batch import made_files, trial_result

    lines: list[str] = []
    with made_files() as (folder, files):
        row = run_trial(object_kind, condition, seed, folder, lines.append, joint_from)
    return trial_result(row, lines, files)


def run_trials(
    object_kind: str,
    condition: str,
    trials: int,
    seed: int,
    out: str | Path,
    echo: Callable[[str], None] | None = None,
    joint_from: str = "exploration",
    executor: str = "local",
    workers: int = 1,
    resume: bool = False,
) -> dict[str, Any]:
    """Run `trials` seeded trials (seeds `seed`, `seed` + 1, ...) as a sweep; write
    ``results.json`` and one PNG per trial into `out`; return the summary.

    `executor`, `workers` and `resume` are :func:`artreg.sweep.run_sweep`'s. The rows are
    the same on every executor but for ``cpu_seconds`` (and the summary's
    ``mean_cpu_seconds``): the CPU time a trial took where it ran.
    """
    from artreg.sweep import Task
    from artreg.trials.batch import run_batch

    tasks = [
        Task(f"{object_kind} {condition} seed {s}", (object_kind, condition, s, joint_from))
        for s in range(seed, seed + trials)
    ]
    return run_batch(
        trial_task,
        tasks,
        name=f"control {object_kind} {condition}",
        settings={"object": object_kind, "condition": condition, "joint_from": joint_from},
        out=Path(out),
        summarise=summarise,
        echo=echo,
        executor=executor,
        workers=workers,
        resume=resume,
    )
