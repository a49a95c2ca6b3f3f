"""Segment and track a recording folder or a ROS bag (ROS 1 ``.bag`` or ROS 2 folder).

Writes into --out: ``trajectories.json``, per part ``part_<i>.csv`` (time, pose, covariance,
lost flag, inlier fraction, and the error against ground truth when the data carries it)
and ``part_<i>.tum`` (the trajectory for evo: ``evo_ape tum gt_part_0.tum part_0.tum``),
``gt_part_<i>.tum`` when the data has ground truth, ``trajectories.png`` and ``errors.png``,
and with ``--viz rerun`` a ``track.rrd``. A bag needs a depth image with its CameraInfo or a
PointCloud2 (organised or not, with or without CameraInfo). Frames or messages that cannot
be read are skipped and listed; a bag's topics are chosen by type and name, or with
``--topics role=TOPIC ...`` (roles: depth, color, cloud, info, joints, tactile, tf,
object_ids, link_ids, robot_mask).
"""

from __future__ import annotations

import argparse
import importlib.util
import sys
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

EXIT_CODES = """\
exit codes:
  0  the frames were tracked (parts were found)
  1  the input was read, but no part was found to track in any frame
  2  bad usage or input: nothing at --input, a file that cannot be read, a topic that is
     not there, or a missing extra (then nothing is written)
"""


def configure(parser: argparse.ArgumentParser) -> None:
    """Add the ``artreg track`` options."""
    from artreg.viz import add_viz_argument

    parser.epilog = EXIT_CODES
    parser.add_argument(
        "--input",
        type=Path,
        required=True,
        help="a recording folder (manifest.json), a ROS 1 .bag or a ROS 2 bag folder",
    )
    parser.add_argument(
        "--topics",
        nargs="+",
        metavar="[ROLE=]TOPIC",
        help="bag topics to use (default: chosen by message type and name)",
    )
    parser.add_argument(
        "--out",
        type=Path,
        default=Path("artreg-out/track"),
        help="output folder",
    )
    parser.add_argument("--world-frame", help="TF frame of the poses (default: the TF root)")
    parser.add_argument(
        "--stride",
        type=int,
        default=2,
        help="every n-th segment point goes to the tracker",
    )
    parser.add_argument("--max-parts", type=int, help="track at most this many (largest) parts")
    parser.add_argument("--max-frames", type=int, help="stop after this many frames")
    add_viz_argument(parser)


def _fail(message: str) -> int:
    print(f"artreg track: {message}", file=sys.stderr)
    return 2


def _stderr(message: str) -> None:
    print(message, file=sys.stderr)


def _missing_extras(args: argparse.Namespace) -> list[str]:
    """What the run needs and is not installed, with the pip line (checked before any work)."""
    from artreg.ros.bag import is_bag

    need = [("scipy", "perception", "segmentation")]
    if is_bag(args.input):
        need.append(("rosbags", "ros", "reading ROS bags"))
    return [
        f"{what} needs the '{extra}' extra: pip install 'artreg[{extra}]'"
        for module, extra, what in need
        if importlib.util.find_spec(module) is None
    ]


def _progress(
    items: Iterable[Any], total: int | None
) -> tuple[Iterable[Any], Callable[[str], None]]:
    """The frames wrapped in a progress bar with an ETA on stderr (tqdm, the perception
    extra), and how to print a warning beside it."""
    if importlib.util.find_spec("tqdm") is None:
        return items, _stderr
    from tqdm import tqdm

    bar = tqdm(items, total=total, desc="frames", unit="frame", file=sys.stderr)
    return bar, lambda message: bar.write(message, file=sys.stderr)


def run(args: argparse.Namespace) -> int:
    """Track every frame; exit codes as :data:`EXIT_CODES`."""
    from artreg.track.outputs import plot_trajectories, write_csv, write_json, write_tum
    from artreg.track.pipeline import FrameTracker, TrackConfig
    from artreg.track.sources import open_source
    from artreg.viz import session

    if args.max_frames is not None and args.max_frames < 1:
        return _fail("--max-frames must be >= 1")
    missing = _missing_extras(args)
    if missing:
        return _fail("; ".join(missing))
    plots = importlib.util.find_spec("matplotlib") is not None
    if not plots:
        print(
            "artreg track: the PNG plots need matplotlib: pip install 'artreg[viz]'; "
            "writing the JSON, CSV and TUM files only",
            file=sys.stderr,
        )
    skipped = []
    stopped: list[str] = []  # why reading ended early, if it did
    say: Callable[[str], None] = _stderr

    def on_skip(s: Any) -> None:
        skipped.append(s)
        say(f"skipped frame {s.index}: {s.reason}")

    try:
        config = TrackConfig(stride=args.stride, max_parts=args.max_parts)
        source = open_source(args.input, args.topics, on_skip, args.world_frame)
    except (FileNotFoundError, ValueError, ImportError) as exc:
        return _fail(str(exc))
    tracker = FrameTracker(config)
    results = []
    total = len(source) if args.max_frames is None else min(len(source), args.max_frames)
    args.out.mkdir(parents=True, exist_ok=True)
    with session(args.viz, args.out / "track.rrd") as viz:
        frames, say = _progress(iter(source), total)
        try:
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
        except ValueError as exc:  # the input could not be read on (e.g. a truncated bag)
            if not results:
                return _fail(str(exc))
            stopped.append(f"stopped reading: {exc}")
        finally:
            if hasattr(frames, "close"):
                frames.close()
    notes = list(getattr(source, "notes", [])) + stopped
    for note in notes:
        print(f"note: {note}", file=sys.stderr)
    if not results:
        return _fail(f"no frame of {args.input} could be read ({len(skipped)} skipped)")
    tracked = [r for r in results if r.parts]
    doc = write_json(
        args.out / "trajectories.json",
        tracked,
        str(args.input),
        skipped,
        tracker.links,
        notes,
    )
    write_csv(args.out, tracked)
    write_tum(args.out, tracked)
    if plots:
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
    if not tracked:
        print(f"artreg track: no part was found in the {len(results)} frames", file=sys.stderr)
        return 1
    return 0
