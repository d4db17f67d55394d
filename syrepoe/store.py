"""``syrepoe store``: a store's knowledge base from its planogram (:mod:`shared.planogram`)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from shared import planogram
from shared.helptext import HelpFormatter


def run_import(args: argparse.Namespace) -> int:
    """``syrepoe store import PLANOGRAM.csv --out KB.ttl``."""
    try:
        shelves = planogram.import_planogram(args.planogram, args.out)
    except planogram.PlanogramError as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    aisles = sorted({s.aisle for s in shelves})
    products = {s.gtin for s in shelves}
    print(f"{args.out}: {len(shelves)} shelves in {len(aisles)} aisles ({', '.join(aisles)}), {len(products)} "
          f"products; conforms to the shapes")
    return 0


def add_parser(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    """Adds ``store`` and its sub-commands."""
    store = sub.add_parser("store", help="a store: its knowledge base from a planogram", formatter_class=HelpFormatter)
    commands = store.add_subparsers(dest="store_command", required=True)
    imp = commands.add_parser("import", help="write the knowledge base (Turtle) of a planogram (CSV)",
                              formatter_class=argparse.RawDescriptionHelpFormatter,
                              description=planogram.__doc__)
    imp.add_argument("planogram", type=Path, help="the CSV: a header line, then one line per shelf")
    imp.add_argument("--out", type=Path, required=True, help="the knowledge base to write (Turtle)")
    imp.set_defaults(func=run_import)
