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


def run_query(args: argparse.Namespace) -> int:
    """``syrepoe store query DB NAME``: one JSON line per answer of a shipped SPARQL query."""
    from services.reasoner import QUERY_PARAMETERS
    from services.reasoner.memory import StoreError, WorldModelStore
    from shared import jsonout

    numbers = {"before": args.before} if args.before is not None else {}
    if args.name in QUERY_PARAMETERS and not numbers:
        print(f"error: the query {args.name} needs --{QUERY_PARAMETERS[args.name][0]}", file=sys.stderr)
        return 2
    try:
        store = WorldModelStore(args.db)
        try:
            for row in store.query(args.name, **numbers):
                print(jsonout.dumps(row.values))
        finally:
            store.close()
    except StoreError as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    return 0


def add_parser(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    """Adds ``store`` and its sub-commands."""
    store = sub.add_parser("store", help="a store: its knowledge base from a planogram, its stored world models",
                           formatter_class=HelpFormatter)
    commands = store.add_subparsers(dest="store_command", required=True)
    imp = commands.add_parser("import", help="write the knowledge base (Turtle) of a planogram (CSV)",
                              formatter_class=argparse.RawDescriptionHelpFormatter,
                              description=planogram.__doc__)
    imp.add_argument("planogram", type=Path, help="the CSV: a header line, then one line per shelf")
    imp.add_argument("--out", type=Path, required=True, help="the knowledge base to write (Turtle)")
    imp.set_defaults(func=run_import)
    from services.reasoner import QUERIES

    query = commands.add_parser("query", help="answer a shipped SPARQL query over the stored world models",
                                formatter_class=HelpFormatter)
    query.add_argument("db", type=Path, help="the world-model database (a folder)")
    query.add_argument("name", choices=sorted(QUERIES), help="the query: " + ", ".join(sorted(QUERIES)))
    query.add_argument("--before", type=float, help="older_than: the time (unix seconds) knowledge is older than")
    query.set_defaults(func=run_query)
