"""Command line of the reasoner service: ``syrepoe reasoner ...``."""

from __future__ import annotations

import argparse
import contextlib
import math
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from services.reasoner import DEFAULT_POSE_MARGIN
from shared import jsonout
from shared.helptext import HelpFormatter

if TYPE_CHECKING:
    from services.reasoner.world_model import InputLimits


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
    add_limit_args(r, line=True)
    r.set_defaults(func=run_replay)


def add_limit_args(ap: argparse.ArgumentParser, line: bool = False) -> None:
    """The options of :class:`~services.reasoner.world_model.InputLimits` (an event beyond them is refused)."""
    from services.reasoner.world_model import InputLimits

    d = InputLimits()
    ap.add_argument("--max-poses", type=int, default=None,
                    help="the most poses one observation may hold (default: 4 x the shelf's capacity, at least 64)")
    ap.add_argument("--max-time", type=float, default=d.max_time,
                    help=f"the latest time an event may have, in seconds (default {d.max_time:g})")
    if line:
        ap.add_argument("--max-line", type=int, default=d.max_line,
                        help=f"the longest line of the log, in bytes (default {d.max_line})")


def limits_from(args: argparse.Namespace) -> InputLimits:
    """The limits the options say."""
    from services.reasoner.world_model import InputLimits

    for name in ("max_poses", "max_time", "max_line"):
        v = getattr(args, name, None)
        if v is not None and not (v > 0 and math.isfinite(v)):
            raise ValueError(f"--{name.replace('_', '-')} must be a positive number, got {v}")
    return InputLimits(max_poses=args.max_poses, max_time=args.max_time,
                       max_line=getattr(args, "max_line", InputLimits().max_line))


def run_replay(args: argparse.Namespace) -> int:
    """Runs ``syrepoe reasoner replay``; exit 1 when any line was bad, 2 when nothing could be replayed."""
    from services.reasoner.replay import format_table, replay_stream
    from services.reasoner.snapshot import export_turtle

    path: Path = args.events
    try:
        limits = limits_from(args)
    except ValueError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    try:
        with contextlib.ExitStack() as files:
            stream = sys.stdin.buffer if str(path) == "-" else files.enter_context(path.open("rb"))
            result = replay_stream(stream, args.pose_margin, source=str(path), limits=limits)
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
