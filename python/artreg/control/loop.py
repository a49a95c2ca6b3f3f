"""The closed loop: track -> choose a push -> push one step -> repeat (paper Sec. 3.5, Fig. 2c).

Robot-agnostic: the parts' poses come from a
:class:`~artreg.interaction.session.PartObserver` (segmentation and the ArtReg tracker, on a
real robot or in the simulator), the actions run on ``artreg.robots`` arms and pads. The loop
ends when every part is within tolerance of its goal, as the tracker sees it, or when the step
budget is spent; whether the goal was really reached is for the caller to judge (in the
simulator, from its ground truth).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import ArrayLike, NDArray

from artreg import se3
from artreg.control.planner import distances_to_goal, next_action, pull_distance
from artreg.control.push import BearingPID, PushControlConfig, execute_goal_push
from artreg.interaction.actions import ActionConfig, PartBox, plan_hold_pull
from artreg.interaction.execution import execute_hold_pull
from artreg.interaction.session import PartObserver
from artreg.robots.protocols import Arm, TactileSensor

__all__ = ["ControlResult", "ControlStep", "run_to_goal"]

Array = NDArray[np.float64]


@dataclass(frozen=True)
class ControlStep:
    """One action of the loop.

    Attributes
    ----------
    kind : {"push", "hold-pull"}
    part : int
    distances : (n,) float64
        Tracked distances to goal before the action.
    stopped_by : str or None
        As :class:`~artreg.interaction.execution.ActionResult`.
    theta : float
        Bearing of a push (0 for hold-pulls), radians.
    """

    kind: str
    part: int
    distances: Array
    stopped_by: str | None
    theta: float = 0.0


@dataclass
class ControlResult:
    """What the loop did.

    Attributes
    ----------
    reached : bool
        Every part within tolerance, as tracked.
    steps : list of ControlStep
    poses : (F, n, 4, 4) float64
        Tracked part poses, one row per observed frame (start first).
    distances : (n,) float64
        Tracked final distances to goal.
    """

    reached: bool
    steps: list[ControlStep] = field(default_factory=list)
    poses: Array = field(default_factory=lambda: np.zeros((0, 0, 4, 4)))
    distances: Array = field(default_factory=lambda: np.zeros(0))


def _translation(v: Array) -> Array:
    T = np.eye(4)
    T[:3, 3] = v
    return T


class _Frames:
    """Progress callback of a push: track a frame, the commanded push so far as candidate.

    The push is towards the goal within 45 deg (:func:`choose_direction`), so the straight
    line to the goal, `push`, is the candidate motion the tracker tries besides standing
    still (a 1.5 cm step nears the 2 cm gate).
    """

    def __init__(self, observer: PartObserver, frames: list[Array], push: Array) -> None:
        self.observer, self.frames, self.push = observer, frames, push

    def __call__(self, fraction: float) -> None:
        self.frames.append(np.array(self.observer.track([_translation(self.push * fraction)])))


def run_to_goal(
    observer: PartObserver,
    boxes: Sequence[PartBox],
    goal_T_parts: ArrayLike,
    arm: Arm,
    sensors: Sequence[TactileSensor],
    holder: Arm | None = None,
    joint: str = "rigid",
    config: PushControlConfig | None = None,
    action_config: ActionConfig | None = None,
    max_steps: int = 40,
    progress: Callable[[str], None] | None = None,
) -> ControlResult:
    """Drive every part to its goal pose by pushes (or hold-pulls, prismatic pairs).

    Parameters
    ----------
    observer : PartObserver
        Already started (its ``start()`` returned `boxes`); ``track()`` gives the poses.
    boxes : sequence of PartBox
        Each part's box at the start, carried along by the tracked motion.
    goal_T_parts : (n, 4, 4) array_like
        Goal poses of the part frames (from :func:`artreg.control.goal.goal_poses`).
    arm, sensors : Arm, sequence of TactileSensor
        The tactile arm (pushes, grasps and pulls) and its pads.
    holder : Arm, optional
        The arm that holds during hold-pulls (required for ``joint="prismatic"``).
    joint : {"rigid", "revolute", "prismatic"}
    config : PushControlConfig, optional
    action_config : ActionConfig, optional
    max_steps : int
        Action budget.
    progress : callable(str), optional
        A line per step.

    Returns
    -------
    ControlResult
    """
    config = PushControlConfig() if config is None else config
    action_config = ActionConfig() if action_config is None else action_config
    G = np.asarray(goal_T_parts, dtype=np.float64)
    boxes = list(boxes)
    if G.shape != (len(boxes), 4, 4):
        raise ValueError(f"goal_T_parts must have shape ({len(boxes)}, 4, 4), got {G.shape}")
    if isinstance(max_steps, bool) or not isinstance(max_steps, int) or max_steps < 0:
        raise ValueError(f"max_steps must be an int >= 0, got {max_steps!r}")
    if joint == "prismatic" and holder is None:
        raise ValueError("holder must be given for a prismatic object (hold-pull)")
    frames = [np.array(observer.track())]
    start = frames[0].copy()
    pids = [BearingPID(config) for _ in boxes]
    steps: list[ControlStep] = []
    blocked: list[int] = []
    for _ in range(max_steps):
        now = frames[-1]
        dist = distances_to_goal(now, G)
        plan = next_action(dist, config.tolerance, joint, blocked)
        if plan.kind == "done":
            break
        i = plan.part
        box = [b.moved(now[k] @ se3.inverse(start[k])) for k, b in enumerate(boxes)]
        # The goal of the box centre: where the part's goal pose carries it.
        target = (G[i] @ se3.inverse(now[i]) @ np.r_[box[i].center, 1.0])[:3]
        if plan.kind == "push":
            toward = target - box[i].center
            toward[2] = 0.0
            push = toward / max(np.linalg.norm(toward), 1e-9) * min(config.step, dist[i])
            result, action, theta = execute_goal_push(
                arm,
                sensors,
                box[i],
                target,
                pids[i],
                action_config,
                _Frames(observer, frames, push),
                [b for k, b in enumerate(box) if k != i],
            )
            if action is not None:
                push = action.direction * action.distance
            motion = _translation(push if result.contact else np.zeros(3))
        else:
            hold, pull = box[plan.hold], box[i]
            act = plan_hold_pull(hold, pull, action_config)
            amount = pull_distance(now[i][:3, 3], G[i][:3, 3], act.pull_direction)
            if amount <= config.tolerance / 2:
                # Past the goal along the axis: a pull cannot go back, so nothing helps.
                blocked.append(i)
                steps.append(ControlStep("hold-pull", i, dist, "overshot"))
                if len(set(blocked)) == 2:
                    break
                continue
            act = replace(act, pull_distance=amount)
            result = execute_hold_pull(holder, arm, sensors, act, action_config)  # type: ignore[arg-type]
            theta = 0.0
            motion = _translation(act.pull_direction * (result.travelled if result.contact else 0))
        if result.stopped_by == "approach_blocked":
            blocked.append(i)
            if set(blocked) >= {j for j in range(len(boxes)) if dist[j] > config.tolerance}:
                # Every part still off its goal is out of the arm's reach from here: nothing
                # the arm does will change that, so stop instead of spending the budget.
                steps.append(ControlStep(plan.kind, i, dist, result.stopped_by, theta))
                break
        elif i in blocked:
            blocked.remove(i)
        # Two frames at rest after the action: the first with the commanded motion as a
        # candidate start (a push or pull can outrun the tracker's gate), the second settles.
        frames.append(np.array(observer.track([motion])))
        frames.append(np.array(observer.track()))
        steps.append(ControlStep(plan.kind, i, dist, result.stopped_by, theta))
        if progress is not None:
            after = distances_to_goal(frames[-1], G)
            progress(
                f"step {len(steps)}: {plan.kind} part {i} -> "
                f"{', '.join(f'{100 * x:.1f}' for x in after)} cm"
                + (f" ({result.stopped_by})" if result.stopped_by else "")
            )
    final = distances_to_goal(frames[-1], G)
    return ControlResult(bool(np.all(final <= config.tolerance)), steps, np.array(frames), final)
