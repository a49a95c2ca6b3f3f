"""The robot seam: what perception, tracking, interaction and control may ask of hardware.

Everything above ``robots/`` talks only to these Protocols; ``artreg.sim`` implements them
with pybullet, and a driver for a real Panda / UR5 with XELA or Contactile pads would
implement them the same way (paper Sec. 4.1).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Literal, Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

from artreg.robots.types import ArmState, MoveResult, RGBDFrame, TactileReading

__all__ = [
    "STOP_CONDITIONS",
    "Arm",
    "Camera",
    "FreeSpaceArm",
    "ReachQueryArm",
    "StopCondition",
    "TactileSensor",
]

#: Named stop conditions every Arm understands in `move_linear`:
#: "contact_lost" stops when the arm's tactile pads report no contact (for pushes and pulls);
#: "unexpected_contact" stops when the pads or the arm's body touch anything.
STOP_CONDITIONS = ("contact_lost", "unexpected_contact")

#: A stop condition: a name from STOP_CONDITIONS, or a callable taking the arm and returning
#: True to stop (checked at every control tick).
StopCondition = Literal["contact_lost", "unexpected_contact"] | Callable[["Arm"], bool]


@runtime_checkable
class Camera(Protocol):
    """An RGB-D camera."""

    def capture(self) -> RGBDFrame:
        """Take one registered RGB-D frame."""
        ...


@runtime_checkable
class TactileSensor(Protocol):
    """A taxel array on a finger."""

    def read(self) -> TactileReading:
        """Read every taxel's 3-axis force and world position."""
        ...


@runtime_checkable
class Arm(Protocol):
    """A manipulator with a parallel gripper."""

    name: str

    def state(self) -> ArmState:
        """Joint positions, link poses and posed collision meshes."""
        ...

    def move_linear(
        self,
        world_T_ee_target: NDArray[np.float64],
        speed: float = 0.05,
        stop: StopCondition | None = None,
    ) -> MoveResult:
        """Move the end effector along a straight line (orientation slerped) to the target."""
        ...

    def open_gripper(self) -> None:
        """Open the gripper fully."""
        ...

    def close_until_contact(self, max_force: float = 10.0) -> bool:
        """Close until both fingers touch something; grip with `max_force` N. True on contact."""
        ...

    def hold(self, force_n: float) -> bool:
        """Press along the tool axis until the contact force reaches `force_n` N; then stay."""
        ...

    def wrench(self) -> NDArray[np.float64]:
        """(6,) force (N), torque (N m) the environment exerts on the tool, world frame."""
        ...


# Optional capabilities. An arm that offers one is used through it; one that does not gets
# the plain Arm path (straight tool lines; no reach check before a push).


@runtime_checkable
class FreeSpaceArm(Protocol):
    """An arm that can move in joint space to a tool pose (a planner's free-space move).

    Interaction and control travel to and from actions this way where it is offered: from a
    far start (the camera arm's view) a straight tool line runs at the edge of the reach.
    """

    def move_free(self, world_T_ee_target: NDArray[np.float64]) -> MoveResult:
        """Move to an IK solution of the target through free space; stop at any contact."""
        ...


@runtime_checkable
class ReachQueryArm(Protocol):
    """An arm that can say whether a tool pose is reachable (an IK query)."""

    def reachable(self, world_T_ee: NDArray[np.float64]) -> bool:
        """True when the tool can be put at `world_T_ee`; the arm does not move."""
        ...
