"""The three real Kinect frames of ``/work/shared/data/real-kinect`` as ``RGBDFrame`` objects.

The frames are PCL test data (BSD licence) that the project may read but not copy (their
README): tests that use them skip when the directory is absent. Set ``ARTREG_REAL_KINECT``
to read them from elsewhere.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

import numpy as np

from artreg.robots import CameraIntrinsics, RGBDFrame

ROOT = Path(os.environ.get("ARTREG_REAL_KINECT", "/work/shared/data/real-kinect"))


def frame_paths() -> list[Path]:
    """The frames' ``.pcd`` files, oldest first (empty when the data is absent)."""
    return sorted(ROOT.glob("frame_*.pcd")) if ROOT.is_dir() else []


def intrinsics() -> CameraIntrinsics:
    """The depth camera's pinhole, from ``intrinsics.xml``."""
    text = (ROOT / "intrinsics.xml").read_text()
    depth = text[text.index("<depth>") :]

    def value(tag: str) -> float:
        return float(re.search(rf"<{tag}>([^<]+)</{tag}>", depth).group(1))

    return CameraIntrinsics(
        width=640,
        height=480,
        fx=value("focal_length_x"),
        fy=value("focal_length_y"),
        cx=value("principal_point_x"),
        cy=value("principal_point_y"),
    )


def load_frame(path: Path) -> RGBDFrame:
    """One organised ``.pcd`` (camera frame, NaN where no depth) as a camera-frame RGBDFrame.

    The world frame is the camera's (identity pose): the frames have no extrinsics.
    """
    import open3d as o3d

    cloud = o3d.t.io.read_point_cloud(str(path))
    xyz = cloud.point.positions.numpy().reshape(480, 640, 3)
    rgb = cloud.point.colors.numpy().reshape(480, 640, 3)
    depth = np.nan_to_num(xyz[:, :, 2].astype(np.float64), nan=0.0)
    return RGBDFrame(rgb=rgb.copy(), depth=depth, intrinsics=intrinsics(), world_T_camera=np.eye(4))
