"""Robot bundles for tests: stubs for observers that never move an arm, and a wrapper that
hides everything of a simulated robot but the Protocol methods."""

from __future__ import annotations

from typing import Any

import numpy as np

from artreg.robots import ArmState, Robot


class NoCamera:
    """Implements Camera for code under test that must not take frames."""

    def capture(self):
        raise AssertionError("this test's robot has no camera frames")


class StubArm:
    """Implements Arm for code under test that must not move an arm."""

    def __init__(self, name: str = "stub") -> None:
        self.name = name

    def state(self) -> ArmState:
        return ArmState(self.name, np.zeros(9), [], [], np.eye(4))

    def move_linear(self, world_T_ee_target, speed=0.05, stop=None):
        raise AssertionError("this test's arm must not move")

    def open_gripper(self) -> None:
        raise AssertionError("this test's arm must not move")

    def close_until_contact(self, max_force=10.0) -> bool:
        raise AssertionError("this test's arm must not move")

    def hold(self, force_n) -> bool:
        raise AssertionError("this test's arm must not move")

    def wrench(self):
        return np.zeros(6)


def stub_robot(camera: Any = None) -> Robot:
    """A Robot whose arms must not move (and whose camera is `camera`, or none)."""
    return Robot(camera or NoCamera(), StubArm("camera"), StubArm("tactile"), [])


class _Only:
    """Exposes only the named attributes of `target` (everything else: AttributeError)."""

    def __init__(self, target: Any, names: tuple[str, ...]) -> None:
        object.__setattr__(self, "_target", target)
        object.__setattr__(self, "_names", frozenset(names))

    def __getattr__(self, name: str) -> Any:
        if name in object.__getattribute__(self, "_names"):
            return getattr(object.__getattribute__(self, "_target"), name)
        raise AttributeError(f"{name!r} is not part of the robot Protocols")


class ProtocolCamera(_Only):
    """A camera that offers ``capture`` only (the Camera Protocol)."""

    def __init__(self, camera: Any) -> None:
        super().__init__(camera, ())

    def capture(self):
        return object.__getattribute__(self, "_target").capture()


class ProtocolPad(_Only):
    """A tactile pad that offers ``read`` only (the TactileSensor Protocol)."""

    def __init__(self, pad: Any) -> None:
        super().__init__(pad, ())

    def read(self):
        return object.__getattribute__(self, "_target").read()


class ProtocolArm(_Only):
    """An arm that offers the Arm Protocol and the optional capabilities it declares
    (``move_free``, ``reachable``), nothing else of the simulated arm."""

    def __init__(self, arm: Any) -> None:
        super().__init__(arm, ("name",))

    def state(self):
        return self._t().state()

    def move_linear(self, world_T_ee_target, speed=0.05, stop=None):
        return self._t().move_linear(world_T_ee_target, speed, stop)

    def open_gripper(self):
        return self._t().open_gripper()

    def close_until_contact(self, max_force=10.0):
        return self._t().close_until_contact(max_force)

    def hold(self, force_n):
        return self._t().hold(force_n)

    def wrench(self):
        return self._t().wrench()

    def move_free(self, world_T_ee_target):
        return self._t().move_free(world_T_ee_target)

    def reachable(self, world_T_ee):
        return self._t().reachable(world_T_ee)

    def _t(self) -> Any:
        return object.__getattribute__(self, "_target")


def protocol_only(robot: Robot) -> Robot:
    """`robot` with every part behind a wrapper that exposes only the Protocol methods."""
    return Robot(
        ProtocolCamera(robot.camera),
        ProtocolArm(robot.camera_arm),
        ProtocolArm(robot.tool_arm),
        [ProtocolPad(p) for p in robot.tactile],
    )
