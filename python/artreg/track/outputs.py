"""What ``artreg track`` writes: per-part trajectories (CSV, JSON) and PNG plots.

``trajectories.json``::

    {"input": ..., "frames_tracked": n, "skipped": [{"index", "timestamp", "reason"}],
     "parts": [{"part": 0, "ground_truth_link": "3:-1" or null,
                "summary": {"frames", "lost_frames", "mean_gt_error_m", "max_gt_error_m", ...},
                "trajectory": [{"frame", "time", "world_T_part" (4x4), "position" (3),
                                "quaternion_xyzw" (4), "covariance" (6x6), "lost",
                                "inlier_fraction", "mean_residual", "gt_error_m",
                                "gt_error_xy_m", "gt_world_T_part" (4x4 or null)}, ...]}],
     "notes": [...]}

``part_<i>.csv``: one row per frame, columns ``frame, time, x, y, z, qx, qy, qz, qw, lost,
inlier_fraction, mean_residual, gt_error_m, gt_error_xy_m, cov_0_0 ... cov_5_5`` (the 6x6
covariance row-major; right tangent at the pose, translation first). Missing values are
empty (CSV) or null (JSON).

``part_<i>.tum`` and, when the data has ground truth, ``gt_part_<i>.tum``: the estimated and
the true trajectory of the part frame in the TUM format evo and the TUM RGB-D tools read,
one line a frame, ``timestamp tx ty tz qx qy qz qw`` (seconds, metres, a unit quaternion),
e.g. ``evo_ape tum gt_part_0.tum part_0.tum``.
"""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from artreg import se3
from artreg.track.pipeline import FrameResult

__all__ = ["part_rows", "plot_trajectories", "write_csv", "write_json", "write_tum"]

_COLUMNS = [
    "frame",
    "time",
    "x",
    "y",
    "z",
    "qx",
    "qy",
    "qz",
    "qw",
    "lost",
    "inlier_fraction",
    "mean_residual",
    "gt_error_m",
    "gt_error_xy_m",
] + [f"cov_{i}_{j}" for i in range(6) for j in range(6)]


def _num(x: float | None) -> float | None:
    return None if x is None or not math.isfinite(x) else float(x)


def part_rows(results: Sequence[FrameResult]) -> list[list[dict[str, Any]]]:
    """Per part, one JSON-ready row per frame it was tracked in."""
    parts: list[list[dict[str, Any]]] = []
    for r in results:
        for i, s in enumerate(r.parts):
            while len(parts) <= i:
                parts.append([])
            T = s.world_T_part
            parts[i].append(
                {
                    "frame": int(r.index),
                    "time": float(r.timestamp),
                    "world_T_part": T.tolist(),
                    "position": T[:3, 3].tolist(),
                    "quaternion_xyzw": se3.to_quaternion(T[:3, :3]).tolist(),
                    "covariance": s.covariance.tolist(),
                    "lost": bool(s.lost),
                    "inlier_fraction": _num(s.inlier_fraction),
                    "mean_residual": _num(s.mean_residual),
                    "gt_error_m": _num(s.gt_error),
                    "gt_error_xy_m": _num(s.gt_error_xy),
                    "gt_world_T_part": None
                    if s.gt_world_T_part is None
                    else np.asarray(s.gt_world_T_part).tolist(),
                }
            )
    return parts


def _summary(rows: list[dict[str, Any]]) -> dict[str, Any]:
    errs = [r["gt_error_m"] for r in rows if r["gt_error_m"] is not None]
    xy = [r["gt_error_xy_m"] for r in rows if r["gt_error_xy_m"] is not None]
    return {
        "frames": len(rows),
        "lost_frames": int(sum(r["lost"] for r in rows)),
        "mean_gt_error_m": float(np.mean(errs)) if errs else None,
        "max_gt_error_m": float(np.max(errs)) if errs else None,
        "mean_gt_error_xy_m": float(np.mean(xy)) if xy else None,
    }


def write_json(
    path: Path,
    results: Sequence[FrameResult],
    source: str,
    skipped: Sequence[Any],
    links: Sequence[str | None],
    notes: Sequence[str] = (),
) -> dict[str, Any]:
    """Write ``trajectories.json``; returns what it wrote. ``notes``: what the reader had to
    say about its input (messages it could not decode, a missing TF, ...)."""
    parts = part_rows(results)
    doc = {
        "input": source,
        "frames_tracked": sum(1 for r in results if r.parts),
        "skipped": [
            {"index": s.index, "timestamp": s.timestamp, "reason": s.reason} for s in skipped
        ],
        "parts": [
            {
                "part": i,
                "ground_truth_link": links[i] if i < len(links) else None,
                "summary": _summary(rows),
                "trajectory": rows,
            }
            for i, rows in enumerate(parts)
        ],
        "notes": list(notes),
    }
    path.write_text(json.dumps(doc, indent=1))
    return doc


def write_csv(folder: Path, results: Sequence[FrameResult]) -> list[Path]:
    """Write ``part_<i>.csv`` per part; returns the files."""
    out = []
    for i, rows in enumerate(part_rows(results)):
        path = folder / f"part_{i}.csv"
        with path.open("w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(_COLUMNS)
            for r in rows:
                q, p = r["quaternion_xyzw"], r["position"]
                cov = np.asarray(r["covariance"]).ravel()
                vals = [r["frame"], r["time"], *p, *q, int(r["lost"])]
                vals += [r[k] for k in ("inlier_fraction", "mean_residual")]
                vals += [r[k] for k in ("gt_error_m", "gt_error_xy_m")]
                w.writerow(["" if v is None else repr(v) for v in [*vals, *cov.tolist()]])
        out.append(path)
    return out


def _tum_line(time: float, T: Any) -> str:
    T = np.asarray(T, dtype=np.float64)
    q = se3.to_quaternion(T[:3, :3])
    return " ".join(repr(float(v)) for v in (time, *T[:3, 3], *q))


def write_tum(folder: Path, results: Sequence[FrameResult]) -> list[Path]:
    """Write ``part_<i>.tum`` per part and ``gt_part_<i>.tum`` where the frames carry its
    ground truth (see the module docstring); returns the files."""
    out = []
    header = "# timestamp tx ty tz qx qy qz qw\n"
    for i, rows in enumerate(part_rows(results)):
        est = folder / f"part_{i}.tum"
        est.write_text(
            header + "".join(_tum_line(r["time"], r["world_T_part"]) + "\n" for r in rows)
        )
        out.append(est)
        truth = [r for r in rows if r["gt_world_T_part"] is not None]
        if truth:
            gt = folder / f"gt_part_{i}.tum"
            lines = "".join(_tum_line(r["time"], r["gt_world_T_part"]) + "\n" for r in truth)
            gt.write_text(header + lines)
            out.append(gt)
    return out


def plot_trajectories(folder: Path, results: Sequence[FrameResult], title: str) -> list[Path]:
    """``trajectories.png`` (XY paths) and ``errors.png`` (1-sigma position uncertainty and,
    with ground truth, the tracking error over time)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    parts = part_rows(results)
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    fig, ax = plt.subplots(figsize=(5, 5))
    for i, rows in enumerate(parts):
        c = colours[i % len(colours)]
        xy = np.array([r["position"][:2] for r in rows])
        lost = np.array([r["lost"] for r in rows])
        ax.plot(xy[:, 0], xy[:, 1], ".-", color=c, ms=3, lw=1, label=f"part {i}")
        ax.plot(*xy[0], "o", color=c, mfc="none", ms=8)
        if lost.any():
            ax.plot(xy[lost, 0], xy[lost, 1], "x", color="k", ms=6)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(f"{title}: part origins (o start, x lost)", fontsize=9)
    if parts:
        ax.legend(fontsize=7)
    paths = [folder / "trajectories.png", folder / "errors.png"]
    fig.savefig(paths[0], dpi=90)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(6, 3.5))
    for i, rows in enumerate(parts):
        c = colours[i % len(colours)]
        t = np.array([r["time"] for r in rows])
        sigma = np.array(
            [math.sqrt(max(np.trace(np.asarray(r["covariance"])[:3, :3]), 0)) for r in rows]
        )
        ax.plot(t, 1000 * sigma, ":", color=c, label=f"part {i} 1-sigma")
        err = [(r["time"], r["gt_error_m"]) for r in rows if r["gt_error_m"] is not None]
        if err:
            e = np.array(err)
            ax.plot(e[:, 0], 1000 * e[:, 1], "-", color=c, label=f"part {i} error (truth)")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("mm")
    ax.set_title(f"{title}: position uncertainty and error", fontsize=9)
    if parts:
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(paths[1], dpi=90)
    plt.close(fig)
    return paths
