"""Two simulated arms: a Panda carrying the wrist camera, and a Panda with tactile fingers.

pybullet_data ships no UR5 or Robotiq gripper (docs/architecture.md), so the tactile arm of the
paper (UR5 + Robotiq 2F-140 with XELA / Contactile arrays) is a second Franka Panda whose
fingers are replaced at load time by flat 10 cm fingers opening to 14 cm (the 2F-140's
stroke), carrying a 3 x 5 cm pad with a 4 x 4 array (left) and a 4 x 6 array (right) at the
tips of their inner faces.
Both arms are position-controlled through pybullet's IK; Cartesian moves interpolate a
straight line (orientation slerped) and check a stop condition at every control tick.
"""

from __future__ import annotations

import functools
import xml.etree.ElementTree as ET
from collections import deque
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, Protocol

import numpy as np
import pybullet as p
import pybullet_data
from numpy.typing import NDArray

from artreg.robots.protocols import STOP_CONDITIONS, StopCondition
from artreg.robots.types import ArmState, Mesh, MoveResult, as_pose
from artreg.sim._geometry import pose_from_pq, pq_from_pose
from artreg.sim.tactile import SAMPLE_STEPS, PadGeometry, TactilePad

__all__ = ["HAND_T_CAMERA", "SimArm", "panda_urdf"]

_PANDA = Path(pybullet_data.getDataPath()) / "franka_panda"
#: Tucked joint configuration, clear of the workspace.
HOME = (0.0, -0.9, 0.0, -2.6, 0.0, 1.75, 0.785)
#: Base-joint offsets from HOME (rad) that :meth:`SimArm.move_free`'s IK restarts from.
IK_BASE_TURNS = (0.0, -0.6, 0.6, -1.2, 1.2)
#: Wrist camera mount on the camera arm's hand: 8 cm beside the fingers, looking along them.
HAND_T_CAMERA = np.array(
    [[1.0, 0.0, 0.0, 0.08], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.02], [0.0, 0.0, 0.0, 1.0]]
)
_FINGER_ORIGIN_Z = 0.0584  # finger joints' origin on the hand (panda.urdf)
# Tactile finger: a box 3 cm across (finger x), 1.2 cm thick (y), spanning z in _FINGER_Z of
# the finger frame; long enough that the hand clears 6 cm tall objects pushed at mid-height.
# The pad senses the lower 5 cm of its inner face (_PAD_Z).
_FINGER = (0.03, 0.012)
_FINGER_Z = (0.01, 0.11)
_PAD_Z = (0.06, 0.11)
_CONTROL_STEPS = 4  # physics steps per control tick (60 Hz at dt = 1/240)
_NO_WRENCH = np.zeros(6)
#: "contact_lost" fires after this many control ticks without pad contact (0.1 s).
CONTACT_LOST_TICKS = 6


def panda_urdf(folder: Path, tactile: bool) -> Path:
    """Write a Panda URDF with absolute mesh paths; `tactile` swaps in the pad fingers."""
    tree = ET.parse(_PANDA / "panda.urdf")
    root = tree.getroot()
    for mesh in root.iter("mesh"):
        # Draw the arm with its collision meshes: 3.5k triangles instead of 120k makes a
        # render with an arm in view ~4x faster, and what the camera sees is then exactly
        # the geometry ArmState.link_meshes reports for masking the robot out.
        name = mesh.get("filename", "").replace("package://", "").replace("/visual/", "/collision/")
        mesh.set("filename", str(_PANDA / Path(name).with_suffix(".obj")))
    if tactile:
        w, t = _FINGER
        length = _FINGER_Z[1] - _FINGER_Z[0]
        z = sum(_FINGER_Z) / 2
        for link in root.iter("link"):
            side = {"panda_leftfinger": 1.0, "panda_rightfinger": -1.0}.get(link.get("name", ""))
            if side is None:
                continue
            for child in list(link):
                if child.tag in ("visual", "collision", "inertial"):
                    link.remove(child)
            # The inner face sits on the finger joint's plane: opening = q_left + q_right.
            xyz = f"0 {side * t / 2} {z}"
            box = f'<geometry><box size="{w} {t} {length}"/></geometry>'
            link.append(ET.fromstring(f'<collision><origin xyz="{xyz}"/>{box}</collision>'))
            link.append(
                ET.fromstring(
                    f'<visual><origin xyz="{xyz}"/>{box}<material name="pad">'
                    '<color rgba="0.15 0.15 0.15 1"/></material></visual>'
                )
            )
            link.append(
                ET.fromstring(
                    f'<inertial><origin xyz="{xyz}"/><mass value="0.05"/><inertia ixx="1e-5" '
                    'ixy="0" ixz="0" iyy="1e-5" iyz="0" izz="1e-5"/></inertial>'
                )
            )
        for joint in root.iter("joint"):
            if joint.get("name", "").startswith("panda_finger_joint"):
                limit = joint.find("limit")
                assert limit is not None
                limit.set("upper", "0.07")
                limit.set("effort", "40")
                mimic = joint.find("mimic")
                if mimic is not None:
                    joint.remove(mimic)
            if joint.get("name") == "panda_grasptarget_hand":
                origin = joint.find("origin")
                assert origin is not None
                origin.set("xyz", f"0 0 {_FINGER_ORIGIN_Z + sum(_PAD_Z) / 2}")
    path = folder / ("panda_tactile.urdf" if tactile else "panda.urdf")
    tree.write(path)
    return path


@functools.lru_cache(maxsize=64)
def _read_obj(path: str) -> Mesh:
    """Vertices and (fan-triangulated) faces of a Wavefront OBJ file."""
    verts: list[list[float]] = []
    faces: list[list[int]] = []
    with open(path) as fh:
        for line in fh:
            if line.startswith("v "):
                verts.append([float(x) for x in line.split()[1:4]])
            elif line.startswith("f "):
                idx = [int(tok.split("/")[0]) for tok in line.split()[1:]]
                idx = [i - 1 if i > 0 else len(verts) + i for i in idx]
                faces.extend([idx[0], idx[k], idx[k + 1]] for k in range(1, len(idx) - 1))
    return Mesh(np.array(verts, float).reshape(-1, 3), np.array(faces, np.int64).reshape(-1, 3))


def _box_mesh(extents: NDArray[np.float64]) -> Mesh:
    corners = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float)
    faces = [[0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5], [0, 4, 5], [0, 5, 1]]
    faces += [[2, 3, 7], [2, 7, 6], [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3]]
    return Mesh(corners * np.asarray(extents) / 2, np.array(faces, np.int64))


def _slerp(q0: NDArray[np.float64], q1: NDArray[np.float64], s: float) -> list[float]:
    dot = float(np.dot(q0, q1))
    if dot < 0:
        q1, dot = -q1, -dot
    if dot > 0.9995:
        q = q0 + s * (q1 - q0)
    else:
        theta = np.arccos(dot)
        q = (np.sin((1 - s) * theta) * q0 + np.sin(s * theta) * q1) / np.sin(theta)
    return (q / np.linalg.norm(q)).tolist()


class Physics(Protocol):
    """What an arm needs of the world it is in: its pybullet client and its clock (the
    :class:`~artreg.sim.World` is one)."""

    client: int
    time: float
    time_step: float

    def step_n(self, n: int) -> None:
        """Step the physics `n` times."""
        ...

    def step(self, seconds: float) -> None:
        """Step the physics for `seconds`."""
        ...


class SimArm:
    """A position-controlled Panda in a ``World`` (implements ``artreg.robots.Arm``).

    Parameters
    ----------
    world : Physics
        The World it is in.
    name : str
        "camera" or "tactile".
    urdf : Path
    world_T_base : (4, 4) float
    pads : bool
        Build the two tactile pads on the fingers.
    """

    def __init__(
        self, world: Physics, name: str, urdf: Path, world_T_base: NDArray[np.float64], pads: bool
    ) -> None:
        self.world, self.name, self.client = world, name, world.client
        pos, orn = pq_from_pose(world_T_base)
        self.body_id = p.loadURDF(
            str(urdf),
            pos,
            orn,
            useFixedBase=True,
            flags=p.URDF_USE_INERTIA_FROM_FILE,
            physicsClientId=self.client,
        )
        info = {
            p.getJointInfo(self.body_id, j, physicsClientId=self.client)[1].decode(): j
            for j in range(p.getNumJoints(self.body_id, physicsClientId=self.client))
        }
        self.arm_joints = [info[f"panda_joint{k}"] for k in range(1, 8)]
        self.finger_joints = [info["panda_finger_joint1"], info["panda_finger_joint2"]]
        self.hand_link = info["panda_hand_joint"]
        self.ee_link = info["panda_grasptarget_hand"]
        j_info = [
            p.getJointInfo(self.body_id, j, physicsClientId=self.client) for j in self.arm_joints
        ]
        self._lower = [i[8] for i in j_info]
        self._upper = [i[9] for i in j_info]
        self._efforts = [i[10] for i in j_info]
        self.finger_max = p.getJointInfo(
            self.body_id, self.finger_joints[0], physicsClientId=self.client
        )[9]
        self._dofs = [
            j
            for j in range(p.getNumJoints(self.body_id, physicsClientId=self.client))
            if p.getJointInfo(self.body_id, j, physicsClientId=self.client)[2] != p.JOINT_FIXED
        ]
        self._finger_force = 20.0
        self._wrenches: deque[NDArray[np.float64]] = deque(maxlen=SAMPLE_STEPS)
        self.pads: list[TactilePad] = []
        if pads:
            self._build_pads()
        for link in range(-1, p.getNumJoints(self.body_id, physicsClientId=self.client)):
            p.changeDynamics(self.body_id, link, lateralFriction=1.0, physicsClientId=self.client)
        self.reset_joints(HOME, gripper=self.finger_max)

    def _build_pads(self) -> None:
        """4 x 4 on the left finger, 4 x 6 on the right, on the inner faces."""
        z = sum(_PAD_Z) / 2
        across, along = _FINGER[0], _PAD_Z[1] - _PAD_Z[0]
        for joint, side, grid in (
            (self.finger_joints[0], 1.0, (4, 4)),
            (self.finger_joints[1], -1.0, (6, 4)),
        ):
            geometry = PadGeometry(
                centre=(0.0, 0.0, z),
                normal=(0.0, -side, 0.0),
                axis1=(0.0, 0.0, 1.0),
                shape=grid,
                size=(along, across),
            )
            pad = TactilePad(
                self.client,
                self.body_id,
                joint,
                geometry,
                clock=lambda: self.world.time,
                name="left" if side > 0 else "right",
            )
            self.pads.append(pad)
            p.changeDynamics(
                self.body_id,
                joint,
                lateralFriction=1.0,
                spinningFriction=0.002,
                frictionAnchor=True,
                physicsClientId=self.client,
            )

    # --- state -------------------------------------------------------------------------------

    def joint_positions(self) -> NDArray[np.float64]:
        """Seven arm joints then two finger joints."""
        states = p.getJointStates(
            self.body_id, self.arm_joints + self.finger_joints, physicsClientId=self.client
        )
        return np.array([s[0] for s in states])

    def gripper_width(self) -> float:
        """Distance between the finger joints' planes (metres; the pad gap on the tactile arm)."""
        return float(self.joint_positions()[7:].sum())

    def link_pose(self, link: int) -> NDArray[np.float64]:
        """World pose of a link's URDF frame."""
        s = p.getLinkState(
            self.body_id, link, computeForwardKinematics=1, physicsClientId=self.client
        )
        return pose_from_pq(s[4], s[5])

    def ee_pose(self) -> NDArray[np.float64]:
        """``world_T_ee``: tool frame between the fingertips (pad centres on the tactile arm)."""
        return self.link_pose(self.ee_link)

    def joint_torques(self) -> NDArray[np.float64]:
        """Motor torques (N m; N for the fingers) applied in the last step, arm then fingers."""
        states = p.getJointStates(
            self.body_id, self.arm_joints + self.finger_joints, physicsClientId=self.client
        )
        return np.array([s[3] for s in states])

    def state(self) -> ArmState:
        """Joint positions, collision-frame poses and posed collision meshes of every link."""
        poses, meshes = [], []
        for shape in self._shapes:
            link, T_local, mesh = shape
            if link == -1:
                pos, orn = p.getBasePositionAndOrientation(
                    self.body_id, physicsClientId=self.client
                )
            else:
                s = p.getLinkState(
                    self.body_id, link, computeForwardKinematics=1, physicsClientId=self.client
                )
                pos, orn = s[0], s[1]
            T = pose_from_pq(pos, orn) @ T_local  # shape frames are relative to the inertial frame
            poses.append(T)
            meshes.append(mesh.transformed(T))
        return ArmState(self.name, self.joint_positions(), poses, meshes, self.ee_pose())

    @functools.cached_property
    def _shapes(self) -> list[tuple[int, NDArray[np.float64], Mesh]]:
        out = []
        for link in range(-1, p.getNumJoints(self.body_id, physicsClientId=self.client)):
            for s in p.getCollisionShapeData(self.body_id, link, physicsClientId=self.client):
                kind, dims, fname = s[2], np.asarray(s[3], float), s[4]
                if kind == p.GEOM_MESH:
                    m = _read_obj(fname.decode() if isinstance(fname, bytes) else fname)
                    mesh = Mesh(m.vertices * dims, m.faces)
                elif kind == p.GEOM_BOX:
                    mesh = _box_mesh(dims)
                else:
                    continue
                out.append((link, pose_from_pq(s[5], s[6]), mesh))
        return out

    # --- motion ------------------------------------------------------------------------------

    def _ik(self, world_T_ee: NDArray[np.float64], link: int | None = None) -> list[float]:
        pos, orn = pq_from_pose(world_T_ee)
        q = p.calculateInverseKinematics(
            self.body_id,
            self.ee_link if link is None else link,
            pos,
            orn,
            maxNumIterations=100,
            residualThreshold=1e-6,
            physicsClientId=self.client,
        )
        arm_dofs = [self._dofs.index(j) for j in self.arm_joints]
        return [
            float(np.clip(q[k], lo, hi))
            for k, lo, hi in zip(arm_dofs, self._lower, self._upper, strict=True)
        ]

    def _command(self, q_arm: list[float]) -> None:
        p.setJointMotorControlArray(
            self.body_id,
            self.arm_joints,
            p.POSITION_CONTROL,
            targetPositions=q_arm,
            forces=self._efforts,
            positionGains=[0.3] * 7,
            physicsClientId=self.client,
        )

    def reset_joints(
        self, q_arm: tuple[float, ...] | list[float], gripper: float | None = None
    ) -> None:
        """Teleport the arm joints (and optionally the finger joints) and hold them there."""
        for j, q in zip(self.arm_joints, q_arm, strict=True):
            p.resetJointState(self.body_id, j, q, 0.0, physicsClientId=self.client)
        self._command(list(q_arm))
        if gripper is not None:
            for j in self.finger_joints:
                p.resetJointState(
                    self.body_id,
                    j,
                    gripper,
                    0.0,
                    physicsClientId=self.client,
                )
            self._command_fingers(gripper, self._finger_force)

    def teleport(
        self, world_T_target: NDArray[np.float64], link: int | None = None, tol: float = 1e-4
    ) -> bool:
        """Put `link` (default the tool frame) at a pose by iterated IK; True within `tol` m."""
        T = as_pose(world_T_target, "world_T_target")
        link = self.ee_link if link is None else link
        for _ in range(30):
            q = self._ik(T, link)
            self.reset_joints(q)
            err = np.linalg.norm(self.link_pose(link)[:3, 3] - T[:3, 3])
            if err < tol:
                return True
        return False

    def pad_pose(
        self, point: NDArray[np.float64], direction: NDArray[np.float64], pad: int = 0
    ) -> NDArray[np.float64]:
        """Tool pose putting pad `pad`'s face centre at `point`, facing `direction`.

        The fingers point down and keep their current opening, so with the gripper open the
        fingers straddle what the pad pushes (the pads sit on the fingers' inner faces).

        Parameters
        ----------
        point : (3,) float
            Where the pad's face centre goes, world frame.
        direction : (3,) float
            Horizontal push direction: the pad's outward normal.
        pad : int
            Index into ``self.pads`` (0 = left, 4 x 4; 1 = right, 4 x 6).

        Returns
        -------
        (4, 4) float64
            ``world_T_ee`` to pass to `move_linear` or `teleport`.
        """
        if not self.pads:
            raise ValueError(f"arm {self.name!r} has no tactile pads")
        d = np.asarray(direction, dtype=np.float64).ravel()
        pt = np.asarray(point, dtype=np.float64).ravel()
        if d.shape != (3,) or pt.shape != (3,) or not np.all(np.isfinite(np.r_[d, pt])):
            raise ValueError("point and direction must be finite 3-vectors")
        d = d - d[2] * np.array([0.0, 0.0, 1.0])
        if not np.linalg.norm(d) > 1e-9:
            raise ValueError("direction must have a horizontal component")
        d /= np.linalg.norm(d)
        down = np.array([0.0, 0.0, -1.0])
        goal = np.eye(4)
        goal[:3, :3] = np.column_stack([d, down, np.cross(d, down)])
        goal[:3, 3] = pt
        ee_T_pad = np.linalg.inv(self.ee_pose()) @ self.pads[pad].world_T_pad()
        return goal @ np.linalg.inv(ee_T_pad)

    def reachable(self, world_T_ee: NDArray[np.float64], tol: float = 1e-3) -> bool:
        """Whether IK puts the tool at `world_T_ee` within `tol` m; the arm is left as it was."""
        return self._ik_solution(world_T_ee, tol) is not None

    def _ik_solution(self, world_T_ee: NDArray[np.float64], tol: float) -> NDArray | None:
        """Arm joints putting the tool at `world_T_ee` within `tol` m (iterated IK), or None;
        the arm is left as it was.

        pybullet's IK is local: from a configuration far from any solution (a wrist at its
        limit after an action), its clipped iterations stall, and a pose well within reach
        reads unreachable. The search starts from the arm's joints now, then from
        :data:`HOME` with the base joint turned by each of :data:`IK_BASE_TURNS` (a planner's
        restarts; deterministic, so a trial replays).
        """
        q = self.joint_positions()
        try:
            if self.teleport(world_T_ee, tol=tol):
                return self.joint_positions()[:7]
            for turn in IK_BASE_TURNS:
                self.reset_joints([HOME[0] + turn, *HOME[1:]])
                if self.teleport(world_T_ee, tol=tol):
                    return self.joint_positions()[:7]
            return None
        finally:
            self.reset_joints(q[:7].tolist())
            for j, qj in zip(self.finger_joints, q[7:], strict=True):
                p.resetJointState(self.body_id, j, float(qj), 0.0, physicsClientId=self.client)

    def move_free(
        self, world_T_ee_target: NDArray[np.float64], speed: float = 0.6, tol: float = 2e-3
    ) -> MoveResult:
        """A free-space move: joint-space interpolation to an IK solution of the target.

        For travel to and from actions, where a straight tool line from a far pose (the
        camera arm's view) runs at the edge of the reach or through a reconfiguration the
        per-tick IK of :meth:`move_linear` cannot follow. Stops at any contact of the arm.

        Parameters
        ----------
        world_T_ee_target : (4, 4) float
        speed : float
            Largest joint speed, rad/s.
        tol : float
            The IK solution must put the tool within this many metres of the target, or the
            arm does not move (``stopped_by="unreachable"``).

        Returns
        -------
        MoveResult
        """
        target = as_pose(world_T_ee_target, "world_T_ee_target")
        if not (isinstance(speed, (int, float)) and 0 < speed <= 2.0):
            raise ValueError(f"speed must be in (0, 2] rad/s, got {speed!r}")
        start, t0 = self.ee_pose(), self.world.time
        q = self.joint_positions()[:7]
        goal = self._ik_solution(target, tol)
        if goal is None:
            return MoveResult(False, "unreachable", start, 0.0, 0.0)
        stopped = None
        dt = _CONTROL_STEPS * self.world.time_step
        n = max(1, int(np.ceil(np.max(np.abs(goal - q)) / speed / dt)))
        for k in range(1, n + 1):
            self._command(list(q + (goal - q) * k / n))
            self.world.step_n(_CONTROL_STEPS)
            if self.contacts():
                stopped = "unexpected_contact"
                break
        return self._end_move(target, start, t0, stopped, tol)

    def _end_move(
        self,
        target: NDArray[np.float64],
        start: NDArray[np.float64],
        t0: float,
        stopped: str | None,
        tol: float = 2e-3,
    ) -> MoveResult:
        """Settle on the target (or hold where a stop left the arm); the move's result."""
        if stopped is None:
            for _ in range(60):  # settle on the final target
                if np.linalg.norm(self.ee_pose()[:3, 3] - target[:3, 3]) < 5e-4:
                    break
                self.world.step_n(_CONTROL_STEPS)
        else:
            self._command(self.joint_positions()[:7].tolist())
        end = self.ee_pose()
        reached = stopped is None and bool(np.linalg.norm(end[:3, 3] - target[:3, 3]) < tol)
        return MoveResult(
            reached=reached,
            stopped_by=stopped,
            world_T_ee=end,
            distance=float(np.linalg.norm(end[:3, 3] - start[:3, 3])),
            duration=self.world.time - t0,
        )

    def move_linear(
        self,
        world_T_ee_target: NDArray[np.float64],
        speed: float = 0.05,
        stop: StopCondition | None = None,
    ) -> MoveResult:
        """Move the tool frame along a straight line to the target at `speed` m/s.

        Parameters
        ----------
        world_T_ee_target : (4, 4) float
        speed : float
            Linear speed, m/s (rotation at up to 0.5 rad/s).
        stop : "contact_lost", "unexpected_contact", callable(arm) -> bool, or None
            Checked every control tick (60 Hz); the arm stops where it is when it fires.

        Returns
        -------
        MoveResult
        """
        target = as_pose(world_T_ee_target, "world_T_ee_target")
        if not (isinstance(speed, (int, float)) and 0 < speed <= 1.0):
            raise ValueError(f"speed must be in (0, 1] m/s, got {speed!r}")
        check = self._stop_check(stop)
        start = self.ee_pose()
        t0 = self.world.time
        dist = float(np.linalg.norm(target[:3, 3] - start[:3, 3]))
        rot = start[:3, :3].T @ target[:3, :3]
        angle = float(np.arccos(np.clip((np.trace(rot) - 1) / 2, -1, 1)))
        dt = _CONTROL_STEPS * self.world.time_step
        n = max(1, int(np.ceil(max(dist / speed, angle / 0.5) / dt)))
        q0 = np.array(pq_from_pose(start)[1])
        q1 = np.array(pq_from_pose(target)[1])
        stopped = None
        for k in range(1, n + 1):
            s = k / n
            T = pose_from_pq((1 - s) * start[:3, 3] + s * target[:3, 3], _slerp(q0, q1, s))
            self._command(self._ik(T))
            self.world.step_n(_CONTROL_STEPS)
            if check is not None and check():
                stopped = stop if isinstance(stop, str) else getattr(stop, "__name__", "callable")
                break
        return self._end_move(target, start, t0, stopped)

    def _stop_check(self, stop: StopCondition | None) -> Callable[[], bool] | None:
        if stop is None:
            return None
        if callable(stop):
            return lambda: bool(stop(self))
        if stop not in STOP_CONDITIONS:
            raise ValueError(f"stop must be one of {STOP_CONDITIONS} or a callable, got {stop!r}")
        if stop == "contact_lost":
            if not self.pads:
                raise ValueError(f"arm {self.name!r} has no tactile pads for 'contact_lost'")
            misses = [0]

            def lost() -> bool:
                # A pushed object slides ahead of the pad between pybullet's contact impulses
                # (a light one for up to a few ticks): only a gap of CONTACT_LOST_TICKS counts.
                touching = any(pad.read().in_contact for pad in self.pads)
                misses[0] = 0 if touching else misses[0] + 1
                return misses[0] >= CONTACT_LOST_TICKS

            return lost
        return lambda: bool(self.contacts())

    def contacts(self) -> list[tuple[int, int, int]]:
        """(own link, other body, other link) of every contact the arm has now."""
        cps = p.getContactPoints(bodyA=self.body_id, physicsClientId=self.client)
        return sorted({(cp[3], cp[2], cp[4]) for cp in cps})

    # --- gripper -----------------------------------------------------------------------------

    def _command_finger(self, joint: int, target: float, force: float, velocity: float) -> None:
        p.setJointMotorControl2(
            self.body_id,
            joint,
            p.POSITION_CONTROL,
            targetPosition=target,
            force=force,
            maxVelocity=velocity,
            physicsClientId=self.client,
        )

    def _command_fingers(self, each: float, force: float, velocity: float = 0.1) -> None:
        for j in self.finger_joints:
            self._command_finger(j, each, force, velocity)

    def open_gripper(self) -> None:
        """Open the fingers fully (up to 1.5 s of simulated time)."""
        self._command_fingers(self.finger_max, self._finger_force)
        for _ in range(90):
            self.world.step_n(_CONTROL_STEPS)
            if self.joint_positions()[7:].min() > self.finger_max - 1e-3:
                break

    def _fingers_touch(self) -> list[bool]:
        if self.pads:
            return [pad.read().in_contact for pad in self.pads]
        return [
            bool(p.getContactPoints(bodyA=self.body_id, linkIndexA=j, physicsClientId=self.client))
            for j in self.finger_joints
        ]

    def close_until_contact(self, max_force: float = 10.0, timeout: float = 3.0) -> bool:
        """Close slowly until both fingers touch, then grip with `max_force` N per finger.

        Like an adaptive gripper, a finger that touches first waits for the other, so the
        grasp does not shove the object sideways.

        Returns
        -------
        bool
            Both fingers (pads) are in contact.
        """
        if not (isinstance(max_force, (int, float)) and 0 < max_force <= 100):
            raise ValueError(f"max_force must be in (0, 100] N, got {max_force!r}")
        self._finger_force = float(max_force)
        t_end = self.world.time + timeout
        touching = [False, False]
        while self.world.time < t_end and not all(touching):
            q = self.joint_positions()[7:]
            for j, qj, done in zip(self.finger_joints, q, touching, strict=True):
                target = float(qj) if done else 0.0
                self._command_finger(j, target, max_force, velocity=0.05)
            self.world.step_n(_CONTROL_STEPS)
            touching = [a or b for a, b in zip(touching, self._fingers_touch(), strict=True)]
            if self.gripper_width() < 1e-3:
                return False
        self._command_fingers(0.0, max_force, velocity=0.05)
        self.world.step(0.25)  # let the grip force build up and settle
        return all(self._fingers_touch())

    def hold(self, force_n: float, max_travel: float = 0.03, timeout: float = 3.0) -> bool:
        """Press along the tool z axis until the contact force is `force_n` N, then stay.

        An admittance loop: each control tick moves the tool by 0.25 mm until it touches,
        then by a step proportional to the force error, until the force has stayed within
        0.5 N of the target for 0.1 s.

        Returns
        -------
        bool
            The force was reached within `max_travel` metres and `timeout` seconds.
        """
        if not (isinstance(force_n, (int, float)) and 0 < force_n <= 100):
            raise ValueError(f"force_n must be in (0, 100] N, got {force_n!r}")
        T = self.ee_pose()
        axis = T[:3, 2]
        start = T[:3, 3].copy()
        t_end = self.world.time + timeout
        settled = 0
        while self.world.time < t_end and settled < 6:
            force = -float(self.wrench()[:3] @ axis)  # pressing reads as a force against axis
            error = force_n - force
            settled = settled + 1 if abs(error) < 0.5 else 0
            # Free space: approach at full step. In contact the arm is stiff (~40 N/mm): a
            # small gain keeps the loop stable.
            step = 2.5e-4 if force < 0.1 else float(np.clip(1.5e-5 * error, -2.5e-4, 2.5e-4))
            T[:3, 3] += step * axis
            if np.linalg.norm(T[:3, 3] - start) > max_travel:
                return False
            self._command(self._ik(T))
            self.world.step_n(_CONTROL_STEPS)
        return settled >= 6

    def sample(self) -> None:
        """Record the sensors for the step just simulated (``World`` calls this)."""
        # One contact query per step serves the wrist sensor and both pads; most steps of a
        # free move have no contacts at all and cost just this query.
        cps = p.getContactPoints(bodyA=self.body_id, physicsClientId=self.client)
        self._wrenches.append(self._wrench_now(cps) if cps else _NO_WRENCH)
        for pad in self.pads:
            pad.sample(cps)

    def wrench(self) -> NDArray[np.float64]:
        """Contact wrench on the hand and fingers: (force N, torque N m about the tool origin).

        An ideal, gravity-compensated wrist force-torque sensor: the sum of every contact
        force the environment exerts on the hand and finger links, in the world frame,
        averaged over the last ``SAMPLE_STEPS`` physics steps (as the pads are).
        """
        return np.mean(self._wrenches, axis=0) if self._wrenches else self._wrench_now()

    def _wrench_now(self, cps: Sequence[tuple[Any, ...]] | None = None) -> NDArray[np.float64]:
        if cps is None:
            cps = p.getContactPoints(bodyA=self.body_id, physicsClientId=self.client)
        links = {self.hand_link, *self.finger_joints}
        mine = [
            (*cp[5], *cp[7], cp[9], cp[10], *cp[11], cp[12], *cp[13])
            for cp in cps
            if cp[3] in links
        ]
        if not mine:
            return _NO_WRENCH
        c = np.array(mine)
        # Same sign convention as the pads (artreg.sim.tactile): friction acts on B.
        f = c[:, 6:7] * c[:, 3:6] - c[:, 7:8] * c[:, 8:11] - c[:, 11:12] * c[:, 12:15]
        arm = c[:, 0:3] - self.ee_pose()[:3, 3]
        return np.concatenate([f.sum(axis=0), np.cross(arm, f).sum(axis=0)])
