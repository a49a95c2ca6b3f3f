"""Ground-truth access to one simulated object: link poses, joints, meshes."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import pybullet as p
from numpy.typing import NDArray

from artreg.robots.types import Mesh, as_pose
from artreg.sim._geometry import pose_from_pq, pq_from_pose
from artreg.sim.objects import ObjectSpec, PairSpec

__all__ = ["JointInfo", "SimObject"]

_TYPES = {p.JOINT_REVOLUTE: "revolute", p.JOINT_PRISMATIC: "prismatic", p.JOINT_FIXED: "fixed"}


@dataclass(frozen=True)
class JointInfo:
    """One joint of a simulated object, at the current state.

    Attributes
    ----------
    index : int
        pybullet joint index (= the child link index).
    name : str
    type : {"revolute", "prismatic", "fixed", "other"}
    axis : (3,) float64
        Unit axis in the world frame (zeros for fixed joints).
    origin : (3,) float64
        A point on the axis, world frame (the child link frame's origin).
    lower, upper : float
        Limits (rad or m); lower > upper means none.
    parent : int
        Parent link index (-1 = base).
    """

    index: int
    name: str
    type: str
    axis: NDArray[np.float64]
    origin: NDArray[np.float64]
    lower: float
    upper: float
    parent: int


class SimObject:
    """A body in a ``World``; all poses are ground truth from the simulator.

    Link index -1 is the base, as in pybullet; poses are URDF link frames (not pybullet's
    centre-of-mass frames).
    """

    def __init__(
        self,
        client: int,
        body_id: int,
        name: str,
        spec: ObjectSpec | PairSpec | None = None,
        meshes: Mapping[int, Mesh] | None = None,
    ) -> None:
        self.client = client
        self.body_id = body_id
        self.name = name
        self.spec = spec
        self._meshes = dict(meshes or {})
        self.num_links = p.getNumJoints(body_id, physicsClientId=client)
        info = [p.getJointInfo(body_id, j, physicsClientId=client) for j in range(self.num_links)]
        self._info = info
        self.movable = [i[0] for i in info if i[2] in (p.JOINT_REVOLUTE, p.JOINT_PRISMATIC)]
        dyn = p.getDynamicsInfo(body_id, -1, physicsClientId=client)
        self._base_T_inertial = pose_from_pq(dyn[3], dyn[4])

    def __repr__(self) -> str:
        return f"SimObject({self.name!r}, body_id={self.body_id}, links={self.link_indices})"

    @property
    def link_indices(self) -> list[int]:
        """[-1, 0, 1, ...]: the base and every link."""
        return [-1, *range(self.num_links)]

    @property
    def link_names(self) -> dict[int, str]:
        """Link index -> URDF link name."""
        base = p.getBodyInfo(self.body_id, physicsClientId=self.client)[0].decode()
        return {-1: base, **{i[0]: i[12].decode() for i in self._info}}

    def base_pose(self) -> NDArray[np.float64]:
        """``world_T_base`` (URDF frame of link -1)."""
        pos, orn = p.getBasePositionAndOrientation(self.body_id, physicsClientId=self.client)
        return pose_from_pq(pos, orn) @ np.linalg.inv(self._base_T_inertial)

    def set_pose(self, world_T_base: NDArray[np.float64]) -> None:
        """Teleport the base to `world_T_base` (velocities are zeroed)."""
        T = as_pose(world_T_base, "world_T_base") @ self._base_T_inertial
        pos, orn = pq_from_pose(T)
        p.resetBasePositionAndOrientation(self.body_id, pos, orn, physicsClientId=self.client)
        p.resetBaseVelocity(self.body_id, [0, 0, 0], [0, 0, 0], physicsClientId=self.client)

    def link_poses(self) -> dict[int, NDArray[np.float64]]:
        """Ground-truth ``world_T_link`` of every link, keyed by link index (-1 = base)."""
        poses = {-1: self.base_pose()}
        if self.num_links:
            states = p.getLinkStates(
                self.body_id,
                list(range(self.num_links)),
                computeForwardKinematics=1,
                physicsClientId=self.client,
            )
            for j, s in enumerate(states):
                poses[j] = pose_from_pq(s[4], s[5])
        return poses

    def joint_positions(self) -> NDArray[np.float64]:
        """Positions of the movable joints, in the order of ``self.movable``."""
        if not self.movable:  # pybullet answers an empty query with None
            return np.zeros(0)
        states = p.getJointStates(self.body_id, self.movable, physicsClientId=self.client)
        return np.array([s[0] for s in states], dtype=np.float64)

    def set_joint_positions(self, positions: Sequence[float] | Mapping[int, float]) -> None:
        """Teleport joints: a sequence for all movable joints, or {joint index: value}."""
        if isinstance(positions, Mapping):
            items = dict(positions)
            bad = set(items) - set(self.movable)
            if bad:
                raise ValueError(f"positions names non-movable joints {sorted(bad)}")
        else:
            values = np.asarray(positions, dtype=np.float64).ravel()
            if values.shape != (len(self.movable),):
                n = len(self.movable)
                raise ValueError(f"positions must have {n} values, got {values.size}")
            items = dict(zip(self.movable, values.tolist(), strict=True))
        for j, q in items.items():
            if not np.isfinite(q):
                raise ValueError(f"positions[{j}] must be finite")
            p.resetJointState(self.body_id, j, float(q), 0.0, physicsClientId=self.client)

    def joint_info(self) -> list[JointInfo]:
        """Every joint, with its axis and a point on it in the world frame at the current state."""
        poses = self.link_poses()
        out = []
        for i in self._info:
            j, kind = i[0], _TYPES.get(i[2], "other")
            T = poses[j]
            axis = np.zeros(3) if kind == "fixed" else T[:3, :3] @ np.asarray(i[13], float)
            out.append(JointInfo(j, i[1].decode(), kind, axis, T[:3, 3].copy(), i[8], i[9], i[16]))
        return out

    def link_meshes(self) -> dict[int, Mesh]:
        """World-frame meshes of each link at the current state (generated objects only)."""
        if not self._meshes:
            raise ValueError(f"{self.name!r} has no meshes: only generated objects carry them")
        poses = self.link_poses()
        return {k: m.transformed(poses[k]) for k, m in self._meshes.items()}
