"""A kinematic tree over N tracked parts: a spanning tree over the pairwise joint scores."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from artreg.interaction.joints.estimate import JointEstimate, estimate_joint
from artreg.interaction.joints.geometry import relative_poses
from artreg.interaction.joints.urdf import UrdfJoint, tree_urdf

__all__ = ["JointTree", "estimate_tree"]

Array = NDArray[np.float64]


@dataclass(frozen=True)
class JointTree:
    """The kinematic tree of N parts.

    Attributes
    ----------
    parents : tuple of int
        Each part's parent (-1 for the root, part 0).
    joints : dict of (int, int) to JointEstimate
        The estimate of every edge ``(parent, child)``, in the parent's frame.
    costs : (N, N) float64
        The BIC of each pair's chosen model (the edge costs; the diagonal NaN).
    """

    parents: tuple[int, ...]
    joints: dict[tuple[int, int], JointEstimate]
    costs: Array

    def urdf(self, names: Sequence[str] | None = None, robot: str = "artreg") -> str:
        """The tree as a URDF ``<robot>`` (links named `names`, default part0, part1, ...)."""
        n = len(self.parents)
        names = [f"part{i}" for i in range(n)] if names is None else list(names)
        if len(names) != n:
            raise ValueError(f"names must name {n} parts, got {len(names)}")
        order = _topological(self.parents)
        joints = [
            UrdfJoint(
                names[self.parents[c]],
                names[c],
                f"joint_{names[self.parents[c]]}_{names[c]}",
                self.joints[(self.parents[c], c)],
            )
            for c in order
            if self.parents[c] >= 0
        ]
        return tree_urdf(joints, root=names[0], robot=robot)


def _topological(parents: Sequence[int]) -> list[int]:
    out, seen = [], set()

    def visit(i: int) -> None:
        if i in seen:
            return
        if parents[i] >= 0:
            visit(parents[i])
        seen.add(i)
        out.append(i)

    for i in range(len(parents)):
        visit(i)
    return out


def estimate_tree(
    tracks: Sequence[ArrayLike], noise: ArrayLike | None = None, *, seed: int = 0
) -> JointTree:
    """The kinematic tree of N parts tracked in one frame (a camera, or the world).

    Every pair is fitted (:func:`estimate_joint` on ``part_i_T_part_j``) and scored by the
    BIC of its chosen model per frame; the tree is the minimum spanning tree over those
    costs (Sturm et al. 2011, Sec. 4: the joints that explain the tracks most simply), rooted
    at part 0, and each edge is fitted again from the parent's frame.

    Parameters
    ----------
    tracks : sequence of (K, 4, 4) array_like
        Each part's poses over the same K frames (``world_T_part``).
    noise : (2,) or (6,) array_like, optional
        As for :func:`estimate_joint` (six: each part's pose noise).
    seed : int

    Returns
    -------
    JointTree
    """
    T = [np.asarray(t, dtype=np.float64) for t in tracks]
    n = len(T)
    if n < 2:
        raise ValueError(f"tracks must hold at least 2 parts, got {n}")
    for i, t in enumerate(T):
        if t.ndim != 3 or t.shape[1:] != (4, 4) or len(t) != len(T[0]):
            raise ValueError(f"tracks[{i}] must have shape ({len(T[0])}, 4, 4), got {t.shape}")
    costs = np.full((n, n), np.nan)
    for i in range(n):
        for j in range(i + 1, n):
            est = estimate_joint(relative_poses(T[i], T[j]), noise=noise, seed=seed)
            costs[i, j] = costs[j, i] = est.scores[est.type].bic / len(T[0])
    # Prim's algorithm from part 0 (N is small: a part list, not a point cloud).
    parents = [-1] * n
    inside = {0}
    while len(inside) < n:
        best = min(
            ((costs[i, j], i, j) for i in inside for j in range(n) if j not in inside),
            key=lambda x: x[0],
        )
        parents[best[2]] = best[1]
        inside.add(best[2])
    joints = {
        (p, c): estimate_joint(relative_poses(T[p], T[c]), noise=noise, seed=seed)
        for c, p in enumerate(parents)
        if p >= 0
    }
    return JointTree(tuple(parents), joints, costs)
