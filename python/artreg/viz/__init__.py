"""Visualisation: rerun recordings (the ``rerun`` extra) beside the matplotlib PNGs.

``artreg.viz.rerun_log`` holds the whole rerun interface; this package imports nothing
heavy, so the command line can offer ``--viz`` without rerun installed.
"""

from __future__ import annotations

import argparse

from artreg.viz.rerun_log import INSTALL_HINT, NullLog, RerunLog, RerunUnavailable, active, session

__all__ = [
    "INSTALL_HINT",
    "NullLog",
    "RerunLog",
    "RerunUnavailable",
    "active",
    "add_viz_argument",
    "session",
]


def add_viz_argument(parser: argparse.ArgumentParser) -> None:
    """Add ``--viz {none,rerun}`` to a subcommand's parser."""
    parser.add_argument(
        "--viz",
        choices=("none", "rerun"),
        default="none",
        help="also write a rerun recording (.rrd) into --out (needs the rerun extra)",
    )
