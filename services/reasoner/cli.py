"""Command line of the reasoner service: ``syrepoe reasoner ...``."""

from __future__ import annotations

import argparse
import contextlib
import sys
from pathlib import Path

from syrepoe.shared import jsonout
from syrepoe.shared.config import add_config_options, add_options, from_args
from syrepoe.shared.helptext import HelpFormatter


def add_parser(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    """Adds ``reasoner`` and its sub-commands."""
    p = sub.add_parser("reasoner", help="the world model and the Prolog rules", formatter_class=HelpFormatter,
                       description="The reasoner without the stack: `replay` feeds an event log (what the services "
                                   "would send it) through the world model and the Prolog rules and prints what it "
                                   "concluded (docs/reasoner.md).")
    rs = p.add_subparsers(dest="reasoner_command", required=True)
    r = rs.add_parser("replay", help="feed an event log (JSON lines) through the reasoner and print the world model",
                      formatter_class=HelpFormatter)
    r.add_argument("events", type=Path, help="event log, one JSON object per line ('-' for standard input)")
    r.add_argument("--json", action="store_true", help="print the world model as JSON")
    r.add_argument("--snapshot", type=Path, help="also write the final world model as OWL individuals (Turtle)")
    settings = r.add_argument_group("settings", "the reasoner's settings of the stack's configuration")
    add_config_options(settings)
    add_options(settings, "reasoner", only=("pose_margin", "max_poses", "max_time", "max_line"))
    r.set_defaults(func=run_replay)


def run_replay(args: argparse.Namespace) -> int:
    """Runs ``syrepoe reasoner replay``; exit 1 when any line was bad, 2 when nothing could be replayed."""
    from syrepoe.services.reasoner.replay import format_table, replay_stream
    from syrepoe.services.reasoner.snapshot import export_turtle
    from syrepoe.services.reasoner.world_model import InputLimits

    path: Path = args.events
    try:
        settings = from_args(args).reasoner
        limits = InputLimits.of(settings)
    except ValueError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    try:
        with contextlib.ExitStack() as files:
            stream = sys.stdin.buffer if str(path) == "-" else files.enter_context(path.open("rb"))
            result = replay_stream(stream, settings.pose_margin, source=str(path), limits=limits)
    except OSError as e:
        print(f"error: cannot read {path}: {e.strerror}", file=sys.stderr)
        return 2
    for message in result.errors:
        print(f"error: {message}", file=sys.stderr)
    if result.model is None:
        print(f"error: {path}: no shelf event, nothing to reason about", file=sys.stderr)
        return 2
    state = result.model.state()
    if args.json:
        print(jsonout.dumps(state.to_dict()))
    else:
        print(format_table(result.model.shelf, state))
    if args.snapshot:
        args.snapshot.write_text(export_turtle(result.model), encoding="utf-8")
    return 1 if result.errors else 0
