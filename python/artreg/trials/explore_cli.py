"""``artreg explore``: tell rigid, revolute and prismatic pairs apart by pushing and pulling.

Runs seeded trials in the simulated world (random shapes, sizes, colours, placements and
orientations), prints the belief after every action, and writes ``results.json`` (per trial:
true and inferred joint type, actions, axis error in degrees, pivot error in metres, whether
the pair was knocked over and whether the observer saw it fall) and a PNG of the tracked
parts per trial into ``--out``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from artreg.cli import positive_int, require
from artreg.sweep.cli import SWEEP_ERRORS, add_sweep_arguments, sweep_options
from artreg.viz import add_viz_argument, session

JOINTS = ("rigid", "revolute", "revolute-top", "prismatic")


def configure(parser: argparse.ArgumentParser) -> None:
    """Add the ``explore`` options."""
    parser.add_argument("--joint", choices=JOINTS, required=True, help="the pairs' joint")
    parser.add_argument("--trials", type=positive_int, default=5, help="number of trials")
    parser.add_argument("--seed", type=int, default=0, help="first trial's seed")
    parser.add_argument(
        "--out", type=Path, default=Path("artreg-out/explore"), help="output folder"
    )
    parser.add_argument(
        "--observer",
        choices=("tracker", "groundtruth"),
        default="tracker",
        help="part poses from segmentation + the ArtReg tracker, or the "
        "simulator's poses with tracker-like noise (a stand-in that isolates the policy)",
    )
    parser.add_argument(
        "--max-actions",
        type=positive_int,
        default=None,
        help="at most this many actions a trial (default: the pipeline's budget)",
    )
    add_viz_argument(parser)
    add_sweep_arguments(parser)


def run(args: argparse.Namespace) -> int:
    """Run the trials; print the belief after every action and a summary; 0 when every
    trial found the right joint type."""
    from artreg.trials.explore import run_trials

    require("pybullet", "open3d", "matplotlib")  # the trials plot every trial
    try:
        sweep = sweep_options(args)
    except ValueError as exc:
        print(f"artreg explore: {exc}", file=sys.stderr)
        return 2
    try:
        with session(args.viz, args.out / "explore.rrd"):
            summary = run_trials(
                args.joint,
                args.trials,
                args.seed,
                args.out,
                args.observer,
                max_actions=args.max_actions,
                **sweep,
            )
    except SWEEP_ERRORS as exc:
        print(f"artreg explore: {exc}", file=sys.stderr)
        return 2
    print(
        f"{args.joint}: {summary['accuracy']:.0%} right over {summary['trials']} trials, "
        f"{summary['mean_actions']:.2f} actions on average, {summary['final']} final; "
        f"axis error {summary['axis_error_deg']}, pivot error {summary['pivot_error_m']}"
    )
    if summary["fell_seen"]:
        print(f"{summary['fell_seen']} pair(s) seen to fall over: fitted to the views before")
    print(f"wrote {args.out / 'results.json'}")
    return 0 if summary["accuracy"] == 1.0 else 1
