"""Segment and track a recording folder or a ROS bag (ROS 1 ``.bag`` or ROS 2 folder).

Writes into --out: ``trajectories.json`` and ``part_<i>.csv`` (per part and frame: time, pose,
covariance, lost flag, inlier fraction, and the error against ground truth when the data
carries it), ``trajectories.png`` and ``errors.png``, and with ``--viz rerun`` a
``track.rrd``. Frames that cannot be read are skipped and listed; a bag's topics are chosen
by type and name, or with ``--topics role=TOPIC ...`` (roles: depth, color, cloud, info,
joints, tactile, tf, object_ids, link_ids).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any


def configure(parser: argparse.ArgumentParser) -> None:
    """Add the ``artreg track`` options."""
    from artreg.viz import add_viz_argument

    parser.add_argument(
        "--input", type=Path, required=True, help="a recording folder or a ROS 1 / ROS 2 bag"
    )
    parser.add_argument(
        "--topics",
        nargs="+",
        metavar="[ROLE=]TOPIC",
        help="bag topics to use (default: chosen by message type and name)",
    )
    parser.add_argument("--out", type=Path, default=Path("track-out"), help="output folder")
    parser.add_argument("--world-frame", help="TF frame of the poses (default: the TF root)")
    parser.add_argument(
        "--stride", type=int, default=2, help="every n-th segment point goes to the tracker"
    )
    parser.add_argument("--max-parts", type=int, help="track at most this many (largest) parts")
    parser.add_argument("--max-frames", type=int, help="stop after this many frames")
    add_viz_argument(parser)


def _progress(
    items: Iterable[Any], total: int | None
) -> tuple[Iterable[Any], Callable[[str], None]]:
    """The frames wrapped in a progress bar (when tqdm is there) and how to print beside it."""
    try:
        from tqdm import tqdm
    except ImportError:  # tqdm is in the sim and bench extras; tracking works without it
        return items, print
    bar = tqdm(items, total=total, desc="frames", unit="frame")
    return bar, bar.write


def run(args: argparse.Namespace) -> int:
    """Track every frame; 0 when at least one frame was tracked, 2 on bad input."""
    from artreg.track.outputs import plot_trajectories, write_csv, write_json
    from artreg.track.pipeline import FrameTracker, TrackConfig
    from artreg.track.sources import open_source
    from artreg.viz import session

    skipped = []
    say: Callable[[str], None] = print

    def on_skip(s: Any) -> None:
        skipped.append(s)
        say(f"skipped frame {s.index}: {s.reason}")

    try:
        config = TrackConfig(stride=args.stride, max_parts=args.max_parts)
        source = open_source(args.input, args.topics, on_skip, args.world_frame)
    except (FileNotFoundError, ValueError, ImportError) as exc:
        print(f"artreg track: {exc}", file=sys.stderr)
        return 2
    if args.max_frames is not None and args.max_frames < 1:
        print("artreg track: --max-frames must be >= 1", file=sys.stderr)
        return 2
    args.out.mkdir(parents=True, exist_ok=True)
    tracker = FrameTracker(config)
    results = []
    total = len(source) if args.max_frames is None else min(len(source), args.max_frames)
    with session(args.viz, args.out / "track.rrd") as viz:
        frames, say = _progress(iter(source), total)
        for n, frame in enumerate(frames):
            if args.max_frames is not None and n >= args.max_frames:
                break
            res = tracker.step(frame)
            results.append(res)
            viz.frame(frame, res.segments, frame.tactile, frame.tactile_names)
            viz.parts(
                [s.world_T_part for s in res.parts],
                [s.covariance for s in res.parts],
                [s.gt_error for s in res.parts],
            )
            if res.note and res.parts:
                say(f"frame {res.index}: {res.note}")
        if hasattr(frames, "close"):
            frames.close()
    for note in getattr(source, "notes", []):
        print(f"note: {note}")
    tracked = [r for r in results if r.parts]
    doc = write_json(
        args.out / "trajectories.json", tracked, str(args.input), skipped, tracker.links
    )
    write_csv(args.out, tracked)
    plot_trajectories(args.out, tracked, args.input.name)
    for part in doc["parts"]:
        s = part["summary"]
        err = s["mean_gt_error_m"]
        print(
            f"part {part['part']}: {s['frames']} frames, {s['lost_frames']} lost"
            + ("" if err is None else f", mean error {1000 * err:.2f} mm against ground truth")
        )
    print(
        f"{len(tracked)} frames tracked, {len(skipped)} skipped; wrote {args.out}"
        + (f" (rerun: {viz.path})" if viz.path is not None else "")
    )
    return 0 if tracked else 1
