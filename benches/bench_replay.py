"""Recordings and bags replayed against the live run: how close, how fast.

Records the simulator's push scene (``artreg.sim.recorder.push_scene``) to a folder, a ROS 2
bag and a ROS 1 bag while tracking it live, replays each source through the same
``FrameTracker``, and prints per source the largest pose and covariance difference to the
live run, the replay's CPU seconds per frame (reading + segmentation + tracking), the size on
disk, and the live run's ground-truth errors per part.

    .venv/bin/python benches/bench_replay.py --frames 6 --out /tmp/replay
"""

from __future__ import annotations

import argparse
import shutil
import time
from pathlib import Path

import numpy as np

from artreg.recording import Recording, RecordingWriter
from artreg.ros import BagSource, BagWriter
from artreg.sim.recorder import push_scene
from artreg.track import FrameTracker


def _size(path: Path) -> int:
    return path.stat().st_size if path.is_file() else sum(f.stat().st_size for f in path.rglob("*"))


def main() -> None:
    """Run the benchmark and print its table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=6)
    ap.add_argument("--out", type=Path, default=Path("/tmp/artreg-replay"))
    args = ap.parse_args()
    shutil.rmtree(args.out, ignore_errors=True)
    args.out.mkdir(parents=True)
    live = []
    tracker = FrameTracker()
    with (
        RecordingWriter(args.out / "rec") as rec,
        BagWriter(args.out / "bag2") as bag2,
        BagWriter(args.out / "run.bag") as bag1,
    ):
        for frame, _ in push_scene([rec, bag2, bag1], frames=args.frames):
            live.append(tracker.step(frame))
    print("| source | max pose diff | max covariance diff | CPU s / frame | size MB |")
    print("|---|---|---|---|---|")
    for name, source in (
        ("folder", lambda: Recording(args.out / "rec")),
        ("ROS 2 bag", lambda: BagSource(args.out / "bag2")),
        ("ROS 1 bag", lambda: BagSource(args.out / "run.bag")),
    ):
        t0 = time.process_time()
        replay = [r for r in map(FrameTracker().step, source()) if r.parts]
        cpu = (time.process_time() - t0) / len(replay)
        pose = max(
            float(np.abs(a.world_T_part - b.world_T_part).max())
            for x, y in zip(live, replay, strict=True)
            for a, b in zip(x.parts, y.parts, strict=True)
        )
        cov = max(
            float(np.abs(a.covariance - b.covariance).max())
            for x, y in zip(live, replay, strict=True)
            for a, b in zip(x.parts, y.parts, strict=True)
        )
        path = args.out / {"folder": "rec", "ROS 2 bag": "bag2", "ROS 1 bag": "run.bag"}[name]
        print(f"| {name} | {pose:.1e} | {cov:.1e} | {cpu:.3f} | {_size(path) / 1e6:.1f} |")
    for i, link in enumerate(tracker.links):
        errs = [r.parts[i].gt_error for r in live if r.parts[i].gt_error is not None]
        print(
            f"part {i} (link {link}): ground-truth error mean {1000 * np.mean(errs):.2f} mm, "
            f"max {1000 * np.max(errs):.2f} mm over {len(errs)} frames"
        )


if __name__ == "__main__":
    main()
