"""Command line of the reasoner service: ``syrepoe reasoner ...``."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from services.reasoner import DEFAULT_POSE_MARGIN
from shared import jsonout
from shared.helptext import HelpFormatter


def pose_margin_arg(text: str) -> float:
    """argparse type: a pose error margin fraction in (0, 0.5)."""
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not 0 < v < 0.5:
        raise argparse.ArgumentTypeError(f"the pose error margin is a fraction in (0, 0.5), got {v}")
    return v


def add_parser(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    """Adds ``reasoner`` and its sub-commands."""
    p = sub.add_parser("reasoner", help="the world model and the Prolog rules", formatter_class=HelpFormatter)
    rs = p.add_subparsers(dest="reasoner_command", required=True)
    r = rs.add_parser("replay", help="feed an event log (JSON lines) through the reasoner and print the world model",
                      formatter_class=HelpFormatter)
    r.add_argument("events", type=Path, help="event log, one JSON object per line ('-' for standard input)")
    r.add_argument("--json", action="store_true", help="print the world model as JSON")
    r.add_argument("--pose-margin", type=pose_margin_arg, default=DEFAULT_POSE_MARGIN,
                   help=f"pose error margin, a fraction of the object dimensions (default {DEFAULT_POSE_MARGIN})")
    r.add_argument("--snapshot", type=Path, help="also write the final world model as OWL individuals (Turtle)")
    r.set_defaults(func=run_replay)


def run_replay(args: argparse.Namespace) -> int:
    """Runs ``syrepoe reasoner replay``; exit 1 when any line was bad, 2 when nothing could be replayed."""
    from services.reasoner.replay import format_table, replay
    from services.reasoner.snapshot import export_turtle

    path: Path = args.events
    try:
        text = sys.stdin.read() if str(path) == "-" else path.read_text(encoding="utf-8")
    except OSError as e:
        print(f"error: cannot read {path}: {e.strerror}", file=sys.stderr)
        return 2
    result = replay(text.splitlines(), args.pose_margin, source=str(path))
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
