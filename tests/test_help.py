"""Every option of every command has help text, with its default where it has one, and no
docstring markup shows."""

from __future__ import annotations

import argparse
import importlib
from collections.abc import Iterator

import pytest

from syrepoe.cli import build_parser
from syrepoe.shared.bus import alive_parser, router_parser
from syrepoe.shared.stack import STACK


def _commands(name: str, parser: argparse.ArgumentParser) -> Iterator[tuple[str, argparse.ArgumentParser]]:
    """A parser and every sub-command's parser under it."""
    yield name, parser
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for sub, subparser in action.choices.items():
                yield from _commands(f"{name} {sub}", subparser)


PARSERS = dict(_commands("syrepoe", build_parser()))
PARSERS |= {"syrepoe-router": router_parser(), "syrepoe-alive": alive_parser()}
PARSERS |= {s.script or s.name: importlib.import_module(s.module).parser() for s in STACK.services if not s.router}


def test_every_command_is_walked() -> None:
    assert {"syrepoe episode", "syrepoe up", "syrepoe plan", "syrepoe reasoner replay", "syrepoe-arm",
            "syrepoe-alive"} <= set(PARSERS)


@pytest.mark.parametrize("command", sorted(PARSERS))
def test_every_option_has_help_with_its_default(command: str) -> None:
    parser = PARSERS[command]
    text = parser.format_help()
    missing, no_default = [], []
    for action in parser._actions:
        if isinstance(action, (argparse._HelpAction, argparse._SubParsersAction)):
            continue
        name = "/".join(action.option_strings) or action.dest
        if not action.help or action.help == argparse.SUPPRESS:
            missing.append(name)
            continue
        formatted = parser._get_formatter()._expand_help(action)
        if action.default not in (None, False, argparse.SUPPRESS) and "default" not in formatted:
            no_default.append(name)
    assert not missing, f"{command}: options without help: {missing}"
    assert not no_default, f"{command}: options whose help does not give the default: {no_default}"
    assert "``" not in text and ":func:" not in text and ":mod:" not in text, f"{command}: markup in the help"


@pytest.mark.parametrize("command", [["config"], ["reasoner", "replay", "examples/real_robot_partly_full.jsonl"]])
def test_a_reader_that_stops_reading_gets_no_traceback(command: list[str]) -> None:
    # `syrepoe ... | head`: before, a BrokenPipeError traceback
    import subprocess
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    p = subprocess.Popen([sys.executable, "-m", "syrepoe.cli", *command], cwd=root, stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE)
    assert p.stdout is not None and p.stderr is not None
    p.stdout.close()  # the reader is gone before the first line
    err = p.stderr.read().decode()
    p.stderr.close()
    assert p.wait(timeout=60) in (0, 141) and "Traceback" not in err and "BrokenPipe" not in err, err
