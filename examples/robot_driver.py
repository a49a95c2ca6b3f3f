"""The skeleton of a real robot's driver for artreg, and the calls a user makes with it.

artreg reaches the hardware only through the Protocols in :mod:`artreg.robots`. A driver
implements them for its camera, its two arms and the tactile pads, puts them in a
:class:`~artreg.robots.Robot`, and runs the same pipeline the simulated trials and
``artreg demo`` run (:mod:`artreg.pipeline`). Fill in the ``...`` with your robot's SDK
(e.g. franka_ros / libfranka for a Panda, an RGB-D driver, the pads' serial protocol); the
tests run these calls on the simulator behind a wrapper that exposes only the Protocol
methods (tests/test_pipeline_robot.py).

Conventions (docs/architecture.md): metres, radians, newtons; the world frame is the robot's
base frame with z up (the table is found by perception, at any height); poses are 4x4
``world_T_x``; camera frames follow OpenCV (x right, y down, z forward).
"""

from __future__ import annotations

import numpy as np

from artreg.pipeline import PipelineConfig, capture_goal, drive_to_goal, explore_object
from artreg.robots import (
    ArmState,
    CameraIntrinsics,
    MoveResult,
    RGBDFrame,
    Robot,
    TactileReading,
)


class MyCamera:
    """An eye-in-hand RGB-D camera (implements ``artreg.robots.Camera``)."""

    def __init__(self, arm: MyArm, hand_T_camera: np.ndarray, intrinsics: CameraIntrinsics):
        self.arm, self.hand_T_camera, self.intrinsics = arm, hand_T_camera, intrinsics

    def capture(self) -> RGBDFrame:
        rgb, depth_mm, stamp = self._grab()  # one registered frame: uint8 RGB, uint16 mm
        world_T_camera = self.arm.state().world_T_ee @ self.hand_T_camera  # hand-eye calibration
        return RGBDFrame(rgb, depth_mm / 1000.0, self.intrinsics, world_T_camera, stamp)

    def _grab(self) -> tuple[np.ndarray, np.ndarray, float]:
        raise NotImplementedError("your camera driver's registered RGB-D frame")


class MyPad:
    """A taxel array on a finger (implements ``artreg.robots.TactileSensor``)."""

    def read(self) -> TactileReading:
        # Taxel centres and normals in the world frame (the finger's pose times the pad's
        # calibrated layout), forces in the pad frame (normal, shear1, shear2).
        raise NotImplementedError("your pad's taxel positions, normals and forces")


class MyArm:
    """A manipulator with a parallel gripper (implements ``artreg.robots.Arm``; ``move_free``
    and ``reachable`` are optional capabilities artreg uses when an arm has them)."""

    def __init__(self, name: str, pads: tuple[MyPad, ...] = ()):
        self.name, self.pads = name, pads

    def state(self) -> ArmState:
        # Joint positions, each link's pose and posed collision mesh (the robot's pixels are
        # masked out of frames with them), the tool frame.
        raise NotImplementedError("your arm's ArmState")

    def move_linear(self, world_T_ee_target, speed=0.05, stop=None) -> MoveResult:
        # A Cartesian straight-line move; check `stop` ("contact_lost", "unexpected_contact"
        # or a callable taking the arm) every control tick and stop where the arm is.
        raise NotImplementedError("your arm's Cartesian move")

    def open_gripper(self) -> None:
        raise NotImplementedError("your gripper")

    def close_until_contact(self, max_force: float = 10.0) -> bool:
        raise NotImplementedError("your gripper: close until both fingers touch")

    def hold(self, force_n: float) -> bool:
        # Press down along the tool axis until the wrench reaches `force_n`, then stay.
        raise NotImplementedError("your arm's force-controlled press")

    def wrench(self) -> np.ndarray:
        # (fx, fy, fz, tx, ty, tz) the environment exerts on the tool, world frame.
        raise NotImplementedError("your arm's wrist wrench")


def main() -> None:
    intrinsics = CameraIntrinsics(640, 480, 504.0, 504.0, 319.5, 239.5)
    camera_arm = MyArm("camera")
    tool_arm = MyArm("tactile", pads=(MyPad(), MyPad()))
    camera = MyCamera(camera_arm, np.eye(4), intrinsics)
    robot = Robot(camera, camera_arm, tool_arm, tool_arm.pads)
    config = PipelineConfig()

    goal = capture_goal(robot, config)  # the object where it should be; part count from perception
    input("move the object away, then press enter")
    found = explore_object(robot, goal, config, report=print)  # rigid, revolute or prismatic
    if found.result is not None:
        print(found.result.urdf())  # the joint as a URDF, part 0 the parent
    result = drive_to_goal(robot, goal, found, config, progress=print)
    outcome = "reached" if result.reached else "missed"
    print(f"{found.joint_type}: goal {outcome} ({result.stop_reason})")


if __name__ == "__main__":
    main()
