"""Joint estimation from tracked relative motion: type, axis, pivot, range, URDF.

From the poses (or positions) of part 2 in part 1's frame over a sequence of frames, the
rigid, prismatic and revolute models are fitted by robust maximum likelihood and the joint
type chosen by BIC (:func:`estimate_joint`; the models, noise and scores in
:mod:`~artreg.interaction.joints.models`); from N parts' tracks, the kinematic tree
(:func:`estimate_tree`). Estimates are written as a URDF ``<robot>`` (:func:`to_urdf`,
:func:`tree_urdf`). :func:`hinge_inliers` and :func:`resolve_hinge_ambiguities` pick the views
at rest one hinge explains (the exploration's final fit).
"""

from artreg.interaction.joints.estimate import (
    JOINT_TYPES,
    JointEstimate,
    ModelScore,
    estimate_joint,
    relative_noise,
)
from artreg.interaction.joints.geometry import (
    axis_angle_error,
    line_distance,
    point_line_distance,
    relative_poses,
)
from artreg.interaction.joints.hinge import hinge_inliers, resolve_hinge_ambiguities
from artreg.interaction.joints.tree import JointTree, estimate_tree
from artreg.interaction.joints.urdf import UrdfJoint, to_urdf, tree_urdf

__all__ = [
    "JOINT_TYPES",
    "JointEstimate",
    "JointTree",
    "ModelScore",
    "UrdfJoint",
    "axis_angle_error",
    "estimate_joint",
    "estimate_tree",
    "hinge_inliers",
    "line_distance",
    "point_line_distance",
    "relative_noise",
    "relative_poses",
    "resolve_hinge_ambiguities",
    "to_urdf",
    "tree_urdf",
]
