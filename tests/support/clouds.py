"""A box moving on a table as a depth camera would see it, without a simulator: clouds for
the tests of unorganised and organised PointCloud2 bags and of bare-cloud tracking."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from artreg import se3
from artreg.robots import CameraIntrinsics

Array = NDArray[np.float64]

#: The camera: 0.35 m behind and 0.55 m above the table's centre, looking at it.
CAMERA_POSITION = np.array([0.0, -0.35, 0.55])
K = CameraIntrinsics(160, 120, 140.0, 140.0, 79.5, 59.5)
BOX = np.array([0.12, 0.08, 0.05])  # edge lengths, m


def world_T_camera(position: Array = CAMERA_POSITION, target: Array | None = None) -> Array:
    """A camera pose looking from `position` at `target` (OpenCV axes: z forward, y down)."""
    target = np.zeros(3) if target is None else target
    z = (target - position) / np.linalg.norm(target - position)
    down = np.array([0.0, 0.0, -1.0])
    y = down - (down @ z) * z
    y /= np.linalg.norm(y)
    T = np.eye(4)
    T[:3, :3] = np.column_stack([np.cross(y, z), y, z])
    T[:3, 3] = position
    return T


@dataclass(frozen=True)
class BoxScene:
    """Per frame: the camera-frame cloud, its colours and the box's true pose."""

    clouds: list[Array]
    colours: list[Array]
    box_poses: list[Array]
    world_T_camera: Array


def _faces(rng: np.random.Generator, size: Array, spacing: float) -> tuple[Array, Array]:
    """Points uniform on a box's surface (box frame, centred; bottom face left out) and their
    outward normals, about one per `spacing`^2."""
    pts, nrm = [], []
    for axis in range(3):
        for sign in (-1.0, 1.0):
            if axis == 2 and sign < 0:
                continue  # the face on the table
            other = [a for a in range(3) if a != axis]
            area = size[other[0]] * size[other[1]]
            n = max(1, int(area / spacing**2))
            p = rng.uniform(-0.5, 0.5, (n, 3)) * size
            p[:, axis] = sign * size[axis] / 2
            pts.append(p)
            nrm.append(np.tile(np.eye(3)[axis] * sign, (n, 1)))
    return np.vstack(pts), np.vstack(nrm)


def moving_box(frames: int = 12, seed: int = 0, noise: float = 0.001) -> BoxScene:
    """The box slides 3 mm and turns 1 degree a frame on a 60 x 60 cm table; each frame is
    a new draw of the faces the camera sees (top and the sides facing it) and of the table
    around the box, with `noise` (m) on every coordinate. Blue box, grey table."""
    rng = np.random.default_rng(seed)
    cam = world_T_camera()
    camera_T_world = se3.inverse(cam)
    step = se3.exp([0.003, 0.001, 0.0, 0.0, 0.0, np.radians(1.0)])
    start = np.eye(4)
    start[:3, 3] = [0.02, 0.01, BOX[2] / 2]
    clouds, colours, poses = [], [], []
    pose = start
    for _ in range(frames):
        pts, nrm = _faces(rng, BOX, 0.003)
        world = se3.transform_points(pose, pts)
        facing = (nrm @ pose[:3, :3].T * (CAMERA_POSITION - world)).sum(axis=1) > 0
        box = world[facing]
        table = np.column_stack([rng.uniform(-0.3, 0.3, (9000, 2)), np.zeros(9000)])
        local = se3.transform_points(se3.inverse(pose), table)
        under = np.all(np.abs(local[:, :2]) <= BOX[:2] / 2 + 0.002, axis=1)
        table = table[~under]
        world_pts = np.vstack([box, table]) + rng.normal(0.0, noise, (len(box) + len(table), 3))
        clouds.append(se3.transform_points(camera_T_world, world_pts))
        colours.append(np.vstack([np.tile([0.1, 0.2, 0.8], (len(box), 1)),
                                  np.tile([0.6, 0.6, 0.6], (len(table), 1))]))  # fmt: skip
        poses.append(pose)
        pose = step @ pose
    return BoxScene(clouds, colours, poses, cam)


def organised(cloud: Array, colours: Array, k: CameraIntrinsics = K) -> tuple[Array, Array]:
    """A camera-frame cloud as the organised cloud a depth camera gives: the nearest point
    per pixel, back-projected through `k` from that pixel (NaN where no point falls)."""
    from artreg.recording.frame import project_points

    rgb, depth = project_points(cloud, colours, k)
    v, u = np.mgrid[0 : k.height, 0 : k.width].astype(np.float64)
    z = np.where(depth > 0, depth, np.nan)
    grid = np.stack([(u - k.cx) / k.fx * z, (v - k.cy) / k.fy * z, z], axis=-1)
    return grid, rgb.astype(np.float64) / 255.0


def carried(est: list[Array], truth: list[Array]) -> list[float]:
    """Per frame, the distance of the estimated origin from the first estimate carried by
    the box's true motion (the tracking error of docs/architecture.md), m."""
    rel = se3.inverse(truth[0]) @ est[0]
    return [
        float(np.linalg.norm(e[:3, 3] - (t @ rel)[:3, 3])) for e, t in zip(est, truth, strict=True)
    ]
