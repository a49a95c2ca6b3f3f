"""PNG of fitted joints: each child's track in its parent's frame, with the fitted model."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from artreg.interaction.joints.estimate import JointEstimate

__all__ = ["plot_joints"]


def plot_joints(
    joints: Sequence[tuple[str, str, JointEstimate, NDArray[np.float64]]], path: Path
) -> None:
    """One panel per joint: the child's positions (inliers, outliers) projected on the plane
    of their motion, the fitted line, arc or point, and the pivot.

    Parameters
    ----------
    joints : sequence of (parent, child, estimate, track)
        `track` is the child in the parent's frame, (K, 4, 4) poses or (K, 3) positions.
    path : Path
        Where to write the PNG.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = max(len(joints), 1)
    fig, axes = plt.subplots(1, n, figsize=(4.5 * n, 4.5), squeeze=False)
    for ax, (parent, child, est, track) in zip(axes[0], joints, strict=False):
        t = track[:, :3, 3] if track.ndim == 3 else track
        centre = t.mean(axis=0)
        if est.type == "revolute":
            # The plane across the axis shows the circle as a circle.
            e1 = np.cross(est.axis, [1.0, 0.0, 0.0] if abs(est.axis[0]) < 0.9 else [0, 1.0, 0])
            e1 /= np.linalg.norm(e1)
            basis = np.stack([e1, np.cross(est.axis, e1)])
        else:
            _, _, Vt = np.linalg.svd(t - centre)
            basis = Vt[:2]
        uv = (t - centre) @ basis.T
        inl = est.inliers if len(est.inliers) == len(t) else np.ones(len(t), bool)
        ax.plot(*uv[inl].T, ".", ms=2, color="tab:blue", label="track")
        if (~inl).any():
            ax.plot(*uv[~inl].T, "x", ms=4, color="tab:red", label="outliers")
        ref = est.reference[:3, 3]
        if est.type == "prismatic":
            ends = np.array([ref + v * est.axis for v in est.range])
            ax.plot(*((ends - centre) @ basis.T).T, "-", color="k", lw=1.5, label="slide")
        elif est.type == "revolute":
            lo, hi = est.range
            arm = ref - est.pivot
            arm = arm - (arm @ est.axis) * est.axis
            q = np.linspace(lo, hi, 100)
            a = est.axis
            pts = (
                np.array([est.pivot + np.cos(x) * arm + np.sin(x) * np.cross(a, arm) for x in q])
                + ((ref - est.pivot) @ a) * a
            )
            ax.plot(*((pts - centre) @ basis.T).T, "-", color="k", lw=1.5, label="arc")
            ax.plot(*((est.pivot - centre) @ basis.T), "k*", ms=10, label="pivot")
        else:
            ax.plot(*((ref - centre) @ basis.T), "ko", ms=6, label="rigid")
        p = est.probabilities.get(est.type, 1.0)
        ax.set_title(f"{parent} -> {child}: {est.type} (P {p:.3f})", fontsize=9)
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_xlabel("m")
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
