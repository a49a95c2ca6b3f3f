"""Goal-driven control (paper Sec. 3.5, 4.3): goal capture, the push controller, the task
planner and the closed loop, through the ``artreg.robots`` Protocols (plus grasp-and-drag
for single objects and hinged pairs, :mod:`artreg.control.drag`, not in the paper).

Everything here reaches the hardware only through an :class:`artreg.robots.Robot`; the
simulated trials behind ``artreg control`` are in :mod:`artreg.trials.control`.
"""

from artreg.control.drag import execute_drag, plan_drag
from artreg.control.goal import (
    GoalFit,
    consistent_goals,
    goal_poses,
    match_parts,
    register_goal,
    relocate,
)
from artreg.control.loop import (
    ControlObserver,
    ControlResult,
    ControlStep,
    LostFlagObserver,
    ReregisterObserver,
    SurfaceObserver,
    run_to_goal,
)
from artreg.control.observer import SegmentTracker
from artreg.control.planner import (
    HingeStop,
    Plan,
    distances_to_goal,
    fold_choice,
    hinge_point,
    next_action,
    pull_distance,
    relative_yaw_error,
)
from artreg.control.push import (
    BearingPID,
    PushControlConfig,
    bearing,
    choose_direction,
    execute_goal_push,
    plan_fold_push,
    plan_goal_push,
    step_length,
    try_push,
)

__all__ = [
    "BearingPID",
    "ControlObserver",
    "ControlResult",
    "ControlStep",
    "GoalFit",
    "HingeStop",
    "LostFlagObserver",
    "Plan",
    "PushControlConfig",
    "ReregisterObserver",
    "SegmentTracker",
    "SurfaceObserver",
    "bearing",
    "choose_direction",
    "consistent_goals",
    "distances_to_goal",
    "execute_drag",
    "execute_goal_push",
    "fold_choice",
    "goal_poses",
    "hinge_point",
    "match_parts",
    "next_action",
    "plan_drag",
    "plan_fold_push",
    "plan_goal_push",
    "pull_distance",
    "register_goal",
    "relative_yaw_error",
    "relocate",
    "run_to_goal",
    "step_length",
    "try_push",
]
