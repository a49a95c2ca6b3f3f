"""Goal-driven control trials in the simulated world, scored against its ground truth.

The trial runner behind ``artreg control`` (it builds simulated worlds, so it may import
``artreg.sim``; see RUNNERS in tests/test_import_layers.py). Paper Sec. 4.3: the object is put
in its goal configuration and one frame is captured and segmented; then it is moved to a
start pose, and the loop (segmentation + the ArtReg tracker on the wrist camera's frames,
pushes or hold-pulls with the tactile arm; single objects are grasped and dragged where no
push towards the goal can be run, hinged pairs while a part is more than 4 cm off) drives it
back. Each part's final XY and yaw error
is measured from the simulator's link poses, not the tracker: a part's frame is carried by
its link's true motion from the start, and compared with where the same link-fixed frame
sits in the goal configuration.

Objects: ``single`` (one of the paper's shapes), ``revolute`` (a side-hinged pair, moved as a
whole to its goal), ``prismatic`` (a slide, opened to its goal by hold-pull). Conditions:
``standard``, ``com`` (centre of mass shifted to a third of a part's length), ``background``
(the challenging textured table), ``lowlight``.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from artreg import se3
from artreg.control.goal import consistent_goals, goal_poses, match_parts
from artreg.control.loop import ControlResult, run_to_goal
from artreg.control.observer import SegmentTracker
from artreg.control.push import PushControlConfig
from artreg.interaction.actions import ActionConfig

__all__ = ["CONDITIONS", "OBJECTS", "drive", "run_trial", "run_trials", "summarise"]

Array = NDArray[np.float64]
OBJECTS = ("single", "revolute", "prismatic")
CONDITIONS = ("standard", "com", "background", "lowlight")
_SHAPES = ("cube", "cuboid", "oval", "butter", "sine", "triangle")
_COLOURS = ("red", "green", "blue", "yellow", "orange", "purple")
#: Tracked frames during a 3 cm push: 1.5 cm of motion between frames, inside the 2 cm gate.
PUSH_SEGMENTS = 2
MAX_STEPS = {"single": 25, "revolute": 40, "prismatic": 4}
#: Success is every part within 2 cm of its goal (ground truth); the loop drives the tracked
#: parts to within 1 cm, so the tracker's error and a last push's slide still land inside.
SUCCESS_TOLERANCE = 0.02
LOOP_TOLERANCE = 0.01
#: A hinged pair is driven to 1.5 cm: both parts inside 1 cm at once costs many pushes that
#: trade one part's error for the other's. A slide stops at 2 cm: a pull cannot be undone,
#: and at 1 cm the extra pulls cost trials (seeds 500-519: 17/20 reached, 19/20 at 2 cm).
PAIR_LOOP_TOLERANCE = {"revolute": 0.015, "prismatic": 0.02}
#: Single objects and hinged pairs are grasped and dragged where no push towards the goal
#: can be run, pairs also while far (:mod:`artreg.control.drag`, ``run_to_goal``).
DRAG_FALLBACK = True


def _part_spec(rng: np.random.Generator, colour: str, com: bool) -> Any:
    from artreg.sim import ObjectSpec

    shape = str(rng.choice(_SHAPES))
    slot = int(rng.choice([0, 2])) if com else None
    if shape == "cube":
        s = float(rng.uniform(0.05, 0.07))
        return ObjectSpec("cube", (s, s, s), colour, com_slot=slot)
    size = (
        float(rng.uniform(0.10, 0.14)),
        float(rng.uniform(0.05, 0.07)),
        float(rng.uniform(0.04, 0.05)),
    )
    return ObjectSpec(shape, size, colour, com_slot=slot)  # type: ignore[arg-type]


def _rot(yaw: float) -> Array:
    return np.array([[np.cos(yaw), -np.sin(yaw)], [np.sin(yaw), np.cos(yaw)]])


def _pose(xy: Array, yaw: float, z: float) -> Array:
    T = np.eye(4)
    T[:2, :2] = _rot(yaw)
    T[:2, 3] = xy
    T[2, 3] = z
    return T


def _layout(rng: np.random.Generator, kind: str, com: bool) -> dict[str, Any]:
    """Spec, goal and start poses (and joint positions) of one trial."""
    from artreg.sim import PairSpec

    c1, c2 = rng.choice(len(_COLOURS), size=2, replace=False)
    first = _part_spec(rng, _COLOURS[c1], com)
    if kind == "single":
        spec, mid = first, np.zeros(2)
    else:
        second = _part_spec(rng, _COLOURS[c2], False)
        spec = PairSpec(first, second, joint=kind, gap=float(rng.uniform(0.0, 0.004)))  # type: ignore[arg-type]
        centre, _ = spec.placement()
        mid = np.array([centre[0] / 2, 0.0])  # the pair's middle, in its base frame
    yaw = float(rng.uniform(-np.pi, np.pi))
    z = first.dims[2] / 2
    # Goal in the middle of the tactile arm's reach; the start 10-15 cm away from it in a
    # random direction (prismatic: the same place, the slide closed further).
    goal_mid = rng.uniform([-0.05, -0.1], [0.1, 0.0])
    if kind == "prismatic":
        # The held first part where the camera arm reaches (x <= 0, sim docs), the slide
        # opening towards (+x, -y): the tactile arm (at +x, -y) grasps and pulls there,
        # clear of the holding camera arm, which comes from (-x, +y).
        yaw = float(rng.uniform(-np.pi / 2 + 0.2, -0.2))
        goal_mid = rng.uniform([-0.10, -0.02], [-0.04, 0.06]) + _rot(yaw) @ mid
        start_mid, start_yaw = goal_mid, yaw
        q_goal, q_start = float(rng.uniform(0.05, 0.09)), float(rng.uniform(0.0, 0.02))
    else:
        heading = float(rng.uniform(-np.pi, np.pi))
        start_mid = goal_mid + rng.uniform(0.10, 0.15) * np.array(
            [np.cos(heading), np.sin(heading)]
        )
        start_yaw = yaw + float(rng.uniform(-0.25, 0.25))
        q_goal = q_start = 0.0
    return {
        "spec": spec,
        "goal": _pose(goal_mid - _rot(yaw) @ mid, yaw, z),
        "start": _pose(start_mid - _rot(start_yaw) @ mid, start_yaw, z),
        "q_goal": q_goal,
        "q_start": q_start,
    }


def _majority_link(frame: Any, part: Any) -> int:
    ids = frame.link_ids[part.pixels[:, 0], part.pixels[:, 1]]
    return int(np.bincount(ids + 1).argmax()) - 1


def _yaw(T: Array) -> float:
    return float(np.arctan2(T[1, 0], T[0, 0]))


def _errors(final: Array, goal: Array) -> tuple[float, float]:
    xy = float(np.linalg.norm(final[:2, 3] - goal[:2, 3]))
    dyaw = (_yaw(final) - _yaw(goal) + np.pi) % (2 * np.pi) - np.pi
    return xy, float(np.degrees(abs(dyaw)))


def drive(
    world: Any,
    observer: SegmentTracker,
    boxes: Sequence[Any],
    goal_T: Array,
    joint: str,
    max_steps: int,
    progress: Callable[[str], None] | None = None,
) -> ControlResult:
    """The closed loop with the simulated world's arms, at this runner's settings."""
    return run_to_goal(
        observer,
        boxes,
        goal_T,
        world.arms["tactile"],
        world.tactile,
        holder=world.arms["camera"],
        joint=joint,
        config=PushControlConfig(tolerance=PAIR_LOOP_TOLERANCE.get(joint, LOOP_TOLERANCE)),
        # Hinged pairs: joint-space travel to and from each action (no IK per control tick:
        # travel was half a pair trial's CPU). Single objects and slides keep the straight
        # tool lines their rows were measured with.
        action_config=ActionConfig(segments=PUSH_SEGMENTS, free_travel=joint == "revolute"),
        max_steps=max_steps,
        progress=progress,
        drag_fallback=DRAG_FALLBACK,
    )


def run_trial(
    object_kind: str,
    condition: str,
    seed: int,
    out_dir: str | Path | None = None,
    progress: Callable[[str], None] | None = None,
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

    Returns
    -------
    dict
        The results.json row: ``seed``, ``object``, ``condition``, ``shapes``, ``steps``,
        ``success`` (every part within 2 cm of its goal, ground truth), per part
        ``xy_error_m`` and ``yaw_error_deg`` (ground truth), ``start_error_m``,
        ``tracked_error_m`` (what the tracker believed), ``stopped_by`` per step,
        ``waited_frames`` and ``halted`` (frames at rest waiting for a lost part; "lost"
        when the loop stopped because one stayed lost), and
        ``error`` when the trial could not run (e.g. segmentation missed a part).
    """
    from artreg.perception import segment
    from artreg.sim import AZURE_KINECT, World

    if object_kind not in OBJECTS:
        raise ValueError(f"object_kind must be one of {OBJECTS}, got {object_kind!r}")
    if condition not in CONDITIONS:
        raise ValueError(f"condition must be one of {CONDITIONS}, got {condition!r}")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)):
        raise TypeError(f"seed must be an int, got {type(seed).__name__}")
    say = progress or (lambda line: None)
    clock = time.process_time()
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), 8]))
    lay = _layout(rng, object_kind, condition == "com")
    spec = lay["spec"]
    n = 1 if object_kind == "single" else 2
    row: dict[str, Any] = {
        "seed": int(seed),
        "object": object_kind,
        "condition": condition,
        "shapes": [spec.shape] if n == 1 else [spec.first.shape, spec.second.shape],
    }
    world_kw: dict[str, Any] = {
        "background": "challenging" if condition == "background" else "plain",
        "lighting": "low" if condition == "lowlight" else "normal",
    }
    # Half the wrist camera's resolution, as the exploration trials: a 6 cm part still spans
    # ~30 pixels, at a quarter of the rendering and segmentation time.
    with World(seed=int(seed), intrinsics=AZURE_KINECT.scaled(0.5), **world_kw) as world:
        obj = world.add_object(spec, lay["goal"])
        if n == 2:
            obj.set_joint_positions({0: lay["q_goal"]})
        world.settle()
        states = [a.state() for a in world.arms.values()]
        goal_frame = world.camera.capture()
        truth_goal = obj.link_poses()
        obj.set_pose(lay["start"])
        if n == 2:
            obj.set_joint_positions({0: lay["q_start"]})
        world.settle()
        truth_start = obj.link_poses()
        observer = SegmentTracker(
            world.camera, lambda: [a.state() for a in world.arms.values()], world.tactile, n
        )
        try:
            found = segment(goal_frame, states)
            if len(found) < n:
                raise RuntimeError(f"segmentation found {len(found)} part(s) at the goal, not {n}")
            goal_parts = sorted(found, key=len, reverse=True)[:n]
            boxes = observer.start()
            links = [_majority_link(observer.frame, p) for p in observer.parts]
        except Exception as exc:
            # Segmentation missed a part or raised on the frame (seen in low light: IndexError,
            # UnboundLocalError): the trial counts as a failure, with the reason in the row,
            # and the run goes on.
            row.update(success=False, steps=0, error=f"{type(exc).__name__}: {exc}")
            return row
        say(f"segmented {n} part(s) at the goal and at the start")
        mapping = match_parts(goal_parts, observer.parts)
        fits = goal_poses(observer.trackers, goal_parts, mapping)
        goal_T = consistent_goals(fits, [t.world_T_part for t in observer.trackers])
        # Ground truth of each tracked part frame, carried by its link.
        link_T_part = [
            se3.inverse(truth_start[k]) @ p.world_T_part
            for k, p in zip(links, observer.parts, strict=True)
        ]
        gt_goal = np.array([truth_goal[k] @ L for k, L in zip(links, link_T_part, strict=True)])
        gt_start = np.array([truth_start[k] @ L for k, L in zip(links, link_T_part, strict=True)])
        true_distances: list[list[float]] = []

        def step_done(line: str) -> None:
            # The truth after each action, for the row (the loop itself never sees it).
            poses = obj.link_poses()
            now = [poses[k] @ L for k, L in zip(links, link_T_part, strict=True)]
            d = [
                float(np.linalg.norm(a[:2, 3] - g[:2, 3]))
                for a, g in zip(now, gt_goal, strict=True)
            ]
            true_distances.append(d)
            say(line + " [truth " + ", ".join(f"{100 * x:.1f}" for x in d) + " cm]")

        res = drive(
            world,
            observer,
            boxes,
            goal_T,
            {"single": "rigid"}.get(object_kind, object_kind),
            MAX_STEPS[object_kind],
            step_done,
        )
        truth_end = obj.link_poses()
        gt_end = np.array([truth_end[k] @ L for k, L in zip(links, link_T_part, strict=True)])
    errs = [_errors(e, g) for e, g in zip(gt_end, gt_goal, strict=True)]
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
            float(np.linalg.norm(t[:2, 3] - g[:2, 3])) for t, g in zip(goal_T, gt_goal, strict=True)
        ],
        tracked_error_m=[float(x) for x in res.distances],
        tracked_reached=res.reached,
        stopped_by=[s.stopped_by for s in res.steps],
        actions=[s.kind for s in res.steps],
        blocked_plans=res.blocked,
        cpu_seconds=time.process_time() - clock,
        true_distances_m=true_distances,
        failed_frames=observer.failed_frames,
        segmentation_error=observer.last_error,
        waited_frames=res.waited,
        halted=res.halted,
        rechecks=res.rechecks,
    )
    if out_dir is not None:
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        plot_trial(
            row, res, gt_start, gt_goal, gt_end, out / f"trial_{object_kind}_{condition}_{seed}.png"
        )
    say(
        f"{'reached' if row['success'] else 'missed'} the goal: "
        + ", ".join(f"{100 * e:.1f} cm" for e in row["xy_error_m"])
        + f" in {row['steps']} steps"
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

    ``python -c "import json, sys; from artreg.control.trials import summarise;
    print(summarise(json.load(open(sys.argv[1]))['trials']))" DIR/results.json`` recomputes
    it from a results file."""
    ran = [r for r in rows if "xy_error_m" in r]
    errs = [e for r in ran for e in r["xy_error_m"]]
    return {
        "trials": len(rows),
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


def run_trials(
    object_kind: str,
    condition: str,
    trials: int,
    seed: int,
    out: str | Path,
    echo: Callable[[str], None] = print,
) -> dict[str, Any]:
    """Run `trials` seeded trials; write ``results.json`` and one PNG per trial into `out`."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    for i in range(trials):
        echo(f"trial {i} (seed {seed + i}, {object_kind}, {condition})")
        rows.append(run_trial(object_kind, condition, seed + i, out, lambda s: echo("  " + s)))
        summary = summarise(rows)
        (out / "results.json").write_text(
            json.dumps({"summary": summary, "trials": rows}, indent=1)
        )
    return summarise(rows)
