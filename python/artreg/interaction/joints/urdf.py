"""Estimated joints as a URDF ``<robot>``: links for the parts, joints between them.

Every part is a link whose frame is the part's own (its tracked frame). A prismatic or fixed
joint puts its child link at the child part's pose at the reference frame. A revolute joint's
frame must lie on its axis, so a revolute child hangs from an extra link ``CHILD_axis`` at the
pivot (with the child's orientation) by a fixed joint ``NAME_offset``: at joint value ``q``
the child part is at ``J Exp(q a) J^-1 part1_T_part2``, with ``J`` the joint frame. The
limits are the observed range (a lower bound on the true one); effort and velocity are not
observable by watching and are placeholders. pybullet, yourdfpy and RViz load the result.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from artreg.interaction.joints.estimate import JointEstimate

__all__ = ["UrdfJoint", "to_urdf", "tree_urdf"]

Array = NDArray[np.float64]
_URDF_TYPES = {"rigid": "fixed", "revolute": "revolute", "prismatic": "prismatic"}


@dataclass(frozen=True)
class UrdfJoint:
    """One joint of a URDF tree: `child` hangs from `parent` by `estimate`.

    Attributes
    ----------
    parent, child, name : str
        Link and joint names.
    estimate : JointEstimate
    part1_T_part2 : (4, 4) float64 or None
        The child's pose in the parent's frame at the reference frame; None: the estimate's
        own (:attr:`JointEstimate.reference`, on the fitted model).
    """

    parent: str
    child: str
    name: str
    estimate: JointEstimate
    part1_T_part2: Array | None = None


def _rpy(R: Array) -> Array:
    """URDF roll-pitch-yaw (R = Rz(yaw) Ry(pitch) Rx(roll))."""
    pitch = np.arctan2(-R[2, 0], np.hypot(R[0, 0], R[1, 0]))
    if np.hypot(R[0, 0], R[1, 0]) < 1e-9:  # gimbal lock: put all of the turn in roll
        return np.array([np.arctan2(-R[1, 2], R[1, 1]), pitch, 0.0])
    return np.array([np.arctan2(R[2, 1], R[2, 2]), pitch, np.arctan2(R[1, 0], R[0, 0])])


def _f(v: ArrayLike) -> str:
    return " ".join(f"{x:.9g}" for x in np.asarray(v, dtype=np.float64))


def _name(label: str, s: object) -> str:
    if not isinstance(s, str) or not s or any(c in s for c in "<>&\"' "):
        raise ValueError(f"{label} must be a non-empty XML-safe string without spaces, got {s!r}")
    return s


def _link(name: str) -> list[str]:
    # A small inertia: simulators (pybullet) treat a link without one as fixed or massless.
    return [
        f'  <link name="{name}">',
        "    <inertial>",
        '      <mass value="0.1"/>',
        '      <inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/>',
        "    </inertial>",
        "  </link>",
    ]


def _joint(j: UrdfJoint, effort: float, velocity: float) -> tuple[list[str], list[str]]:
    """The joint elements of `j` and the extra links they need."""
    est = j.estimate
    if not isinstance(est, JointEstimate):
        raise TypeError(f"estimate must be a JointEstimate, got {type(est).__name__}")
    ref = est.reference if j.part1_T_part2 is None else np.asarray(j.part1_T_part2, float)
    if ref.shape != (4, 4) or not np.all(np.isfinite(ref)):
        raise ValueError(f"part1_T_part2 must be a finite (4, 4) pose, got shape {ref.shape}")
    R = ref[:3, :3]
    kind = _URDF_TYPES[est.type]
    revolute = kind == "revolute"
    hinge_link = f"{j.child}_axis"
    xyz = est.pivot if revolute else ref[:3, 3]
    out = [
        f'  <joint name="{j.name}" type="{kind}">',
        f'    <parent link="{j.parent}"/>',
        f'    <child link="{hinge_link if revolute else j.child}"/>',
        f'    <origin xyz="{_f(xyz)}" rpy="{_f(_rpy(R))}"/>',
    ]
    if kind != "fixed":
        lo, hi = est.range
        out.append(f'    <axis xyz="{_f(R.T @ est.axis)}"/>')  # URDF axes are in the joint frame
        out.append(
            f'    <limit lower="{lo:.9g}" upper="{hi:.9g}" effort="{effort:.6g}" '
            f'velocity="{velocity:.6g}"/>'
        )
    out.append("  </joint>")
    links: list[str] = []
    if revolute:
        # The child part's frame from the joint frame: the pivot -> part 2 origin offset.
        offset = R.T @ (ref[:3, 3] - est.pivot)
        out += [
            f'  <joint name="{j.name}_offset" type="fixed">',
            f'    <parent link="{hinge_link}"/>',
            f'    <child link="{j.child}"/>',
            f'    <origin xyz="{_f(offset)}" rpy="0 0 0"/>',
            "  </joint>",
        ]
        links = _link(hinge_link)
    return out, links


def tree_urdf(
    joints: Sequence[UrdfJoint],
    root: str = "part0",
    robot: str = "artreg",
    effort: float = 10.0,
    velocity: float = 1.0,
) -> str:
    """A URDF ``<robot>`` of a kinematic tree: the root link and one link per joint's child.

    Parameters
    ----------
    joints : sequence of UrdfJoint
        Each child once; every parent the root or an earlier child.
    root, robot : str
        The root link's and the robot's names.
    effort, velocity : float
        URDF limit attributes (placeholders).

    Returns
    -------
    str
        The URDF document.
    """
    _name("root", root)
    _name("robot", robot)
    known = {root}
    links = _link(root)
    body: list[str] = []
    for j in joints:
        for label in ("parent", "child", "name"):
            _name(label, getattr(j, label))
        if j.parent not in known:
            raise ValueError(
                f"joint {j.name!r}: parent {j.parent!r} is not the root or an earlier child"
            )
        if j.child in known:
            raise ValueError(f"joint {j.name!r}: link {j.child!r} appears twice")
        known.add(j.child)
        elements, extra = _joint(j, effort, velocity)
        links += _link(j.child) + extra
        body += elements
    return "\n".join(
        ['<?xml version="1.0"?>', f'<robot name="{robot}">', *links, *body, "</robot>", ""]
    )


def to_urdf(
    estimate: JointEstimate,
    part1_T_part2: ArrayLike | None = None,
    parent: str = "part1",
    child: str = "part2",
    name: str = "joint",
    effort: float = 10.0,
    velocity: float = 1.0,
    robot: str = "artreg",
) -> str:
    """A URDF ``<robot>`` of two parts joined by an estimated joint.

    Parameters
    ----------
    estimate : JointEstimate
    part1_T_part2 : (4, 4) array_like, optional
        Part 2 in part 1's frame at the reference frame (the first pose given to
        :func:`~artreg.interaction.joints.estimate_joint`); default the estimate's
        :attr:`~JointEstimate.reference`, on the fitted model.
    parent, child, name : str
        URDF link and joint names.
    effort, velocity : float
        URDF limit attributes (not observable by pushing; defaults are placeholders).
    robot : str
        The robot's name.

    Returns
    -------
    str
        The URDF document; a rigid estimate gives a ``fixed`` joint.
    """
    if not isinstance(estimate, JointEstimate):
        raise TypeError(f"estimate must be a JointEstimate, got {type(estimate).__name__}")
    ref = None if part1_T_part2 is None else np.asarray(part1_T_part2, dtype=np.float64)
    joint = UrdfJoint(parent, child, name, estimate, ref)
    return tree_urdf([joint], root=parent, robot=robot, effort=effort, velocity=velocity)
