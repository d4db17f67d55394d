"""Command-line options that more than one command declares, declared once: the key names
(every process), the seed, and a store run's visits (``syrepoe store run`` and
``syrepoe-planner --store``)."""

from __future__ import annotations

import argparse
from pathlib import Path

from syrepoe.shared import argtypes


def add_key_names(ap: argparse.ArgumentParser | argparse._ArgumentGroup, shelf_help: str = "") -> None:
    """``--robot`` and ``--shelf``: the names in the key expressions, ``syrepoe/<robot>/<shelf>/...``."""
    ap.add_argument("--robot", default="robot1", help="robot name in the key expressions")
    ap.add_argument("--shelf", default="shelf1", help="the shelf segment of the key expressions" + shelf_help)


def add_seed(ap: argparse.ArgumentParser | argparse._ArgumentGroup, about: str) -> None:
    """``--seed N`` (an integer >= 0, default 0): the same seed gives the same run."""
    ap.add_argument("--seed", type=argtypes.seed, default=0, help=f"{about} (default 0)")


def add_store_visits(ap: argparse.ArgumentParser | argparse._ArgumentGroup, required: bool) -> None:
    """``--store KB``, ``--visits V``, ``--shelves NAMES``, ``--no-memory``: which shelves a store
    run visits, how often, and whether a visit starts from the shelf's stored world model."""
    ap.add_argument("--store", type=Path, metavar="KB", required=required,
                    help="the store's knowledge base (Turtle, `syrepoe store import`): its shelves are visited in "
                         "turn, --visits times, one work order (and one report) per shelf visit")
    ap.add_argument("--visits", type=int, default=1, help="visits to every shelf (default 1)")
    ap.add_argument("--shelves", metavar="NAMES", help="only these shelves, comma-separated, in this order "
                                                      "(default every shelf of the knowledge base, by name)")
    ap.add_argument("--no-memory", action="store_true",
                    help="every visit starts from an empty world model (the baseline of the stored one)")
