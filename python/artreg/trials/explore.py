"""Exploration trials in the simulated world: random pairs, explored, scored against the truth.

The runner behind ``artreg explore``. Each trial draws a random pair (:mod:`.scenes`), lets
it settle, and runs the library's pipeline on the simulated robot exactly as a real robot
would (:func:`artreg.pipeline.capture_goal` for the part count, then
:func:`artreg.pipeline.explore_object`), then scores the result against the simulator's
joint: type, axis direction error and pivot error (distance between the estimated and true
axis lines, hinges).

Two observers give the parts' poses: ``"tracker"`` (the pipeline: segmentation and the
ArtReg tracker on the wrist camera's frames) and ``"groundtruth"`` (the simulator's link
poses with tracker-like noise, :mod:`.groundtruth`: an ablation that isolates the policy
and the joint fit from tracking errors).
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from artreg import se3
from artreg.interaction.joints import axis_angle_error, line_distance
from artreg.interaction.session import ExplorationResult, explore_pair
from artreg.pipeline import PipelineConfig, capture_goal, explore_object
from artreg.robots.robot import Robot
from artreg.splits import seed_split
from artreg.trials.scenes import TRUE_TYPES, trial_world
from artreg.trials.truth import KNOCKED_OVER, TruthTap, largest_tilt, link_of, on_table

__all__ = ["OBSERVERS", "TrialOutcome", "plot_trial", "run_trial", "run_trials", "summarise"]

log = logging.getLogger(__name__)
OBSERVERS = ("tracker", "groundtruth")


@dataclass(frozen=True)
class TrialOutcome:
    """One scored trial (the row written to results.json, see :func:`run_trial`)."""

    row: dict[str, Any]
    result: ExplorationResult | None


def _score(
    joint: str, obj: Any, res: ExplorationResult, at_start: Any | None = None
) -> dict[str, Any]:
    """Axis and pivot errors against the simulator's joint: its joint now against the
    estimate put into the world at the last view at rest; given `at_start` (the simulator's
    joint at the start), that against the estimate at the start's view. A pair knocked over
    is scored so: the fall moved its joint after the views the estimate was fitted to."""
    true_type = TRUE_TYPES[joint]
    out: dict[str, Any] = {"axis_error_deg": None, "pivot_error_m": None}
    info = obj.joint_info()[0] if at_start is None else at_start
    if res.joint_type == true_type and true_type != "rigid":
        pose = res.final_pose if at_start is None else res.start_pose
        point, axis = res.estimate.in_world(pose)
        out["axis_error_deg"] = float(np.degrees(axis_angle_error(axis, info.axis)))
        if true_type == "revolute":
            out["pivot_error_m"] = float(line_distance(point, axis, info.origin, info.axis))
    return out


def sim_robot(world: Any) -> tuple[Robot, TruthTap]:
    """The world's robot, its camera behind a :class:`~artreg.trials.truth.TruthTap`."""
    tap = TruthTap(world.camera)
    return Robot(tap, world.arms["camera"], world.arms["tactile"], world.tactile), tap


def run_trial(
    joint: str,
    seed: int,
    observer: str = "tracker",
    report: Callable[[str], None] | None = None,
    config: PipelineConfig | None = None,
    max_actions: int | None = None,
    robot: Callable[[Robot], Robot] | None = None,
) -> TrialOutcome:
    """Build a random pair with `joint`, explore it, score it against the simulator.

    Parameters
    ----------
    joint : {"rigid", "revolute", "revolute-top", "prismatic"}
    seed : int
        Seeds the object, its placement and the world.
    observer : {"tracker", "groundtruth"}
    report : callable(str), optional
        Receives the belief after every action.
    config : PipelineConfig, optional
        The pipeline's configuration (default: the library's, as ``artreg demo`` runs).
    max_actions : int, optional
        Overrides the configuration's action budget (short tests).
    robot : callable(Robot) -> Robot, optional
        Wraps the simulated robot before the pipeline gets it (e.g. a wrapper that exposes
        only the Protocol methods).
    """
    from artreg.sim import TABLE_SIZE

    if joint not in TRUE_TYPES:
        raise ValueError(f"joint must be one of {tuple(TRUE_TYPES)}, got {joint!r}")
    if observer not in OBSERVERS:
        raise ValueError(f"observer must be 'tracker' or 'groundtruth', got {observer!r}")
    config = config or PipelineConfig()
    if max_actions is not None:
        config = replace(config, explore=replace(config.explore, max_actions=max_actions))
    with trial_world(joint, seed) as (world, obj, spec, rng):
        row: dict[str, Any] = {
            "seed": int(seed),
            "split": seed_split("explore", [seed]),
            "true_joint": TRUE_TYPES[joint],
            "sim_joint": joint,
            "observer": observer,
            "shapes": [spec.first.shape, spec.second.shape],
        }
        start_links, start_joint = obj.link_poses(), obj.joint_info()[0]
        sim, tap = sim_robot(world)
        bot = robot(sim) if robot is not None else sim
        obs: Any = None
        try:
            if observer == "tracker":
                goal = capture_goal(bot, config)
                first = len(tap.truths)
                found = explore_object(bot, goal, config, report)
                obs, res = found.observer, found.result
                row["links"] = [link_of(tap.truths[first], p) for p in obs.parts]
                if res is None:  # perception saw one part: nothing to explore, "rigid"
                    row.update(inferred_joint="rigid", final=False, actions=0)
                    row.update(error="segmentation found 1 part", axis_error_deg=None)
                    row.update(pivot_error_m=None)
                    return TrialOutcome(row, None)
            else:
                from artreg.trials.groundtruth import GT_NOISE, GroundTruthObserver

                obs = GroundTruthObserver(world, obj, rng)
                ex = config.explore
                res = explore_pair(
                    obs,
                    bot,
                    consistent=ex.consistent,
                    max_actions=ex.max_actions,
                    config=ex.actions,
                    report=report,
                    settle_frames=ex.settle_frames,
                    noise=GT_NOISE,
                    targets=(None, ex.pivot_target),
                )
                row["links"] = list(obs.links)
        except RuntimeError as exc:  # segmentation did not find the parts
            row.update(inferred_joint=None, final=False, actions=0, error=str(exc))
            row.update(axis_error_deg=None, pivot_error_m=None)
            return TrialOutcome(row, None)
        row.update(
            inferred_joint=res.joint_type,
            final=res.final,
            actions=res.actions,
            attempts=res.attempts,
            action_kinds=[s.decision.kind for s in res.steps],
            verdicts=[s.verdict for s in res.steps],
            stopped_by=[s.result.stopped_by for s in res.steps],
            explore_stop=res.stop_reason,
            range=list(res.estimate.range),
            urdf=res.urdf(),
        )
        row["sim_ok"] = on_table(obj, TABLE_SIZE)
        row["tilt_deg"] = largest_tilt(start_links, obj.link_poses())
        row["knocked_over"] = row["tilt_deg"] > KNOCKED_OVER
        row.update(_score(joint, obj, res, start_joint if row["knocked_over"] else None))
        # The observer's own finding (`ExplorationResult.fell`), against that truth, and the
        # worst fit of a view at rest it judged by.
        row["fell_seen"] = res.fell
        fits = obs.rest_fits if observer == "tracker" else []
        row["worst_rest_fit_m"] = float(max(fits)) if fits else None
        # Where the simulated joint ended (rad or m from its start at 0): a joint type found
        # while the joint never moved is a lucky call, not a detection.
        q = obj.joint_positions()
        row["true_joint_value"] = float(q[0]) if len(q) else 0.0
    return TrialOutcome(row, res)


def plot_trial(outcome: TrialOutcome, path: Path) -> None:
    """PNG of the tracked parts: box outlines at the start and end, the origins' paths."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    res = outcome.result
    fig, ax = plt.subplots(figsize=(5, 5))
    if res is not None:
        for i, colour in enumerate(("tab:red", "tab:blue")):
            track = res.poses[:, i, :3, 3]
            ax.plot(track[:, 0], track[:, 1], ".-", color=colour, ms=3, label=f"part {i}")
            box = res.boxes[i]
            for T, style in ((res.poses[0, i], "-"), (res.poses[-1, i], "--")):
                moved = box.moved(T @ se3.inverse(res.poses[0, i]))
                c = moved.corners()[[0, 2, 6, 4, 0]]  # the bottom face, in order
                ax.plot(c[:, 0], c[:, 1], style, color=colour, lw=1)
        if res.joint_type == "revolute":
            p, _ = res.estimate.in_world(res.final_pose)
            ax.plot(p[0], p[1], "k*", ms=10, label="estimated pivot")
    row = outcome.row
    ax.set_title(
        f"seed {row['seed']}: true {row['true_joint']}, inferred {row.get('inferred_joint')}"
    )
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.legend(fontsize=7)
    fig.savefig(path, dpi=80)
    plt.close(fig)


def trial_task(
    joint: str, seed: int, observer: str, max_actions: int | None, png: str
) -> dict[str, Any]:
    """One trial of a batch, on a worker: its row, the beliefs it reported, its PNG `png`."""
    from artreg.trials.batch import made_files, trial_result

    lines: list[str] = []
    outcome = run_trial(joint, seed, observer, report=lines.append, max_actions=max_actions)
    with made_files() as (folder, files):
        plot_trial(outcome, folder / png)
    return trial_result(outcome.row, lines, files)


def _verdict(row: dict[str, Any]) -> str:
    fell = ", then the view no longer fit the parts (fell over?)" if row.get("fell_seen") else ""
    return f"inferred {row['inferred_joint']} in {row['actions']} actions{fell}"


def run_trials(
    joint: str,
    trials: int,
    seed: int,
    out: Path,
    observer: str = "tracker",
    echo: Callable[[str], None] | None = None,
    max_actions: int | None = None,
    executor: str = "local",
    workers: int = 1,
    resume: bool = False,
) -> dict[str, Any]:
    """Run `trials` seeded trials (seeds `seed`, `seed` + 1, ...) as a sweep; write
    ``results.json`` and one PNG per trial into `out`; return the summary.

    `executor`, `workers` and `resume` are :func:`artreg.sweep.run_sweep`'s; the
    ``results.json`` is the same on every executor. `echo` gets the beliefs after every
    action of a trial, as the trial arrives (default: printed above the progress bar).
    """
    from artreg.sweep import Task
    from artreg.trials.batch import run_batch

    tasks = [
        Task(
            f"{joint} seed {seed + i}",
            (joint, seed + i, observer, max_actions, f"trial_{i:03d}.png"),
        )
        for i in range(trials)
    ]
    return run_batch(
        trial_task,
        tasks,
        name=f"explore {joint}",
        settings={"joint": joint, "observer": observer, "max_actions": max_actions},
        out=Path(out),
        summarise=summarise,
        verdict=_verdict,
        executor=executor,
        workers=workers,
        resume=resume,
        echo=echo,
    )


def summarise(rows: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """Accuracy, mean actions and the joint errors over trial rows."""
    right = [r["inferred_joint"] == r["true_joint"] for r in rows]
    axis = [r["axis_error_deg"] for r in rows if r.get("axis_error_deg") is not None]
    pivot = [r["pivot_error_m"] for r in rows if r.get("pivot_error_m") is not None]

    def stats(v: list[float]) -> dict[str, float] | None:
        return {"mean": float(np.mean(v)), "max": float(np.max(v))} if v else None

    return {
        "trials": len(rows),
        "split": seed_split("explore", [r["seed"] for r in rows]),
        "accuracy": float(np.mean(right)) if rows else 0.0,
        "mean_actions": float(np.mean([r["actions"] for r in rows])) if rows else 0.0,
        "final": int(sum(bool(r.get("final")) for r in rows)),
        # Trials whose simulated pair ended off the table (the simulation blew up).
        "sim_failed": int(sum(r.get("sim_ok") is False for r in rows)),
        # Trials whose pair a push knocked over (it no longer stands as it started).
        "knocked_over": int(sum(bool(r.get("knocked_over")) for r in rows)),
        # Trials whose observer found the view after an action unexplained, and stopped.
        "fell_seen": int(sum(bool(r.get("fell_seen")) for r in rows)),
        "axis_error_deg": stats(axis),
        "pivot_error_m": stats(pivot),
    }
