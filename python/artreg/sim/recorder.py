"""Record the simulation: frames with the arms' joints, the pads and the ground truth.

:class:`SimRecorder` captures a :class:`~artreg.recording.RecordedFrame` from a ``World``
(the camera frame, every arm's joint positions, every tactile pad, the simulator's link poses
and masks) and hands it to its sinks: a :class:`~artreg.recording.RecordingWriter` folder
and / or an :class:`artreg.ros.BagWriter` bag. The frame is also returned, so a caller can
track it live and compare with a replay of the same frames.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from typing import Any, Protocol

import numpy as np

from artreg.recording.frame import RecordedFrame

__all__ = ["FrameSink", "SimRecorder", "push_scene"]


def _orthonormal(T: Any) -> Any:
    """`T` with its rotation made exactly orthonormal.

    pybullet's rotations (link poses, the wrist camera) are orthonormal to ~1e-7 only; a bag
    stores rotations as quaternions, which would make them orthonormal on replay and move
    every back-projected point by ~1e-7 m. Recording the orthonormal pose keeps the live run
    and every replay on the same numbers.
    """
    U, _, Vt = np.linalg.svd(T[:3, :3])
    P = np.array(T, dtype=np.float64)
    P[:3, :3] = U @ Vt
    return P


class FrameSink(Protocol):
    """Anything frames can be written to (``RecordingWriter``, ``BagWriter``)."""

    def write(self, frame: RecordedFrame) -> Any: ...


class SimRecorder:
    """Captures recorded frames from a simulated world.

    Parameters
    ----------
    world : artreg.sim.World
    sinks : sequence of FrameSink
        Each captured frame is written to every sink.
    camera : SimCamera, optional
        Default ``world.camera``.
    ground_truth : bool
        Store the simulator's link poses (``"<body id>:<link>"``) and masks with each frame.
    robot_mask : bool
        Store the arms' pixels (from the simulator's body ids) as ``robot_mask``, so that
        tracking, live or on replay, leaves the arms out. A robot's recorder would take them
        from its posed link meshes (``artreg.perception.robot_points_mask``).
    """

    def __init__(
        self,
        world: Any,
        sinks: Sequence[FrameSink] = (),
        camera: Any = None,
        ground_truth: bool = True,
        robot_mask: bool = True,
    ) -> None:
        self.world = world
        self.camera = camera if camera is not None else world.camera
        self.sinks = list(sinks)
        for i, s in enumerate(self.sinks):
            if not callable(getattr(s, "write", None)):
                raise TypeError(f"sinks[{i}] has no write(frame) method")
        self.ground_truth = bool(ground_truth)
        self.robot_mask = bool(robot_mask)
        self.frames = 0

    def capture(self) -> RecordedFrame:
        """Capture one frame, write it to every sink and return it."""
        img, truth = self.camera.capture_with_truth()
        names: list[str] = []
        positions = []
        for arm_name, arm in self.world.arms.items():
            q = np.asarray(arm.joint_positions(), dtype=np.float64)
            joints = [f"panda_joint{k}" for k in range(1, 8)]
            joints += [f"panda_finger_joint{k}" for k in range(1, len(q) - 6)]
            names += [f"{arm_name}/{j}" for j in joints[: len(q)]]
            positions.append(q)
        gt = {}
        if self.ground_truth:
            for obj in self.world.objects:
                for link, T in obj.link_poses().items():
                    gt[f"{obj.body_id}:{link}"] = _orthonormal(T)
        pads = list(self.world.tactile)
        arms = list(self.world.arm_body_ids.values())
        on_robot = np.isin(truth.object_ids, arms) if self.robot_mask and arms else None
        frame = RecordedFrame(
            timestamp=img.timestamp,
            world_T_camera=_orthonormal(img.world_T_camera),
            intrinsics=img.intrinsics,
            rgb=img.rgb,
            depth=img.depth,
            tactile=tuple(pad.read() for pad in pads),
            tactile_names=tuple(getattr(pad, "name", f"pad{i}") for i, pad in enumerate(pads)),
            joint_names=tuple(names),
            joint_positions=np.concatenate(positions) if positions else np.zeros(0),
            ground_truth=gt,
            object_ids=truth.object_ids if self.ground_truth else None,
            link_ids=truth.link_ids if self.ground_truth else None,
            robot_mask=on_robot,
            index=self.frames,
        )
        for sink in self.sinks:
            sink.write(frame)
        self.frames += 1
        return frame


def push_scene(
    sinks: Sequence[FrameSink] = (),
    frames: int = 6,
    seed: int = 0,
    step: float = 0.012,
    face: str = "side",
) -> Iterator[tuple[RecordedFrame, int]]:
    """A short seeded run to record: the tactile arm pushes a cuboid beside a still cube.

    A red 12 x 7 x 5 cm cuboid is pushed, `step` metres a frame, beside a blue 6 cm cube,
    seen by the wrist camera at half resolution with the pushing arm in view (the recorder
    masks it). For trying the recording tools (``artreg track``) and for tests.

    Parameters
    ----------
    sinks : sequence of FrameSink
        Every frame is written to each (a RecordingWriter, a BagWriter).
    frames : int
    seed : int
        The world's seed (depth noise).
    step : float
        Push per frame, metres.
    face : {"side", "end"}
        ``"side"``: the face away from the camera, along +y, 4.5 cm off its middle (the
        cuboid slides and turns; the arm hides that end in the first frame, so the pad's
        contacts fall where the one-view model has no points). ``"end"``: the -x end face,
        along +x through its middle (it slides; the end's outline is in the model, so the
        contacts match it).

    Yields
    ------
    frame : RecordedFrame
        As written to the sinks.
    pushed : int
        The cuboid's body id (its ground truth is ``frame.ground_truth[f"{pushed}:-1"]``).
    """
    from artreg.sim import AZURE_KINECT, ObjectSpec, World

    if isinstance(frames, bool) or not isinstance(frames, int) or frames < 1:
        raise ValueError(f"frames must be a positive int, got {frames!r}")
    # The left pad's face centre 1.5 cm before the pushed face, and the push direction.
    pushes = {
        "side": (np.array([-0.045, -0.1, 0.03]), np.array([0.0, 1.0, 0.0])),
        "end": (np.array([-0.075, -0.05, 0.03]), np.array([1.0, 0.0, 0.0])),
    }
    if face not in pushes:
        raise ValueError(f"face must be 'side' or 'end', got {face!r}")
    pad_at, direction = pushes[face]

    def at(x: float, yy: float, z: float) -> Any:
        T = np.eye(4)
        T[:3, 3] = x, yy, z
        return T

    with World(seed=seed, intrinsics=AZURE_KINECT.scaled(0.5)) as world:
        box = world.add_object(ObjectSpec("cuboid", (0.12, 0.07, 0.05), "red"), at(0, -0.05, 0.025))
        world.add_object(ObjectSpec("cube", (0.06, 0.06, 0.06), "blue"), at(0.12, 0.08, 0.03))
        world.settle(0.2)
        arm = world.arms["tactile"]
        arm.open_gripper()
        start = arm.pad_pose(pad_at, direction)
        above = start.copy()
        above[2, 3] += 0.12
        arm.teleport(above)
        arm.move_linear(start, speed=0.1, stop="unexpected_contact")
        recorder = SimRecorder(world, sinks)
        for k in range(frames):
            if k:
                end = start.copy()
                end[:3, 3] += step * k * direction
                arm.move_linear(end, speed=0.05)
            yield recorder.capture(), box.body_id
