"""Run the main job in simulation: segment, track, detect the joint, push to a goal.

Two stages on a simulated articulated pair (the paper's 3D-printed shapes), each from the
wrist camera's RGB-D frames through perception and the ArtReg tracker, scored against the
simulator's ground truth:

1. interactive perception (``artreg explore``): push and hold-pull until the kinematic
   belief is final; the joint type, axis and pivot are estimated and exported as URDF;
2. goal-driven control (``artreg control``): the pair, given the joint type found in stage 1,
   is pushed (revolute / rigid) or hold-pulled (prismatic) to a goal configuration captured
   from one frame.

The two stages build their own seeded worlds with the same joint class (one continuous
scene is the next step). Results go to ``--out``: ``results.json``, ``explore.png`` and the
control trajectory PNG.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import Any

from artreg.viz import add_viz_argument, session

DEFAULT_OUT = Path("artreg-out/demo")
JOINTS = ("revolute", "revolute-top", "prismatic", "rigid")
#: The control task that drives a pair of each inferred joint type.
CONTROL_OBJECT = {"revolute": "revolute", "prismatic": "prismatic", "rigid": "single"}


def configure(parser: argparse.ArgumentParser) -> None:
    """Add the demo's options to its subcommand parser."""
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT, help="output folder")
    parser.add_argument("--seed", type=int, default=1, help="random seed of both stages")
    parser.add_argument(
        "--joint", choices=JOINTS, default="revolute", help="the simulated pair's true joint"
    )
    add_viz_argument(parser)


def _stage(title: str) -> float:
    print(f"\n== {title}", flush=True)
    return time.perf_counter()


def run(args: argparse.Namespace) -> int:
    """Run both stages and write ``results.json`` (and ``demo.rrd`` with --viz rerun)."""
    args.out.mkdir(parents=True, exist_ok=True)
    with session(args.viz, args.out / "demo.rrd"):
        return _run(args)


def _run(args: argparse.Namespace) -> int:
    from artreg import __version__
    from artreg.control.trials import run_trial as control_trial
    from artreg.interaction.explore import plot_trial
    from artreg.interaction.explore import run_trial as explore_trial

    results: dict[str, Any] = {"artreg_version": __version__, "seed": args.seed}

    start = _stage(f"1/2 interactive perception: what joins the two parts? (true: {args.joint})")
    outcome = explore_trial(args.joint, args.seed, observer="tracker", report=print)
    plot_trial(outcome, args.out / "explore.png")
    results["explore"] = {**outcome.row, "seconds": time.perf_counter() - start}
    inferred = outcome.row.get("inferred_joint")
    print(f"inferred joint: {inferred} (true: {outcome.row.get('true_joint')})")
    if outcome.result is not None and inferred in ("revolute", "prismatic"):
        urdf = outcome.result.urdf()
        (args.out / "joint.urdf").write_text(urdf)
        print(f"URDF joint fragment -> {args.out / 'joint.urdf'}")

    kind = CONTROL_OBJECT.get(str(inferred), CONTROL_OBJECT["rigid"])
    start = _stage(f"2/2 goal-driven control: push the {kind} object to its goal")
    row = control_trial(kind, "standard", args.seed, out_dir=args.out, progress=print)
    results["control"] = {**row, "seconds": time.perf_counter() - start}

    (args.out / "results.json").write_text(json.dumps(results, indent=2, default=float))
    ok_joint = inferred == outcome.row.get("true_joint")
    print(
        f"\njoint {'right' if ok_joint else 'WRONG'} ({inferred}); goal "
        f"{'reached' if row.get('success') else 'NOT reached'} after {row.get('steps')} steps; "
        f"final XY errors (m): {row.get('xy_error_m')}"
    )
    print(f"wrote {args.out / 'results.json'} and PNGs")
    return 0
