"""Interactive perception: push and hold-pull to tell how parts are joined (paper Sec. 3.4).

:mod:`~artreg.interaction.joints` estimates a joint (type, axis, pivot, range, URDF) from
tracked relative motion; :mod:`~artreg.interaction.actions` plans and runs push and
hold-pull actions from part geometry through the ``artreg.robots`` Protocols;
:mod:`~artreg.interaction.belief` keeps the kinematic belief across iterations and
:mod:`~artreg.interaction.policy` picks the next action greedily;
:mod:`~artreg.interaction.observer` segments and tracks a pair on a robot's camera frames,
and :mod:`~artreg.interaction.views` explains its views at rest;
:mod:`~artreg.interaction.session` runs one exploration. Everything here reaches the hardware
only through an :class:`artreg.robots.Robot`; the simulated trials are in :mod:`artreg.trials`.
"""

from artreg.interaction.actions import (
    ActionConfig,
    HoldPullAction,
    PartBox,
    PushAction,
    plan_hold_pull,
    plan_push,
)
from artreg.interaction.belief import Iteration, JointThresholds, KinematicBelief
from artreg.interaction.execution import (
    ActionResult,
    ContactWatch,
    execute_hold_pull,
    execute_push,
    pad_tool_pose,
)
from artreg.interaction.joints import (
    JOINT_TYPES,
    JointEstimate,
    JointTree,
    ModelScore,
    UrdfJoint,
    axis_angle_error,
    estimate_joint,
    estimate_tree,
    line_distance,
    point_line_distance,
    relative_poses,
    to_urdf,
    tree_urdf,
)
from artreg.interaction.observer import PairObserver
from artreg.interaction.policy import Decision, GreedyPolicy
from artreg.interaction.session import (
    ExplorationResult,
    LookAlikeObserver,
    PartObserver,
    RestingPartObserver,
    ViewCheckObserver,
    explore_pair,
)
from artreg.interaction.views import PartModels, ViewConfig

__all__ = [
    "JOINT_TYPES",
    "ActionConfig",
    "ActionResult",
    "ContactWatch",
    "Decision",
    "ExplorationResult",
    "GreedyPolicy",
    "HoldPullAction",
    "Iteration",
    "JointEstimate",
    "JointThresholds",
    "JointTree",
    "KinematicBelief",
    "LookAlikeObserver",
    "ModelScore",
    "PairObserver",
    "PartBox",
    "PartModels",
    "PartObserver",
    "PushAction",
    "RestingPartObserver",
    "UrdfJoint",
    "ViewCheckObserver",
    "ViewConfig",
    "axis_angle_error",
    "estimate_joint",
    "estimate_tree",
    "execute_hold_pull",
    "execute_push",
    "explore_pair",
    "line_distance",
    "pad_tool_pose",
    "plan_hold_pull",
    "plan_push",
    "point_line_distance",
    "relative_poses",
    "to_urdf",
    "tree_urdf",
]
