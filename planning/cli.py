"""syrepoe plan DOMAIN PROBLEM: the planner on the command line, in planners' conventions.

Prints the plan as Fast Downward writes sas_plan (one ground action per line,
lower case, in parentheses, then ; cost = N (unit cost|general cost)).

Exit status, Fast Downward's (driver/returncodes.py):
  0  a plan was found                11  proven unsolvable
  12 the search ended without a plan
  21 / 23 --time-limit reached while parsing or grounding / in the search
  31 the PDDL could not be read (a missing or binary file; FILE:LINE:COL for a syntax error)
  34 the PDDL uses a requirement or construct this planner does not support
  2  bad command-line arguments (a --plan-file in a folder that does not exist, too)

The time limit covers every phase (parsing, grounding, search, heuristics): a timer
interrupts the planner wherever it is, within milliseconds.
"""

from __future__ import annotations

import argparse
import signal
import sys
import time
from pathlib import Path

from planning import returncodes

SEARCHES = ("astar", "gbfs", "lazy-gbfs", "bfs")
HEURISTICS = ("blind", "hmax", "hadd", "hff")
PHASES = {"translate": "grounding the task", "search": "the search"}  # where a limit ran out, in its message


def positive_seconds(text: str) -> float:
    """argparse type: a time limit in seconds, > 0."""
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected seconds, got {text!r}") from None
    if not v > 0:
        raise argparse.ArgumentTypeError(f"the time limit must be > 0, got {v}")
    return v


class OutOfTime(BaseException):
    """The time limit's timer went off (a BaseException: no ``except Exception`` swallows it)."""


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
    p.add_argument("--time-limit", type=positive_seconds,
                   help="seconds for the whole run: parsing, grounding and search (default: none)")
    p.add_argument("--statistics", action="store_true", help="print search statistics on standard error")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Runs ``syrepoe plan``."""
    from planning.grounding import ground
    from planning.pddl import PddlError, UnsupportedFeature, parse_domain, parse_problem
    from planning.search import SearchTimeout
    from planning.solver import solve_task

    if args.plan_file is not None and not args.plan_file.parent.is_dir():
        print(f"error: --plan-file {args.plan_file}: the folder {args.plan_file.parent} does not exist",
              file=sys.stderr)
        return returncodes.USAGE_ERROR
    texts = []
    for path in (args.domain, args.problem):
        try:
            texts.append(path.read_bytes().decode("utf-8"))
        except OSError as e:
            print(f"error: cannot read {path}: {e.strerror}", file=sys.stderr)
            return returncodes.TRANSLATE_INPUT_ERROR
        except UnicodeDecodeError as e:
            print(f"error: {path}: not a PDDL text file (byte {e.start + 1} is not UTF-8)", file=sys.stderr)
            return returncodes.TRANSLATE_INPUT_ERROR
    start = time.perf_counter()
    phase = "translate"

    def out_of_time(_signum: int, _frame: object) -> None:
        raise OutOfTime

    try:
        try:
            if args.time_limit is not None:
                signal.signal(signal.SIGALRM, out_of_time)
                signal.setitimer(signal.ITIMER_REAL, args.time_limit)
            domain = parse_domain(texts[0], str(args.domain))
            task = ground(domain, parse_problem(texts[1], domain, str(args.problem)))
            phase = "search"
            deadline = None if args.time_limit is None else time.monotonic() + args.time_limit - (
                time.perf_counter() - start)
            result = solve_task(task, args.search, args.heuristic, not args.no_decompose, deadline)
        finally:  # disarmed before anything is reported (the timer could go off in a handler)
            if args.time_limit is not None:
                signal.setitimer(signal.ITIMER_REAL, 0)
    except UnsupportedFeature as e:
        print(f"error: unsupported: {e}", file=sys.stderr)
        return returncodes.SEARCH_UNSUPPORTED
    except PddlError as e:
        print(f"error: {e}", file=sys.stderr)
        return returncodes.TRANSLATE_INPUT_ERROR
    except (SearchTimeout, OutOfTime):
        print(f"error: the time limit of {args.time_limit:g} s ran out in {PHASES[phase]}", file=sys.stderr)
        return returncodes.TRANSLATE_OUT_OF_TIME if phase == "translate" else returncodes.SEARCH_OUT_OF_TIME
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
        try:
            args.plan_file.write_text(text, encoding="utf-8")
        except OSError as e:
            print(f"error: cannot write --plan-file {args.plan_file}: {e.strerror}", file=sys.stderr)
            return returncodes.USAGE_ERROR
    return returncodes.SUCCESS
