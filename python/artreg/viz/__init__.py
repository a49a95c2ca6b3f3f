"""Visualisation: rerun recordings (the ``rerun`` extra) beside the matplotlib PNGs.

``artreg.viz.rerun_log`` holds the whole rerun interface; this package imports nothing
heavy, so the command line can offer ``--viz`` without rerun installed.
"""

from __future__ import annotations

import argparse

from artreg.viz.rerun_log import (
    INSTALL_HINT,
    SINKS,
    NullLog,
    RerunLog,
    RerunUnavailable,
    active,
    parse_viz,
    session,
)

__all__ = [
    "INSTALL_HINT",
    "SINKS",
    "NullLog",
    "RerunLog",
    "RerunUnavailable",
    "active",
    "add_viz_argument",
    "parse_viz",
    "session",
]


def add_viz_argument(parser: argparse.ArgumentParser) -> None:
    """Add ``--viz {none,rerun}`` to a subcommand's parser."""
    parser.add_argument(
        "--viz",
        type=_viz,
        default="none",
        metavar="{none,rerun,rerun:spawn,rerun:connect[:URL]}",
        help="rerun (the rerun extra): write a .rrd into --out, start a viewer, or stream to "
        "a running one (rerun's default address, or URL)",
    )


def _viz(text: str) -> str:
    try:
        parse_viz(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
    return text
