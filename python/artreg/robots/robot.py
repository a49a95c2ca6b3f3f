"""The hardware bundle that exploration and control run on: typed by the robot Protocols.

The paper's set-up (Sec. 4.1): an eye-in-hand RGB-D camera on one arm, which also holds
parts still in hold-pulls, and a second arm with tactile pads on its fingers that pushes
and pulls. A real robot's driver fills a :class:`Robot` with its own objects; the simulator
gives one with :meth:`artreg.sim.World.robot`. Nothing above ``artreg.robots`` reaches the
hardware other than through this bundle.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

from artreg.robots.protocols import Arm, Camera, TactileSensor
from artreg.robots.types import ArmState

__all__ = ["Robot"]


@dataclass(frozen=True)
class Robot:
    """A camera on one arm, a second arm with tactile pads.

    Attributes
    ----------
    camera : Camera
        The RGB-D camera (its frames carry their own ``world_T_camera``).
    camera_arm : Arm
        The arm the camera rides on; it holds a part still during hold-pulls.
    tool_arm : Arm
        The arm that pushes and pulls.
    tactile : sequence of TactileSensor
        The pads on `tool_arm`'s fingers (left first), read during pushes and at every frame.

    Optional capabilities of an arm (:class:`~artreg.robots.protocols.FreeSpaceArm`,
    :class:`~artreg.robots.protocols.ReachQueryArm`) are used where the arm offers them.
    """

    camera: Camera
    camera_arm: Arm
    tool_arm: Arm
    tactile: Sequence[TactileSensor] = field(default_factory=tuple)

    def __post_init__(self) -> None:
        for name, proto in (("camera", Camera), ("camera_arm", Arm), ("tool_arm", Arm)):
            if not isinstance(getattr(self, name), proto):
                kind = type(getattr(self, name)).__name__
                raise TypeError(f"{name} must implement artreg.robots.{proto.__name__}, got {kind}")
        pads = tuple(self.tactile)
        for i, pad in enumerate(pads):
            if not isinstance(pad, TactileSensor):
                kind = type(pad).__name__
                raise TypeError(
                    f"tactile[{i}] must implement artreg.robots.TactileSensor, got {kind}"
                )
        object.__setattr__(self, "tactile", pads)

    def arm_states(self) -> list[ArmState]:
        """Both arms' states now (their bodies are masked out of camera frames)."""
        return [self.camera_arm.state(), self.tool_arm.state()]
