"""Fit joints to recorded pose tracks: ``artreg joints --poses FILE [FILE ...]``.

Each file is one part's track in a common static frame (a camera, the world): TUM rows
(``t x y z qx qy qz qw``), ``x y z qx qy qz qw`` rows, or ``x y z`` rows (positions only).
The static frame is the parent of the first file's part by default; with ``--first-parent``
the first file's part is the root instead. Two parts get one joint; more, the kinematic tree
of least BIC (:func:`~artreg.interaction.joints.estimate_tree`). Writes into ``--out``:
``joints.json`` (per joint: type, axis, pivot, range, uncertainties, every model's scores),
``robot.urdf`` (a ``<robot>`` that pybullet and yourdfpy load) and ``joints.png`` (each
child's track in its parent's frame with the fitted model). Exit code 0, or 2 for bad usage or
input (a file error names the file and line).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

__all__ = ["configure", "run"]


def configure(parser: argparse.ArgumentParser) -> None:
    """Add the ``joints`` arguments to ``parser``."""
    parser.add_argument(
        "--poses",
        nargs="+",
        type=Path,
        required=True,
        metavar="FILE",
        help="one pose track file per part, all in one static frame (a camera, the world)",
    )
    parser.add_argument(
        "--format",
        choices=("auto", "tum", "xyzq", "xyz"),
        default="auto",
        help="tum: t x y z qx qy qz qw; xyzq: x y z qx qy qz qw; xyz: positions only; "
        "auto: told by the columns",
    )
    parser.add_argument("--out", type=Path, default=Path("artreg-out/joints"), help="output folder")
    parser.add_argument(
        "--first-parent",
        action="store_true",
        help="the first file's part is the root (default: the static frame is)",
    )
    parser.add_argument(
        "--noise",
        nargs=2,
        type=float,
        metavar=("POSITION_M", "ORIENTATION_DEG"),
        help="known one-sigma noise of a relative track (default: estimated from the data)",
    )
    parser.add_argument("--seed", type=int, default=0, help="seeds the sample-consensus start")


def _fail(message: str) -> int:
    print(f"artreg joints: {message}", file=sys.stderr)
    return 2


def run(args: argparse.Namespace) -> int:
    """Read the tracks, fit, write the outputs; 0, or 2 on bad input."""
    from artreg.interaction.joints import (
        UrdfJoint,
        estimate_joint,
        estimate_tree,
        relative_poses,
        tree_urdf,
    )
    from artreg.interaction.joints.io import read_track

    try:
        tracks = [read_track(p, args.format)[0] for p in args.poses]
        noise = None
        if args.noise is not None:
            sp, so = args.noise
            if not (np.isfinite(sp) and np.isfinite(so) and sp > 0 and so > 0):
                return _fail(f"--noise must be two positive numbers, got {args.noise}")
            noise = np.array([sp, np.radians(so)])
        lengths = {len(t) for t in tracks}
        if len(lengths) != 1:
            sizes = ", ".join(f"{p}: {len(t)}" for p, t in zip(args.poses, tracks, strict=True))
            return _fail(f"the tracks must have the same number of rows ({sizes})")
        K = len(tracks[0])
        names = [p.stem for p in args.poses]
        if not args.first_parent:
            tracks = [np.tile(np.eye(4), (K, 1, 1)), *tracks]
            names = ["static", *names]
        if len(set(names)) != len(names):
            names = [f"part{i}" for i in range(len(names))]
        positions = [t.ndim == 2 for t in tracks]
        if positions[0]:
            return _fail(f"{args.poses[0]}: a parent needs poses, not positions (x y z rows)")
        if len(tracks) == 2:
            child = tracks[1]
            rel = (
                relative_poses(tracks[0], child)
                if child.ndim == 3
                else np.einsum("kji,kj->ki", tracks[0][:, :3, :3], child - tracks[0][:, :3, 3])
            )
            est = estimate_joint(rel, noise=noise, seed=args.seed)
            edges = [(0, 1, est, rel)]
        else:
            if any(positions):
                bad = args.poses[positions.index(True) - (0 if args.first_parent else 1)]
                return _fail(f"{bad}: a tree of more than two parts needs poses for every part")
            tree = estimate_tree(tracks, noise=noise, seed=args.seed)
            edges = [
                (p, c, tree.joints[(p, c)], relative_poses(tracks[p], tracks[c]))
                for c, p in enumerate(tree.parents)
                if p >= 0
            ]
    except ValueError as exc:
        return _fail(str(exc))
    args.out.mkdir(parents=True, exist_ok=True)
    joints = [
        {"parent": names[p], "child": names[c], "name": f"{names[p]}_to_{names[c]}", **e.to_dict()}
        for p, c, e, _ in edges
    ]
    (args.out / "joints.json").write_text(json.dumps({"joints": joints}, indent=1))
    urdf = tree_urdf(
        [UrdfJoint(names[p], names[c], f"{names[p]}_to_{names[c]}", e) for p, c, e, _ in edges],
        root=names[0],
    )
    (args.out / "robot.urdf").write_text(urdf)
    from artreg.interaction.joints.plot import plot_joints

    plot_joints([(names[p], names[c], e, rel) for p, c, e, rel in edges], args.out / "joints.png")
    for j in joints:
        p = j["probabilities"]
        print(
            f"{j['parent']} -> {j['child']}: {j['type']} "
            f"(P rigid {p.get('rigid', 0):.3f}, prismatic {p.get('prismatic', 0):.3f}, "
            f"revolute {p.get('revolute', 0):.3f})"
        )
    print(f"wrote {args.out / 'joints.json'}, {args.out / 'robot.urdf'}, {args.out / 'joints.png'}")
    return 0
