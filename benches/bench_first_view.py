"""The interaction trials' first view: segmentation, model making, and the track at rest.

For each trial (class, seed) this builds the trial's world (``trials.scenes.trial_world``) and
runs the pair observer's start and its first view at rest, before any action. Nothing has
moved there, so the truth is that every part is still at its start pose; the script prints
how far the track put each part from it. It also reports, from the first frame: pixels of
the other link in each of the pair's segments (the simulator's link masks), the colour
distance of the pair (:func:`~artreg.interaction.observer.colour_clusters` on the two
segments' points together; on the one segment when the frame has one), and the CPU time of
the first view.

    .venv/bin/python benches/bench_first_view.py --joints revolute-top revolute --seeds 0 20
    .venv/bin/python benches/bench_first_view.py --joints revolute-top --seeds 40 80
    .venv/bin/python benches/bench_first_view.py --start-frames 1   # models from one frame
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from artreg import se3
from artreg.interaction import observer as pair_observer
from artreg.interaction.observer import PairObserver, colour_clusters
from artreg.observe import ObserverConfig
from artreg.trials.explore import sim_robot
from artreg.trials.scenes import trial_world
from artreg.trials.truth import link_of


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--joints", nargs="+", default=["revolute-top", "revolute"])
    ap.add_argument("--seeds", nargs=2, type=int, default=[0, 20], metavar=("FIRST", "END"))
    ap.add_argument("--start-frames", type=int, default=ObserverConfig().start_frames)
    args = ap.parse_args()
    config = ObserverConfig(start_frames=args.start_frames)
    drift_mm, drift_deg, capture_s, pair_distance, mixed = [], [], [], [], 0
    seen: dict = {}
    split_by_colour = pair_observer.split_by_colour

    def recorded_split(part, min_points, up):
        seen["one"] = colour_clusters(part.colors)[1]
        return split_by_colour(part, min_points, up)

    # The observer's own call is recorded, so each trial sees the frames it would.
    pair_observer.split_by_colour = recorded_split
    for joint in args.joints:
        for seed in range(*args.seeds):
            seen.clear()
            with trial_world(joint, seed) as (world, _, _, _):
                robot, tap = sim_robot(world)
                obs = PairObserver(robot, config)
                try:
                    obs.start()
                except RuntimeError as exc:
                    print(
                        f"{joint} {seed}: {exc}; one segment's colour clusters "
                        f"{seen.get('one', float('nan')):.3f} apart"
                    )
                    continue
                starts = [t.world_T_part for t in obs.trackers]
                t0 = time.process_time()
                tracked = obs.track()
                capture_s.append(time.process_time() - t0)
            truth = tap.truths[0]
            pair = obs.parts
            others = []
            for p in pair:
                ids = truth.link_ids[p.pixels[:, 0], p.pixels[:, 1]]
                others.append(int(np.sum(ids != link_of(truth, p))))
            mixed += any(n > 0.03 * len(p) for n, p in zip(others, pair, strict=True))
            _, distance = colour_clusters(np.concatenate([p.colors for p in pair]))
            pair_distance.append(distance)
            cells = []
            for T, S in zip(tracked, starts, strict=True):
                mm = 1000 * float(np.linalg.norm(T[:3, 3] - S[:3, 3]))
                deg = float(np.degrees(np.linalg.norm(se3.minus(T, S)[3:])))
                drift_mm.append(mm)
                drift_deg.append(deg)
                cells.append(f"{mm:.1f} mm / {deg:.2f} deg")
            print(
                f"{joint} {seed}: drift {', '.join(cells)}; other-link pixels {others}; "
                f"pair colour distance {distance:.3f}"
                + (
                    f" (one segment, split; its clusters {seen['one']:.3f} apart)"
                    if "one" in seen
                    else ""
                ),
                flush=True,
            )
    print(
        f"\n{len(drift_mm)} part-views, start frames {args.start_frames}: drift max "
        f"{max(drift_mm):.1f} mm, {max(drift_deg):.2f} deg; over 1 mm: "
        f"{sum(d > 1.0 for d in drift_mm)}\n"
        f"pair colour distance {min(pair_distance):.3f}-{max(pair_distance):.3f}; "
        f"first frames with > 3 % of a segment from the other link: {mixed}\n"
        f"first view (capture, segmentation, search, update) CPU: median "
        f"{np.median(capture_s):.3f} s over {len(capture_s)} trials"
    )


if __name__ == "__main__":
    main()
