"""The benchmark's scene in :mod:`artreg.sim`: one articulated object and a depth camera.

Paper Sec. 4.5: the object stands with its base fixed, its joints set to a fraction of their
range, and a depth camera looks at it from 45 degrees above the horizontal, in front of it
(the dataset's objects face -x), giving a partial cloud. Segments are cut out of that cloud
with the simulator's link mask; ground-truth poses are the simulator's link poses.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from artreg.bench.partnet import ArticulatedObject

__all__ = ["Capture", "ObjectScene"]


@dataclass(frozen=True)
class Capture:
    """One rendered frame: the whole object cloud, per-link segments and true link poses.

    ``segments`` and ``world_T_links`` follow :attr:`ArticulatedObject.mesh_links`.
    """

    cloud: np.ndarray
    segments: list[np.ndarray]
    world_T_links: list[np.ndarray]


def _link_indices(sim_obj: Any, obj: ArticulatedObject) -> list[int]:
    """The simulator's link index of each mesh link, matched by name: pybullet numbers links
    in tree-traversal order, not in the URDF's order."""
    index = {name: k for k, name in sim_obj.link_names.items()}
    missing = [link.name for link in obj.mesh_links if link.name not in index]
    if missing:
        raise ValueError(f"obj: links {missing} are not in the simulated body")
    return [index[link.name] for link in obj.mesh_links]


class ObjectScene:
    """An object in a fresh simulated world with the benchmark's camera.

    Parameters
    ----------
    obj : ArticulatedObject
        The object (its ``scale`` is passed to the simulator).
    seed : int
        The world's seed.
    width, height : int, default 640 x 480
        Image size.
    fov_deg : float, default 45
        Vertical field of view.
    elevation_deg : float, default 45
        Camera elevation above the horizontal (the paper's 45 degrees top-down view).
    azimuth_deg : float, default 180
        Camera direction around z from +x; PartNet-Mobility objects face -x in the URDF's
        world frame (its base joint turns the dataset's y-up frame to z-up).
    """

    def __init__(
        self,
        obj: ArticulatedObject,
        seed: int = 0,
        width: int = 640,
        height: int = 480,
        fov_deg: float = 45.0,
        elevation_deg: float = 45.0,
        azimuth_deg: float = 180.0,
    ) -> None:
        from artreg.robots.types import CameraIntrinsics
        from artreg.sim import World

        self.obj = obj
        self.world = World(seed=seed, arms=False)
        self.sim_obj = self.world.load_urdf(
            obj.urdf_path, pose=np.eye(4), scale=obj.scale, fixed_base=True
        )
        self.link_index = _link_indices(self.sim_obj, obj)
        self._joint_index = {
            (i["name"] if isinstance(i, dict) else i.name): k
            for k, i in enumerate(self.sim_obj.joint_info())
        }
        f = 0.5 * height / math.tan(math.radians(fov_deg) / 2)
        self.intrinsics = CameraIntrinsics(width, height, f, f, (width - 1) / 2, (height - 1) / 2)
        self._fov = math.radians(min(fov_deg, fov_deg * width / height))
        self._elev, self._azim = math.radians(elevation_deg), math.radians(azimuth_deg)
        self.camera: Any = None

    def set_joint_fractions(self, fractions: Sequence[float]) -> list[float]:
        """Set each movable joint to its fraction of range; return the joint values."""
        joints = self.obj.movable_joints
        if len(fractions) != len(joints):
            raise ValueError(f"fractions must have one value per movable joint ({len(joints)})")
        values = [
            j.value_at(u) * (self.obj.scale if j.type == "prismatic" else 1.0)
            for j, u in zip(joints, fractions, strict=True)
        ]
        self.sim_obj.set_joint_positions(
            {self._joint_index[j.name]: v for j, v in zip(joints, values, strict=True)}
        )
        return values

    def link_poses(self) -> list[np.ndarray]:
        """True ``world_T_part`` of each mesh link."""
        poses = self.sim_obj.link_poses()
        return [np.asarray(poses[i], dtype=np.float64) for i in self.link_index]

    def aim(
        self,
        model_points: Sequence[np.ndarray],
        noise: Any = None,
        rng: np.random.Generator | None = None,
    ) -> None:
        """Place the camera so the object at the current joint values fills the view.

        ``noise`` is the camera's depth model (None: exact depth, the paper's protocol;
        e.g. :class:`artreg.sim.KinectNoise`), drawing from ``rng`` (default seeded 0).
        """
        poses = self.link_poses()
        pts = np.concatenate(
            [m @ T[:3, :3].T + T[:3, 3] for m, T in zip(model_points, poses, strict=True)]
        )
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        centre, radius = (lo + hi) / 2, float(np.linalg.norm(hi - lo)) / 2
        dist = 1.3 * radius / math.sin(self._fov / 2)
        d = np.array(
            [
                math.cos(self._elev) * math.cos(self._azim),
                math.cos(self._elev) * math.sin(self._azim),
                math.sin(self._elev),
            ]
        )
        from artreg.sim import SimCamera, look_at

        T = look_at(centre + dist * d, centre)
        # The dataset's objects are 1-2 m across, so the camera stands 2-5 m away: beyond the
        # wrist camera's 2.88 m range that World.free_camera uses.
        self.camera = SimCamera(
            self.world.client,
            self.intrinsics,
            lambda: T,
            rng=np.random.default_rng(0) if rng is None else rng,
            noise=noise,
            hidden_ids=(self.world.table_id,),
            depth_range=(0.05, dist + 2.0 * radius),
        )

    def capture(self, max_points: int, rng: np.random.Generator) -> Capture:
        """Render; cut per-link segments with the link mask; keep at most ``max_points`` a segment.

        The whole cloud is the union of the (subsampled) segments, so both modes see the
        same points.
        """
        if self.camera is None:
            raise ValueError("aim the camera first (ObjectScene.aim)")
        frame, truth = self.camera.capture_with_truth()
        cloud = frame.to_point_cloud()
        rows, cols = cloud.pixels[:, 0], cloud.pixels[:, 1]
        body = truth.object_ids[rows, cols] == self.sim_obj.body_id
        link = truth.link_ids[rows, cols]
        segments = []
        for idx in self.link_index:
            pts = cloud.points[body & (link == idx)]
            if len(pts) > max_points:
                pts = pts[np.sort(rng.choice(len(pts), max_points, replace=False))]
            segments.append(pts)
        whole = np.concatenate(segments) if segments else np.zeros((0, 3))
        return Capture(whole, segments, self.link_poses())

    def close(self) -> None:
        """Free the simulated world."""
        close = getattr(self.world, "close", None)
        if close is not None:
            close()
