"""The ``artreg`` command line as a whole: help, defaults, output folders and exit codes."""

from __future__ import annotations

import argparse
import importlib.util
import logging

import pytest

from artreg import cli


def _subparsers(parser: argparse.ArgumentParser, path: str = "artreg"):
    """Every (command path, parser) below `parser`, itself included."""
    yield path, parser
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                yield from _subparsers(sub, f"{path} {name}")


PARSERS = dict(_subparsers(cli.build_parser()))


def test_every_command_is_reachable_and_every_option_says_what_it_does():
    assert {p.split()[1] for p in PARSERS if " " in p} == set(cli.SUBCOMMANDS)
    silent = [
        f"{path} {action.option_strings or action.dest}"
        for path, parser in PARSERS.items()
        for action in parser._actions
        if not isinstance(action, argparse._SubParsersAction) and not action.help
    ]
    assert silent == []


@pytest.mark.parametrize("path", sorted(PARSERS))
def test_help_is_plain_text_with_the_defaults(path):
    text = PARSERS[path].format_help()
    assert "``" not in text and ":func:" not in text and ":mod:" not in text, text
    # An option that takes a value shows its default once, written by the formatter.
    for action in PARSERS[path]._actions:
        if action.option_strings and action.default not in (None, False, argparse.SUPPRESS):
            if not isinstance(action.default, bool) and action.help != argparse.SUPPRESS:
                assert "(default" not in (action.help or ""), (path, action.option_strings)
    flat = " ".join(text.split())
    for action in PARSERS[path]._actions:
        shown = action.option_strings and action.default not in (None, argparse.SUPPRESS)
        if shown and not isinstance(action.default, bool):
            assert f"(default: {action.default})" in flat, (path, action.option_strings)


def test_every_output_folder_defaults_under_artreg_out():
    outs = {
        path: action.default
        for path, parser in PARSERS.items()
        for action in parser._actions
        if "--out" in action.option_strings
    }
    assert outs, "no command has --out"
    assert {path: str(d).split("/")[0] for path, d in outs.items()} == dict.fromkeys(
        outs, "artreg-out"
    )


def test_plain_shows_rst_roles_and_literals_as_their_text():
    assert cli.plain("see :func:`~artreg.register` and ``--out`` or `x`") == (
        "see artreg.register and --out or x"
    )


@pytest.mark.parametrize("command", ["demo", "explore", "control"])
def test_a_missing_optional_dependency_is_named_before_the_run_with_exit_2(
    command, monkeypatch, capsys, tmp_path
):
    real = importlib.util.find_spec
    monkeypatch.setattr(
        importlib.util,
        "find_spec",
        lambda name, *a, **k: None if name == "matplotlib" else real(name, *a, **k),
    )
    argv = [command, "--out", str(tmp_path)] + (
        ["--joint", "rigid"] if command == "explore" else []
    )
    assert cli.main(argv) == 2
    err = capsys.readouterr().err
    assert "matplotlib" in err and "artreg[viz]" in err
    assert not any(tmp_path.iterdir())  # nothing ran


def test_a_bad_count_is_a_usage_error_on_stderr(capsys):
    with pytest.raises(SystemExit) as exc:
        cli.main(["explore", "--joint", "rigid", "--trials", "0"])
    assert exc.value.code == 2
    captured = capsys.readouterr()
    assert "--trials" in captured.err and "must be >= 1" in captured.err
    assert captured.out == ""


def test_verbosity_flags_set_the_log_level(monkeypatch):
    levels = []
    monkeypatch.setattr(logging, "basicConfig", lambda **kw: levels.append(kw["level"]))
    import artreg.trials.demo as demo

    monkeypatch.setattr(demo, "run", lambda args: 0)
    for flags, level in (([], logging.INFO), (["-v"], logging.DEBUG), (["-q"], logging.WARNING)):
        assert cli.main([*flags, "demo"]) == 0
        assert levels.pop() == level
    with pytest.raises(SystemExit):
        cli.main(["-v", "-q", "demo"])


def test_an_interrupt_exits_130_with_a_message(monkeypatch, capsys):
    import artreg.trials.demo as demo

    def interrupted(args):
        raise KeyboardInterrupt

    monkeypatch.setattr(demo, "run", interrupted)
    assert cli.main(["demo"]) == 130
    assert "interrupted" in capsys.readouterr().err
