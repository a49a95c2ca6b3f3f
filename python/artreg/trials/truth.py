"""The simulator's truth, read through its own channel: for scoring trials, never for acting.

The pipeline is given frames that carry nothing a real camera would not. A trial scores it
against the simulator's link poses and joints, and against a :class:`TruthTap`: the wrist
camera as the pipeline sees it, keeping beside every frame it hands out that frame's
ground-truth masks (which link each pixel shows). Parts are matched to links through those
masks; the pipeline never sees them.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from artreg.robots.types import RGBDFrame

__all__ = [
    "KNOCKED_OVER",
    "TruthTap",
    "largest_tilt",
    "link_of",
    "on_table",
    "tilt_deg",
    "xy_yaw_error",
]

Array = NDArray[np.float64]
#: A pair whose links ended tilted further than this (deg) from their start was knocked over.
KNOCKED_OVER = 30.0


class TruthTap:
    """A simulated camera that keeps each captured frame's truth (implements ``Camera``).

    Parameters
    ----------
    camera : artreg.sim.SimCamera
    """

    def __init__(self, camera: Any) -> None:
        self.camera = camera
        self.truths: list[Any] = []  # artreg.sim.FrameTruth, one per frame handed out

    def capture(self) -> RGBDFrame:
        """A frame for the pipeline; its truth goes to :attr:`truths`."""
        frame, truth = self.camera.capture_with_truth()
        self.truths.append(truth)
        return frame


def link_of(truth: Any, part: Any) -> int:
    """The link (-1: the base) most of a segmented part's pixels show in `truth`."""
    ids = truth.link_ids[part.pixels[:, 0], part.pixels[:, 1]]
    return int(np.bincount(ids + 1).argmax()) - 1


def tilt_deg(T: Array, S: Array) -> float:
    """Angle (deg) between the world vertical carried by pose `T` and by pose `S`."""
    return float(np.degrees(np.arccos(np.clip((T[:3, :3] @ S[:3, :3].T)[2, 2], -1.0, 1.0))))


def largest_tilt(start: dict[int, Array], now: dict[int, Array]) -> float:
    """Largest angle (deg) between a link's vertical at the start and now, over the links."""
    return max(tilt_deg(now[k], T) for k, T in start.items())


def on_table(obj: Any, table: Sequence[float]) -> bool:
    """Every link of the object is still over the table and not below it: False flags a
    simulation that blew up (pybullet's joint constraints can fling a pushed pair away)."""
    xyz = np.array([T[:3, 3] for T in obj.link_poses().values()])
    half = np.asarray(table, dtype=np.float64) / 2
    return bool(np.all(np.abs(xyz[:, :2]) <= half) and np.all(xyz[:, 2] > -0.05))


def _yaw(T: Array) -> float:
    return float(np.arctan2(T[1, 0], T[0, 0]))


def xy_yaw_error(final: Array, goal: Array) -> tuple[float, float]:
    """A part's goal error: XY distance (m) in the table plane and yaw error (deg)."""
    xy = float(np.linalg.norm(final[:2, 3] - goal[:2, 3]))
    dyaw = (_yaw(final) - _yaw(goal) + np.pi) % (2 * np.pi) - np.pi
    return xy, float(np.degrees(abs(dyaw)))
