"""``artreg sim snapshot --scene NAME --out DIR``: look at a simulated scene.

Writes the wrist camera's colour image (``rgb.png``), its depth (``depth.png``, near = bright),
the ground-truth part masks (``masks.png``), a top-down picture of the coloured point cloud
(``cloud.png``) and ``scene.json`` (specs and ground-truth link poses).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np


def configure(parser: argparse.ArgumentParser) -> None:
    """Add the ``snapshot`` subcommand and its options."""
    sub = parser.add_subparsers(dest="sim_command", metavar="SIMCOMMAND", required=True)
    snap = sub.add_parser("snapshot", help="write PNGs of a scene's camera view and cloud")
    # Names are listed in the help without importing pybullet at parser build time.
    snap.add_argument(
        "--scene",
        default="random",
        help="random, single, clutter, arm-touch, pair-rigid, pair-revolute, "
        "pair-revolute-top, pair-prismatic",
    )
    snap.add_argument("--out", type=Path, default=Path("artreg-out/snapshot"), help="output folder")
    snap.add_argument("--seed", type=int, default=0, help="random seed of the scene")
    snap.add_argument(
        "--background",
        choices=("plain", "challenging"),
        default="plain",
        help="challenging: a strongly patterned table",
    )
    snap.add_argument(
        "--lighting",
        choices=("normal", "low"),
        default="normal",
        help="low: darker, noisier colour (depth unaffected)",
    )


def _cloud_image(points: np.ndarray, colors: np.ndarray, mm_per_px: float = 1.5) -> np.ndarray:
    """Top-down orthographic picture of a cloud: the highest point wins each pixel."""
    # Drop the table (depth noise reaches a few mm) and what towers over the objects (arms).
    keep = (points[:, 2] > 0.005) & (points[:, 2] < 0.15)
    pts, cols = points[keep], colors[keep]
    img = np.full((400, 600, 3), 255, np.uint8)
    if not len(pts):
        return img
    res = mm_per_px / 1000.0
    centre = (pts[:, :2].max(0) + pts[:, :2].min(0)) / 2
    c = np.floor((pts[:, 0] - centre[0]) / res + 300).astype(int)
    r = np.floor(-(pts[:, 1] - centre[1]) / res + 200).astype(int)
    ok = (r >= 0) & (r < 400) & (c >= 0) & (c < 600)
    order = np.argsort(pts[ok, 2])  # later writes win: the highest point is drawn last
    img[r[ok][order], c[ok][order]] = np.rint(cols[ok][order] * 255).astype(np.uint8)
    return img


def _mask_image(object_ids: np.ndarray, link_ids: np.ndarray) -> np.ndarray:
    key = np.where(object_ids < 0, -1, object_ids * 64 + link_ids + 1)
    uniq, inv = np.unique(key, return_inverse=True)
    palette = np.random.default_rng(0).integers(40, 256, (len(uniq), 3)).astype(np.uint8)
    palette[uniq == -1] = 0
    return palette[inv.reshape(key.shape)]


def run(args: argparse.Namespace) -> int:
    """Build the scene, capture one frame, write the pictures; 0 on success."""
    from artreg.sim.png import write_png
    from artreg.sim.scenes import SCENES, build_scene

    if args.scene not in SCENES:
        print(
            f"artreg sim snapshot: --scene must be one of {', '.join(sorted(SCENES))}",
            file=sys.stderr,
        )
        return 2
    out: Path = args.out
    out.mkdir(parents=True, exist_ok=True)
    with build_scene(
        args.scene, args.seed, background=args.background, lighting=args.lighting
    ) as scene:
        frame, masks = scene.world.camera.capture_with_truth()
        cloud = frame.to_point_cloud()
        truth = [
            {
                "name": obj.name,
                "body_id": obj.body_id,
                "spec": repr(spec),
                "link_poses": {str(k): T.tolist() for k, T in obj.link_poses().items()},
            }
            for spec, obj in zip(scene.specs, scene.objects, strict=True)
        ]
    depth = frame.depth
    valid = depth > 0
    grey = np.zeros(depth.shape, np.uint8)
    if valid.any():
        lo, hi = depth[valid].min(), depth[valid].max()
        grey[valid] = np.rint(255 - 215 * (depth[valid] - lo) / max(hi - lo, 1e-9))
    files = [
        write_png(out / "rgb.png", frame.rgb),
        write_png(out / "depth.png", np.repeat(grey[:, :, None], 3, axis=2)),
        write_png(out / "masks.png", _mask_image(masks.object_ids, masks.link_ids)),
        write_png(out / "cloud.png", _cloud_image(cloud.points, cloud.colors)),
    ]
    meta = {
        "scene": args.scene,
        "seed": args.seed,
        "background": args.background,
        "lighting": args.lighting,
        "world_T_camera": frame.world_T_camera.tolist(),
        "points": len(cloud),
        "objects": truth,
    }
    (out / "scene.json").write_text(json.dumps(meta, indent=1))
    for f in [*files, out / "scene.json"]:
        print(f)
    return 0
