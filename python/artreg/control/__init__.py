"""Goal-driven control (paper Sec. 3.5, 4.3): goal capture, the push controller, the task
planner and the closed loop, through the ``artreg.robots`` Protocols.

The simulated trials behind ``artreg control`` are in :mod:`artreg.control.trials`.
"""

from artreg.control.goal import GoalFit, goal_poses, match_parts, register_goal
from artreg.control.loop import ControlResult, ControlStep, run_to_goal
from artreg.control.planner import Plan, distances_to_goal, next_action, pull_distance
from artreg.control.push import (
    BearingPID,
    PushControlConfig,
    bearing,
    choose_direction,
    execute_goal_push,
    plan_goal_push,
    step_length,
)

__all__ = [
    "BearingPID",
    "ControlResult",
    "ControlStep",
    "GoalFit",
    "Plan",
    "PushControlConfig",
    "bearing",
    "choose_direction",
    "distances_to_goal",
    "execute_goal_push",
    "goal_poses",
    "match_parts",
    "next_action",
    "plan_goal_push",
    "pull_distance",
    "register_goal",
    "run_to_goal",
    "step_length",
]
