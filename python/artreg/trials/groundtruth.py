"""A stand-in observer for the exploration trials: the simulator's link poses plus noise.

An ablation, not the pipeline: it isolates the policy and the joint fit from tracking errors
(``artreg explore --observer groundtruth``). The parts and their boxes still come from
segmenting the first frame; each part's frame is then carried by its link's true motion,
plus Gaussian noise per frame.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from artreg import se3
from artreg.interaction.actions import PartBox
from artreg.interaction.observer import part_box, split_by_colour
from artreg.trials.truth import link_of

__all__ = ["GT_NOISE", "GroundTruthObserver"]

Array = NDArray[np.float64]
#: Stand-in tracking noise (one sigma per coordinate): 1 mm, 0.5 degree.
GT_NOISE = np.r_[np.full(3, 1e-3), np.full(3, np.radians(0.5))]


class GroundTruthObserver:
    """The simulator's link poses with tracker-like noise (`noise`, per coordinate,
    right-perturbation) per frame; implements ``PartObserver``."""

    def __init__(self, world: Any, obj: Any, rng: np.random.Generator, noise: Array = GT_NOISE):
        self.world, self.obj, self.rng, self.noise = world, obj, rng, noise
        self.links: list[int] = []
        self.link_T_part: list[Array] = []

    def start(self) -> list[PartBox]:
        from artreg.perception import segment
        from artreg.perception.segment import SegmentationConfig

        frame, truth = self.world.camera.capture_with_truth()
        parts = segment(frame, [a.state() for a in self.world.arms.values()])
        if len(parts) == 1:
            up = np.array([0.0, 0.0, 1.0])  # the simulator's table is level
            parts = split_by_colour(parts[0], SegmentationConfig().min_part_points, up)
        if len(parts) < 2:
            raise RuntimeError(f"segmentation found {len(parts)} part(s), not 2")
        parts = parts[:2]
        poses = self.obj.link_poses()
        self.links = [link_of(truth, p) for p in parts]
        self.link_T_part = [
            se3.inverse(poses[k]) @ p.world_T_part for k, p in zip(self.links, parts, strict=True)
        ]
        return [part_box(p) for p in parts]

    def track(self, motions: Sequence[Array] = ()) -> list[Array]:
        poses = self.obj.link_poses()
        out = []
        for k, T in zip(self.links, self.link_T_part, strict=True):
            P = poses[k] @ T
            U, _, Vt = np.linalg.svd(P[:3, :3])  # pybullet's rotations are orthonormal to 1e-6
            P[:3, :3] = U @ Vt
            out.append(se3.plus(P, self.rng.normal(size=6) * self.noise))
        return out
