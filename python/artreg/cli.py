"""The ``artreg`` command line: one subcommand per job, each in its own module.

Every command writes under ``artreg-out/<command>`` unless ``--out`` says otherwise, logs to
stderr (``-v`` for debug, ``-q`` for warnings only) and exits 0 when its job succeeded, 1 when
it ran but did not succeed (the command's help says what that means), 2 on bad usage or input
or when an optional dependency it needs is missing (a message on stderr naming the pip extra,
no traceback, nothing run) and 130 when interrupted.

A subcommand module provides ``configure(parser)`` and ``run(args) -> int``. Modules keep
heavy imports (pybullet, open3d) inside ``run``, so ``artreg --help`` stays fast and works
with only the core installed.
"""

from __future__ import annotations

import argparse
import importlib
import logging
import re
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
    "joints": (
        "artreg.interaction.joints.cli",
        "fit joints (type, axis, URDF) to pose track files",
    ),
    "control": (
        "artreg.trials.control_cli",
        "push and hold-pull objects to goal poses in simulation",
    ),
    "track": ("artreg.track.cli", "segment and track a recording folder or a ROS bag"),
}


#: Optional dependency (top-level module) -> the pip extra that installs it.
EXTRAS = {
    "pybullet": "sim",
    "open3d": "perception",
    "scipy": "perception",
    "matplotlib": "viz",
    "probreg": "bench",
    "dask": "dask",
    "distributed": "dask",
    "rosbags": "ros",
    "rerun": "rerun",
    "tqdm": "sim",
}

#: ``` ``x`` ```, ``:func:`x` `` and ``:mod:`~a.b` `` in a docstring, shown as plain text.
_RST = re.compile(r"(?::[a-z]+:)?`{1,2}~?([^`]+?)`{1,2}")


def plain(text: str | None) -> str | None:
    """A docstring as help text: RST roles and literals shown as their plain contents."""
    return None if text is None else _RST.sub(r"\1", text)


class HelpFormatter(argparse.ArgumentDefaultsHelpFormatter, argparse.RawDescriptionHelpFormatter):
    """Descriptions keep their paragraphs and lists; every option with a value shows its
    default (flags do not: theirs is always off)."""

    def _get_help_string(self, action: argparse.Action) -> str | None:
        if isinstance(action.default, bool) or action.default is None:
            return action.help
        return super()._get_help_string(action)


#: What ``artreg --help`` says above the commands (the module docstring is for developers).
DESCRIPTION = (
    "Visuo-tactile tracking and manipulation of unseen articulated objects.\n\n"
    + (__doc__ or "").split("\n\n")[1]
)


def require(*modules: str) -> None:
    """Fail before a long run, not after it, when an optional dependency is missing.

    Raises
    ------
    ModuleNotFoundError
        For the first of `modules` that cannot be imported (:func:`main` turns it into a
        message naming the pip extra, exit 2).
    """
    import importlib.util

    for name in modules:
        if importlib.util.find_spec(name) is None:
            raise ModuleNotFoundError(f"No module named {name!r}", name=name)


def positive_int(text: str) -> int:
    """An argparse type: an integer >= 1 (a bad value is a usage error, exit 2)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {value}")
    return value


def build_parser() -> argparse.ArgumentParser:
    """Build the argument parser with every registered subcommand."""
    parser = argparse.ArgumentParser(
        prog="artreg",
        description=plain(DESCRIPTION),
        formatter_class=HelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"artreg {__version__}")
    loud = parser.add_mutually_exclusive_group()
    loud.add_argument("-v", "--verbose", action="store_true", help="log debug messages")
    loud.add_argument("-q", "--quiet", action="store_true", help="log warnings and errors only")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name, (module_name, help_text) in SUBCOMMANDS.items():
        module = importlib.import_module(module_name)
        p = sub.add_parser(
            name, help=help_text, description=plain(module.__doc__), formatter_class=HelpFormatter
        )
        module.configure(p)
        _plain_help(p)
        p.set_defaults(_module=module)
    return parser


def _plain_help(parser: argparse.ArgumentParser) -> None:
    """The commands' own subcommands (``bench partnet``) formatted like the rest."""
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for sub in action.choices.values():
                sub.formatter_class = HelpFormatter
                sub.description = plain(sub.description)
                _plain_help(sub)


def _missing(exc: ImportError) -> str:
    name = (exc.name or "").split(".")[0]
    extra = EXTRAS.get(name)
    hint = f": pip install 'artreg[{extra}]'" if extra else ""
    return f"this command needs {name or exc}, which is not installed{hint}"


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``artreg`` console script."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return 0
    level = logging.DEBUG if args.verbose else logging.WARNING if args.quiet else logging.INFO
    logging.basicConfig(level=level, format="%(levelname)s %(name)s: %(message)s")
    try:
        return int(args._module.run(args) or 0)
    except KeyboardInterrupt:
        print(f"artreg {args.command}: interrupted", file=sys.stderr)
        return 130
    except ModuleNotFoundError as exc:
        if exc.name is None or exc.name.split(".")[0] not in EXTRAS:
            raise
        print(f"artreg {args.command}: {_missing(exc)}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
