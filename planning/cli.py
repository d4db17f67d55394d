"""syrepoe plan DOMAIN PROBLEM: the planner on the command line, in planners' conventions.

Prints the plan as Fast Downward writes sas_plan (one ground action per line,
lower case, in parentheses, then ; cost = N (unit cost|general cost)).

Exit status, Fast Downward's (driver/returncodes.py):
  0  a plan was found                11  proven unsolvable
  12 the search ended without a plan  23  no plan within --time-limit
  31 the PDDL could not be read (a missing file; FILE:LINE:COL for a syntax error)
  34 the PDDL uses a requirement or construct this planner does not support
  2  bad command-line arguments
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from planning import returncodes

SEARCHES = ("astar", "gbfs", "lazy-gbfs", "bfs")
HEURISTICS = ("blind", "hmax", "hadd", "hff")


def positive_seconds(text: str) -> float:
    """argparse type: a time limit in seconds, > 0."""
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected seconds, got {text!r}") from None
    if not v > 0:
        raise argparse.ArgumentTypeError(f"the time limit must be > 0, got {v}")
    return v


def add_parser(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    """Adds ``plan``."""
    p = sub.add_parser("plan", help="solve a PDDL planning problem (STRIPS, typing, negative preconditions, "
                       "action costs)", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("domain", type=Path, help="domain file")
    p.add_argument("problem", type=Path, help="problem file")
    p.add_argument("--search", choices=SEARCHES, default="astar",
                   help="astar (default; optimal with an admissible heuristic), gbfs (eager greedy best-first), "
                        "lazy-gbfs, bfs (breadth-first)")
    p.add_argument("--heuristic", choices=HEURISTICS, default="hmax",
                   help="hmax (default, admissible), blind (admissible), hadd, hff")
    p.add_argument("--plan-file", type=Path, help="also write the plan to this file")
    p.add_argument("--no-decompose", action="store_true",
                   help="search the whole task at once instead of its independent sub-tasks")
    p.add_argument("--time-limit", type=positive_seconds, help="seconds for the search (default: none)")
    p.add_argument("--statistics", action="store_true", help="print search statistics on standard error")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Runs ``syrepoe plan``."""
    from planning.pddl import PddlError, UnsupportedFeature
    from planning.search import SearchTimeout
    from planning.solver import solve

    try:
        domain_text = args.domain.read_text(encoding="utf-8")
        problem_text = args.problem.read_text(encoding="utf-8")
    except OSError as e:
        print(f"error: cannot read {e.filename}: {e.strerror}", file=sys.stderr)
        return returncodes.TRANSLATE_INPUT_ERROR
    start = time.perf_counter()
    try:
        result = solve(domain_text, problem_text, args.search, args.heuristic, decomposed=not args.no_decompose,
                       time_limit=args.time_limit, domain_source=str(args.domain), problem_source=str(args.problem))
    except UnsupportedFeature as e:
        print(f"error: unsupported: {e}", file=sys.stderr)
        return returncodes.SEARCH_UNSUPPORTED
    except PddlError as e:
        print(f"error: {e}", file=sys.stderr)
        return returncodes.TRANSLATE_INPUT_ERROR
    except SearchTimeout:
        print(f"error: no plan found within the time limit of {args.time_limit} s", file=sys.stderr)
        return returncodes.SEARCH_OUT_OF_TIME
    if args.statistics:
        print(f"; search {args.search}, heuristic {args.heuristic}; components {result.components}; expanded "
              f"{result.expanded}, generated {result.generated}, evaluated {result.evaluated}; search time "
              f"{result.seconds:.4f} s, total time {time.perf_counter() - start:.4f} s"
              + ("; optimal" if result.optimal else ""), file=sys.stderr)
    if result.plan is None:
        print("no plan: the problem is unsolvable" if result.unsolvable else "no plan found", file=sys.stderr)
        return returncodes.SEARCH_UNSOLVABLE if result.unsolvable else returncodes.SEARCH_UNSOLVED_INCOMPLETE
    text = result.sas_plan()
    sys.stdout.write(text)
    if args.plan_file:
        args.plan_file.write_text(text, encoding="utf-8")
    return returncodes.SUCCESS
