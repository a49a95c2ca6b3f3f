"""Robot interfaces: data types and Protocols for camera, tactile sensor and arm.

Pure numpy and typing (no simulator): ``artreg.sim`` implements these with pybullet, a real
robot driver would implement them the same way.
"""

from artreg.robots.protocols import (
    STOP_CONDITIONS,
    Arm,
    Camera,
    FreeSpaceArm,
    ReachQueryArm,
    StopCondition,
    TactileSensor,
)
from artreg.robots.robot import Robot
from artreg.robots.types import (
    ArmState,
    CameraIntrinsics,
    Mesh,
    MoveResult,
    PointCloud,
    RGBDFrame,
    TactileReading,
)

__all__ = [
    "STOP_CONDITIONS",
    "Arm",
    "ArmState",
    "Camera",
    "CameraIntrinsics",
    "FreeSpaceArm",
    "Mesh",
    "MoveResult",
    "PointCloud",
    "RGBDFrame",
    "ReachQueryArm",
    "Robot",
    "StopCondition",
    "TactileReading",
    "TactileSensor",
]
