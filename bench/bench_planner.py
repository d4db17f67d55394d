"""Benchmark: the syrepoe planner beside Fast Downward and pyperplan on the row abstraction.

Seeded random row-abstraction problems with K rows of M slots (each row's count,
front occupied and front blocked drawn at random), for K in {2, 5, 10, 20, 50} and
M in {3, 5, 10}. Each planner runs on the same files: this planner in-process and
through its CLI, Fast Downward (lama-first; astar(lmcut())) on the STRIPS encoding,
and pyperplan (gbf, hff) on the plain encoding (it accepts no negative
preconditions or action costs). Wall time is the median of 3 runs (a run that hits
the time limit is not repeated); every plan is replayed by the lifted validator and
its cost compared with the optimum worked out by hand per row.

Needs the bench extra:  .venv/bin/pip install -c constraints.txt -e '.[bench]'
Run:                    .venv/bin/python -m bench.bench_planner [--time-limit 60] [--seed 1]
"""

from __future__ import annotations

import argparse
import importlib.util
import platform
import random
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

from tqdm import tqdm

from bench import plots
from bench.stats import run_main
from syrepoe.planning.pddl import parse_domain, parse_problem
from syrepoe.planning.solver import ROWS_HEURISTIC, solve
from syrepoe.planning.validate import validate
from syrepoe.services.planner.rows import DOMAIN_FILES, Row, optimal_cost, problem

SIZES = [(k, m) for k in (2, 5, 10, 20, 50) for m in (3, 5, 10)]
ROOT = Path(__file__).resolve().parents[1]
TIMEOUT, FAILED = "timeout", "failed"
Outcome = tuple[float | str, int | None]  # (seconds, or TIMEOUT / FAILED; plan cost)


def random_rows(k: int, m: int, rng: random.Random) -> list[Row]:
    """K rows of capacity M; about a third of the fronts occupied are blocked."""
    rows = []
    for _ in range(k):
        n = rng.randint(0, m)
        occupied = n > 0 and rng.random() < 0.7
        rows.append(Row(n, occupied, occupied and rng.random() < 0.3, m))
    return rows


def _plan_cost(domain: Path, prob: Path, plan_lines: list[str]) -> int:
    d = parse_domain(domain.read_text())
    v = validate(d, parse_problem(prob.read_text(), d), plan_lines)
    if not v.valid:
        raise RuntimeError(f"invalid plan for {prob}: {v.message}")
    return v.cost


def _read_plan(path: Path) -> list[str]:
    return [ln.strip() for ln in path.read_text().splitlines() if ln.strip().startswith("(")]


def _timed(cmd: list[str], limit: float, cwd: Path) -> float | str:
    t0 = time.perf_counter()
    try:
        p = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, timeout=limit, check=False)
    except subprocess.TimeoutExpired:
        return TIMEOUT
    elapsed = time.perf_counter() - t0
    if elapsed >= limit:
        return TIMEOUT
    if p.returncode != 0:
        # Fast Downward: 23 = search out of time, 22 = out of memory
        if p.returncode in (22, 23, 24):
            return TIMEOUT
        print(f"  ({cmd[0]} ... exited {p.returncode}: {p.stderr.strip()[-200:] or p.stdout.strip()[-200:]})",
              file=sys.stderr)
        return FAILED
    return elapsed


def run_in_process(domain: Path, prob: Path, work: Path, limit: float) -> Outcome:
    d, p = domain.read_text(), prob.read_text()
    t0 = time.perf_counter()
    r = solve(d, p, heuristic=ROWS_HEURISTIC, time_limit=limit)  # as the planner service plans rows
    elapsed = time.perf_counter() - t0
    if r.plan is None or not r.optimal:
        return FAILED, None
    return elapsed, _plan_cost(domain, prob, r.plan)


def run_cli(domain: Path, prob: Path, work: Path, limit: float) -> Outcome:
    out = work / "syrepoe.plan"
    t = _timed([str(ROOT / ".venv/bin/syrepoe"), "plan", str(domain), str(prob), "--heuristic", ROWS_HEURISTIC,
                "--plan-file", str(out)], limit, work)
    return (t, _plan_cost(domain, prob, _read_plan(out))) if isinstance(t, float) else (t, None)


def _fast_downward(options: list[str], search: list[str]) -> Callable[[Path, Path, Path, float], Outcome]:
    """Fast Downward's driver: ``options`` go before the files (e.g. --alias), ``search`` after."""
    spec = importlib.util.find_spec("up_fast_downward")
    if spec is None or spec.origin is None:
        raise SystemExit("up-fast-downward is not installed: .venv/bin/pip install -c constraints.txt -e '.[bench]'")
    driver = Path(spec.origin).parent / "downward" / "fast-downward.py"

    def run(domain: Path, prob: Path, work: Path, limit: float) -> Outcome:
        out = work / "fd.plan"
        out.unlink(missing_ok=True)
        cmd = [sys.executable, str(driver), *options, "--plan-file", str(out), "--overall-time-limit",
               f"{max(1, int(limit))}s", str(domain), str(prob), *search]
        t = _timed(cmd, limit + 5, work)
        if isinstance(t, float) and out.exists():
            return t, _plan_cost(domain, prob, _read_plan(out))
        return (t if isinstance(t, str) else FAILED), None

    return run


def run_pyperplan(domain: Path, prob: Path, work: Path, limit: float) -> Outcome:
    soln = Path(str(prob) + ".soln")
    soln.unlink(missing_ok=True)
    t = _timed([str(ROOT / ".venv/bin/pyperplan"), "-s", "gbf", "-H", "hff", str(domain), str(prob)], limit, work)
    if isinstance(t, float) and soln.exists():
        return t, _plan_cost(domain, prob, _read_plan(soln))
    return (t if isinstance(t, str) else FAILED), None


def main() -> None:
    """Runs every planner on every size and prints a Markdown table."""
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--time-limit", type=float, default=60.0, help="seconds per planner run (default 60)")
    ap.add_argument("--seed", type=int, default=1, help="the first seed (default 1)")
    ap.add_argument("--repeats", type=int, default=3, help="runs of each case; the median counts (default 3)")
    plots.add_option(ap)
    args = ap.parse_args()
    plots.configure(args.figures)
    planners: list[tuple[str, str, Callable[[Path, Path, Path, float], Outcome]]] = [
        ("syrepoe in-process", "strips", run_in_process),
        ("syrepoe CLI", "strips", run_cli),
        ("FD lama-first", "strips", _fast_downward(["--alias", "lama-first"], [])),
        ("FD astar(lmcut())", "strips", _fast_downward([], ["--search", "astar(lmcut())"])),
        ("pyperplan gbf hff", "plain", run_pyperplan),
    ]
    print(f"# row abstraction, seed {args.seed}, time limit {args.time_limit:g} s, median of {args.repeats}; "
          f"{platform.machine()}, Python {platform.python_version()}")
    print("| K | M | optimum | " + " | ".join(name for name, _, _ in planners) + " |")
    print("|---|---|---|" + "---|" * len(planners))
    rng = random.Random(args.seed)
    medians: dict[str, list[float | None]] = {name: [] for name, _, _ in planners}
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        for k, m in tqdm(SIZES, desc="problems", unit="problem", file=sys.stderr, disable=None):
            rows = random_rows(k, m, rng)
            best = optimal_cost(rows)
            files = {}
            for enc in ("strips", "plain"):
                f = work / f"rows-{k}x{m}-{enc}.pddl"
                f.write_text(problem(rows, enc))
                files[enc] = f
            cells = []
            for planner_name, enc, run in planners:
                times: list[float] = []
                cost: int | None = None
                status = ""
                for _ in range(args.repeats):
                    t, c = run(DOMAIN_FILES[enc], files[enc], work, args.time_limit)
                    if isinstance(t, str):
                        status = t
                        break
                    times.append(t)
                    cost = c
                if status:
                    cells.append(f"> {args.time_limit:g} s" if status == TIMEOUT else "failed")
                    medians[planner_name].append(None)
                    continue
                med = statistics.median(times)
                medians[planner_name].append(med)
                shown = f"{med * 1000:.1f} ms" if med < 1 else f"{med:.2f} s"
                cells.append(f"{shown}, cost {cost}{' (opt)' if cost == best else ' (NOT optimal)'}")
            print(f"| {k} | {m} | {best} | " + " | ".join(cells) + " |", flush=True)
    plots.planner_times([f"{k}x{m}" for k, m in SIZES], medians)


if __name__ == "__main__":
    raise SystemExit(run_main(main))
