"""``artreg explore``: tell rigid, revolute and prismatic pairs apart by pushing and pulling.

Runs seeded trials in the simulated world (random shapes, sizes, colours, placements and
orientations), prints the belief after every action, and writes ``results.json`` (per trial:
true and inferred joint type, actions, axis error in degrees, pivot error in metres, whether
the pair was knocked over and whether the observer saw it fall) and a PNG of the tracked
parts per trial into ``--out``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from artreg.viz import add_viz_argument, session

JOINTS = ("rigid", "revolute", "revolute-top", "prismatic")


def configure(parser: argparse.ArgumentParser) -> None:
    """Add the ``explore`` options."""
    parser.add_argument("--joint", choices=JOINTS, required=True, help="the pairs' joint")
    parser.add_argument("--trials", type=int, default=5, help="number of trials (default 5)")
    parser.add_argument("--seed", type=int, default=0, help="first trial's seed (default 0)")
    parser.add_argument("--out", type=Path, default=Path("explore-out"), help="output folder")
    parser.add_argument(
        "--observer",
        choices=("tracker", "groundtruth"),
        default="tracker",
        help="part poses from segmentation + the ArtReg tracker (default), or the "
        "simulator's poses with tracker-like noise (a stand-in that isolates the policy)",
    )
    add_viz_argument(parser)


def run(args: argparse.Namespace) -> int:
    """Run the trials; print the belief after every action and a summary."""
    from artreg.trials.explore import run_trials

    if args.trials < 1:
        print("--trials must be >= 1")
        return 2
    with session(args.viz, args.out / "explore.rrd"):
        summary = run_trials(args.joint, args.trials, args.seed, args.out, args.observer)
    print(
        f"{args.joint}: {summary['accuracy']:.0%} right over {summary['trials']} trials, "
        f"{summary['mean_actions']:.2f} actions on average, {summary['final']} final; "
        f"axis error {summary['axis_error_deg']}, pivot error {summary['pivot_error_m']}"
    )
    if summary["fell_seen"]:
        print(f"{summary['fell_seen']} pair(s) seen to fall over: fitted to the views before")
    print(f"wrote {args.out / 'results.json'}")
    return 0
