"""The ``artreg`` command line: one subcommand per job, each in its own module.

A subcommand module provides ``configure(parser)`` and ``run(args) -> int``. Modules keep
heavy imports (pybullet, open3d) inside ``run``, so ``artreg --help`` stays fast and works
with only the core installed.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

from artreg import __version__

# name -> (module, one-line help)
SUBCOMMANDS: dict[str, tuple[str, str]] = {
    "demo": ("artreg.trials.demo", "run the main job in simulation and write results into --out"),
    "bench": ("artreg.bench.cli", "benchmarks: PartNet-Mobility ADI and tracking tables"),
    "sim": ("artreg.sim.cli", "look at the simulated world: artreg sim snapshot --scene NAME"),
    "explore": (
        "artreg.trials.explore_cli",
        "push and hold-pull pairs to tell how they are joined",
    ),
    "control": (
        "artreg.trials.control_cli",
        "push and hold-pull objects to goal poses in simulation",
    ),
    "track": ("artreg.track.cli", "segment and track a recording folder or a ROS bag"),
}


def build_parser() -> argparse.ArgumentParser:
    """Build the argument parser with every registered subcommand."""
    parser = argparse.ArgumentParser(
        prog="artreg",
        description="Visuo-tactile tracking and manipulation of unseen articulated objects.",
    )
    parser.add_argument("--version", action="version", version=f"artreg {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name, (module_name, help_text) in SUBCOMMANDS.items():
        module = importlib.import_module(module_name)
        p = sub.add_parser(name, help=help_text, description=module.__doc__)
        module.configure(p)
        p.set_defaults(_module=module)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``artreg`` console script."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return 0
    return int(args._module.run(args) or 0)


if __name__ == "__main__":
    sys.exit(main())
