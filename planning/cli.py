"""syrepoe plan DOMAIN PROBLEM: the planner on the command line, in planners' conventions.

Prints the plan as Fast Downward writes sas_plan (one ground action per line,
lower case, in parentheses, then ; cost = N (unit cost|general cost)).

Exit status, Fast Downward's (driver/returncodes.py):
  0  a plan was found                11  proven unsolvable
  12 the search ended without a plan
  20 / 22 --memory-limit reached while parsing or grounding / in the search
  21 / 23 --time-limit reached while parsing or grounding / in the search
  32 the planner died (a signal, or an error it did not expect)
  31 the PDDL could not be read (a missing or binary file; FILE:LINE:COL for a syntax error)
  34 the PDDL uses a requirement or construct this planner does not support
  2  bad command-line arguments (a --plan-file in a folder that does not exist, too)

The time limit covers every phase (parsing, grounding, search, heuristics): a timer
interrupts the planner wherever it is, within milliseconds. With a memory limit the planner
runs in a child process whose address space is capped (RLIMIT_AS): what it allocates beyond
the cap fails there, and the child ends with the phase's code; this process reports it. A
child at its cap can stall (glibc retries the allocations that handling the MemoryError needs):
one that stays at the cap for a second, or outlasts the time limit by a second, is killed, so
both limits hold whatever the child does.
"""

from __future__ import annotations

import argparse
import os
import signal
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

from syrepoe.planning import returncodes

if TYPE_CHECKING:
    from syrepoe.planning.grounding import Task
    from syrepoe.planning.solver import PlanResult

SEARCHES = ("astar", "gbfs", "lazy-gbfs", "lama", "bfs")
HEURISTICS = ("lmcut", "hmax", "blind", "hadd", "hff")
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


def positive_mib(text: str) -> int:
    """argparse type: a memory limit in MiB, at least 64 (the interpreter itself needs some)."""
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number of MiB, got {text!r}") from None
    if v < 64:
        raise argparse.ArgumentTypeError(f"the memory limit must be at least 64 MiB, got {v}")
    return v


class OutOfTime(BaseException):
    """The time limit's timer went off (a BaseException: no ``except Exception`` swallows it)."""


def add_parser(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    """Adds ``plan``."""
    p = sub.add_parser("plan", help="solve a PDDL planning problem (STRIPS, typing, negative preconditions, "
                       "action costs, and ADL: quantifiers, disjunctions, conditional effects, derived predicates)",
                       description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("domain", type=Path, help="domain file")
    p.add_argument("problem", type=Path, help="problem file")
    p.add_argument("--search", choices=SEARCHES, default="astar",
                   help="astar (default; optimal with an admissible heuristic), gbfs (eager greedy best-first), "
                        "lazy-gbfs, lama (LAMA's first search: lazy greedy on h^FF and the landmark count with "
                        "preferred operators; --heuristic does not apply), bfs (breadth-first)")
    p.add_argument("--heuristic", choices=HEURISTICS,
                   help="lmcut (default, admissible: LM-cut; on a task with conditional effects, which it does not "
                        "handle, the default is hmax), hmax (admissible), blind (admissible), hadd, hff")
    p.add_argument("--plan-file", type=Path, help="also write the plan to this file")
    p.add_argument("--no-decompose", action="store_true",
                   help="search the whole task at once instead of its independent sub-tasks")
    p.add_argument("--time-limit", type=positive_seconds,
                   help="seconds for the whole run: parsing, grounding and search (default none)")
    p.add_argument("--memory-limit", type=positive_mib, metavar="MIB",
                   help="the most memory (address space, MiB) the planner may use, parsing, grounding and "
                        "search (default none)")
    p.add_argument("--statistics", action="store_true", help="print search statistics on standard error")
    p.set_defaults(func=run)


def _solve(args: argparse.Namespace, texts: list[str], start: float,
           entering: Callable[[str], None] | None = None) -> PlanResult | tuple[int, str]:
    """Parses, grounds and solves within the time limit: the result, or (exit code, message).
    ``entering(phase)`` is told when the search begins."""
    from syrepoe.planning.grounding import ground
    from syrepoe.planning.pddl import PddlError, UnsupportedFeature, parse_domain, parse_problem
    from syrepoe.planning.search import SearchTimeout
    from syrepoe.planning.solver import solve_task

    phase = "translate"

    def out_of_time(_signum: int, _frame: object) -> None:
        raise OutOfTime

    try:
        try:
            if args.time_limit is not None:
                signal.signal(signal.SIGALRM, out_of_time)
                signal.setitimer(signal.ITIMER_REAL, args.time_limit)
            domain = parse_domain(texts[0], str(args.domain))
            problem = parse_problem(texts[1], domain, str(args.problem))
            if domain.uses_action_costs and not problem.metric:
                print(f"note: {args.problem} has no (:metric minimize (total-cost)): the action costs are ignored "
                      "and the plan is as short as it can be (PDDL 2.1; Fast Downward does the same)",
                      file=sys.stderr)
            task = ground(domain, problem)
            if (why := _heuristic(args, task)) is not None:
                return returncodes.SEARCH_UNSUPPORTED, f"unsupported: --heuristic {args.heuristic}: {why}"
            phase = "search"
            if entering is not None:
                entering(phase)
            deadline = None if args.time_limit is None else time.monotonic() + args.time_limit - (
                time.perf_counter() - start)
            return solve_task(task, args.search, args.heuristic, not args.no_decompose, deadline)
        finally:  # disarmed before anything is reported (the timer could go off in a handler)
            if args.time_limit is not None:
                signal.setitimer(signal.ITIMER_REAL, 0)
    except UnsupportedFeature as e:
        return returncodes.SEARCH_UNSUPPORTED, f"unsupported: {e}"
    except PddlError as e:
        return returncodes.TRANSLATE_INPUT_ERROR, str(e)
    except RecursionError:  # a formula nested thousands deep: the parser and grounder recurse on it
        return returncodes.TRANSLATE_INPUT_ERROR, (f"{args.domain} or {args.problem}: a formula nested too deeply "
                                                   "(over Python's recursion limit)")
    except (SearchTimeout, OutOfTime):
        return _out_of_time(args, phase)


def _heuristic(args: argparse.Namespace, task: Task) -> str | None:
    """Sets ``args.heuristic`` (LM-cut unless given, or h^max where LM-cut cannot be used, said on
    standard error); why the one given cannot be used, or None."""
    from syrepoe.planning.heuristics import unsupported

    if args.search == "lama":  # its own heuristics
        args.heuristic = args.heuristic or "lmcut"
        return None
    if args.heuristic is not None:
        return unsupported(args.heuristic, task)
    args.heuristic = "lmcut"
    if (why := unsupported("lmcut", task)) is not None:
        print(f"note: {why}: the search uses h^max instead (admissible too: the plan is still optimal)",
              file=sys.stderr)
        args.heuristic = "hmax"
    return None


def _out_of_time(args: argparse.Namespace, phase: str) -> tuple[int, str]:
    return (returncodes.TRANSLATE_OUT_OF_TIME if phase == "translate" else returncodes.SEARCH_OUT_OF_TIME,
            f"the time limit of {args.time_limit:g} s ran out in {PHASES[phase]}")


def _solve_limited(args: argparse.Namespace, texts: list[str], start: float) -> PlanResult | tuple[int, str]:
    """:func:`_solve` in a forked child whose address space is capped at ``--memory-limit``; the
    child sends its phase and its outcome (pickled) through a pipe. A child that outlasts the time
    limit by a second is killed (see the module docstring)."""
    import pickle
    import resource
    import select

    read_end, write_end = os.pipe()
    pid = os.fork()
    if pid == 0:  # the child: nothing below returns
        os.close(read_end)
        phase = "translate"
        try:
            limit = args.memory_limit << 20
            resource.setrlimit(resource.RLIMIT_AS, (limit, limit))

            def entering(p: str) -> None:
                nonlocal phase
                phase = p
                os.write(write_end, b"S")

            data = pickle.dumps(_solve(args, texts, start, entering))
            os.write(write_end, b"R")
            view = memoryview(data)
            while view:
                view = view[os.write(write_end, view):]
            os._exit(0)
        except MemoryError:  # out at once: anything more may need memory that is not there
            os._exit(returncodes.TRANSLATE_OUT_OF_MEMORY if phase == "translate" else returncodes.SEARCH_OUT_OF_MEMORY)
        except BaseException:
            os._exit(returncodes.SEARCH_CRITICAL_ERROR)
    os.close(write_end)
    phase, received = "translate", bytearray()
    deadline = None if args.time_limit is None else time.monotonic() + args.time_limit + 1.0
    at_cap_since: float | None = None
    try:
        while True:
            wait = 0.1 if deadline is None else max(0.0, min(0.1, deadline - time.monotonic()))
            if not select.select([read_end], [], [], wait)[0]:
                if deadline is not None and time.monotonic() >= deadline:  # stalled past the time limit
                    _kill(pid)
                    return _out_of_time(args, phase)
                # a child at its cap for a second is stalled there (glibc can spin retrying the
                # allocations that a MemoryError's own handling needs): it is out of memory
                if _address_space(pid) >= (args.memory_limit - 8) << 20:
                    at_cap_since = at_cap_since or time.monotonic()
                    if time.monotonic() - at_cap_since > 1.0:
                        _kill(pid)
                        return _out_of_memory(args, phase)
                else:
                    at_cap_since = None
                continue
            chunk = os.read(read_end, 1 << 16)
            if not chunk:
                break
            received += chunk
            if received[:1] == b"S":
                phase = "search"
                del received[:1]
    finally:
        os.close(read_end)
    _, status = os.waitpid(pid, 0)
    code = os.waitstatus_to_exitcode(status)
    if code == 0 and received[:1] == b"R":
        outcome: PlanResult | tuple[int, str] = pickle.loads(bytes(received[1:]))
        return outcome
    if code in (returncodes.TRANSLATE_OUT_OF_MEMORY, returncodes.SEARCH_OUT_OF_MEMORY):
        return _out_of_memory(args, phase)
    return returncodes.SEARCH_CRITICAL_ERROR, (f"the planner died ({'signal ' + str(-code) if code < 0 else code}) "
                                               f"in {PHASES[phase]}")


def _out_of_memory(args: argparse.Namespace, phase: str) -> tuple[int, str]:
    return (returncodes.TRANSLATE_OUT_OF_MEMORY if phase == "translate" else returncodes.SEARCH_OUT_OF_MEMORY,
            f"the memory limit of {args.memory_limit} MiB ran out in {PHASES[phase]}")


def _address_space(pid: int) -> int:
    """The address space of process ``pid`` in bytes (0 once it is gone)."""
    try:
        with open(f"/proc/{pid}/statm", encoding="ascii") as f:
            return int(f.read().split()[0]) * os.sysconf("SC_PAGE_SIZE")
    except (OSError, ValueError, IndexError):
        return 0


def _kill(pid: int) -> None:
    os.kill(pid, signal.SIGKILL)
    os.waitpid(pid, 0)


def run(args: argparse.Namespace) -> int:
    """Runs ``syrepoe plan``."""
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
    outcome = _solve(args, texts, start) if args.memory_limit is None else _solve_limited(args, texts, start)
    if isinstance(outcome, tuple):
        code, message = outcome
        print(f"error: {message}", file=sys.stderr)
        return code
    result = outcome
    if args.statistics:
        print(f"; search {args.search}, heuristic {result.heuristic}; components {result.components}; expanded "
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
