"""Benchmark: the general planner beside Fast Downward on the planning competitions' instances.

The fixed set of :mod:`bench.ipc` (extract it first), the same limits for every planner, one
run each, every plan replayed by the lifted validator (``syrepoe.planning.validate``, which does not use
the planner's grounding) before it counts. Optimal: ``syrepoe plan`` A* with LM-cut against Fast
Downward's ``astar(lmcut())``, and the costs compared where both solved. Satisficing: ``syrepoe
plan --search lama`` and GBFS with h^FF against Fast Downward's ``lama-first``. Wall time of the
whole process (start-up, parsing, grounding, search). Results go to a JSON-lines file as they
come (a run already there is not repeated: a long benchmark can be resumed).

    .venv/bin/python -m bench.ipc GIT_DIR --out out/ipc
    .venv/bin/python -m bench.bench_ipc --ipc out/ipc [--time-limit 60] [--memory-limit 4096] [--jobs 1]

Needs the bench extra (Fast Downward from up-fast-downward):
``.venv/bin/pip install -c constraints.txt -e '.[bench]'``. Prints Markdown tables.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import platform
import re
import statistics
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from bench.ipc import DOMAINS, domain_of
from bench.stats import run_main
from syrepoe.planning.pddl import PddlError, parse_domain, parse_problem
from syrepoe.planning.validate import validate

ROOT = Path(__file__).resolve().parents[1]
CONFIGS = ("syrepoe A* LM-cut", "FD astar(lmcut())", "syrepoe lama", "syrepoe GBFS h^FF", "FD lama-first")


def _fd_driver() -> Path:
    spec = importlib.util.find_spec("up_fast_downward")
    if spec is None or spec.origin is None:
        raise SystemExit("up-fast-downward is not installed: bash scripts/setup.sh --bench")
    return Path(spec.origin).parent / "downward" / "fast-downward.py"


def command(config: str, domain: Path, problem: Path, plan: Path, limit: int, memory: int) -> list[str]:
    """The command line of one run."""
    syrepoe = [str(ROOT / ".venv/bin/syrepoe"), "plan", str(domain), str(problem), "--plan-file", str(plan),
               "--time-limit", str(limit), "--memory-limit", str(memory), "--statistics"]
    # Fast Downward only where a configuration is one of its own (it is an optional extra)
    fd = [] if not config.startswith("FD") else [
        sys.executable, str(_fd_driver()), "--plan-file", str(plan), "--overall-time-limit", f"{limit}s",
        "--overall-memory-limit", f"{memory}M"]
    return {
        "syrepoe A* LM-cut": [*syrepoe, "--search", "astar", "--heuristic", "lmcut"],
        "syrepoe lama": [*syrepoe, "--search", "lama"],
        "syrepoe GBFS h^FF": [*syrepoe, "--search", "gbfs", "--heuristic", "hff"],
        "FD astar(lmcut())": [*fd, str(domain), str(problem), "--search", "astar(lmcut())"],
        "FD lama-first": [*fd, "--alias", "lama-first", str(domain), str(problem)],
    }[config]


EXPANDED = (re.compile(r"expanded (\d+),"), re.compile(r"Expanded (\d+) state"))  # syrepoe's, Fast Downward's


def run_one(config: str, domain: Path, problem: Path, limit: int, memory: int) -> dict[str, object]:
    """One run: exit code, wall seconds, the plan's validated cost (None: no valid plan) and the
    states the search expanded (as the planner reports them; None when it ran out)."""
    with tempfile.TemporaryDirectory() as tmp:
        plan = Path(tmp) / "plan"
        t0 = time.perf_counter()
        try:
            p = subprocess.run(command(config, domain, problem, plan, limit, memory), cwd=tmp, capture_output=True,
                               text=True, timeout=limit + 30, check=False)
            code = p.returncode
            found = [m for pattern in EXPANDED for m in pattern.findall(p.stdout + p.stderr)]
            expanded = int(found[-1]) if found else None
        except subprocess.TimeoutExpired:
            code, expanded = -9, None  # the limit did not hold: killed 30 s after it
        seconds = time.perf_counter() - t0
        cost: int | None = None
        valid = None
        # Fast Downward's lama-first writes plan.1, plan.2, ... when it improves; first-solution: plan
        files = sorted(Path(tmp).glob("plan*"))
        if code == 0 and files:
            lines = [ln.strip() for ln in files[-1].read_text().splitlines() if ln.strip().startswith("(")]
            d = parse_domain(domain.read_text(), str(domain))
            v = validate(d, parse_problem(problem.read_text(), d, str(problem)), lines)
            valid, cost = v.valid, v.cost if v.valid else None
    return {"config": config, "code": code, "seconds": round(seconds, 3), "cost": cost, "valid": valid,
            "expanded": expanded}


def main(argv: list[str] | None = None) -> int:
    """Runs every configuration on every instance, then prints the tables."""
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--ipc", type=Path, default=Path("out/ipc"), help="the extracted instances (bench.ipc)")
    ap.add_argument("--time-limit", type=int, default=60, help="seconds per run (default 60)")
    ap.add_argument("--memory-limit", type=int, default=4096, help="MiB per run (default 4096)")
    ap.add_argument("--instances", type=int, default=5, help="the first N instances of each domain")
    ap.add_argument("--results", type=Path, default=Path("out/bench_ipc.jsonl"), help="the runs, one JSON line each")
    ap.add_argument("--configs", default=",".join(CONFIGS), help="comma-separated, of: " + ", ".join(CONFIGS))
    ap.add_argument("--jobs", type=int, default=1, help="runs at once (one core each: at most the cores)")
    ap.add_argument("--domains", help="comma-separated names (default the whole fixed set)")
    ap.add_argument("--report", action="store_true", help="only print the tables of the results there are")
    args = ap.parse_args(argv)
    # every run has a temporary folder of its own as its working directory: the paths must not be relative
    args.ipc, args.results = args.ipc.resolve(), args.results.resolve()
    configs = args.configs.split(",")
    if unknown := [c for c in configs if c not in CONFIGS]:
        ap.error(f"unknown configuration {unknown[0]!r}")
    names = args.domains.split(",") if args.domains else list(DOMAINS)
    done: dict[tuple[str, int, str], dict[str, object]] = {}
    if args.results.exists():
        for line in args.results.read_text().splitlines():
            r = json.loads(line)
            if r["time_limit"] == args.time_limit:
                done[(r["domain"], r["instance"], r["config"])] = r
    todo = [] if args.report else [(name, n, c) for name in names for n in range(1, args.instances + 1)
                                   for c in configs if (name, n, c) not in done]
    for name in names:
        try:
            parse_domain(domain_of(args.ipc / name, 1).read_text())
        except (OSError, PddlError) as e:
            raise SystemExit(f"{args.ipc / name}: {e} (extract the instances first: python -m bench.ipc)") from None
    args.results.parent.mkdir(parents=True, exist_ok=True)

    def task(item: tuple[str, int, str]) -> dict[str, object]:
        name, n, c = item
        folder = args.ipc / name
        r = run_one(c, domain_of(folder, n), folder / f"instance-{n}.pddl", args.time_limit, args.memory_limit)
        r |= {"domain": name, "instance": n, "time_limit": args.time_limit}
        print(f"{name} {n} {c}: code {r['code']}, {r['seconds']} s, cost {r['cost']}", file=sys.stderr, flush=True)
        return r

    with ThreadPoolExecutor(max_workers=args.jobs) as pool, args.results.open("a") as out:
        for r in pool.map(task, todo):
            out.write(json.dumps(r) + "\n")
            out.flush()
            done[(str(r["domain"]), int(r["instance"]), str(r["config"]))] = r  # type: ignore[call-overload]
    report(done, names, configs, args)
    return 0


def report(done: dict[tuple[str, int, str], dict[str, object]], names: list[str], configs: list[str],
           args: argparse.Namespace) -> None:
    """Coverage per domain, times beside Fast Downward's, the optimal costs compared."""
    def solved(r: dict[str, object] | None) -> bool:
        return r is not None and r["code"] == 0 and bool(r["valid"])

    print(f"Time limit {args.time_limit} s, memory {args.memory_limit} MiB, {args.instances} instances per domain; "
          f"{platform.node()}, {platform.python_version()}\n")
    print("| domain | " + " | ".join(configs) + " |")
    print("|---" * (len(configs) + 1) + "|")
    totals = dict.fromkeys(configs, 0)
    for name in names:
        cells = []
        for c in configs:
            k = sum(solved(done.get((name, n, c))) for n in range(1, args.instances + 1))
            totals[c] += k
            cells.append(str(k))
        print(f"| {name} | " + " | ".join(cells) + " |")
    print("| **total** | " + " | ".join(f"**{totals[c]}**" for c in configs) + " |\n")
    for c in configs:
        ran = [r for (_, _, cc), r in done.items() if cc == c]
        if ran and totals[c] == 0:  # every run failed: likely the set-up, not the planner
            codes = sorted({str(r["code"]) for r in ran})
            print(f"warning: {c} solved none of its {len(ran)} runs (exit codes {', '.join(codes)}): see "
                  f"{args.results}", file=sys.stderr)
    print("Median seconds per domain over the instances every configuration solved (n: how many):\n")
    print("| domain | n | " + " | ".join(configs) + " |")
    print("|---" * (len(configs) + 2) + "|")
    for name in names:
        common = [n for n in range(1, args.instances + 1) if all(solved(done.get((name, n, c))) for c in configs)]
        cells = [f"{statistics.median(float(done[(name, n, c)]['seconds']) for n in common):.2f}"  # type: ignore[arg-type]
                 if common else "-" for c in configs]
        print(f"| {name} | {len(common)} | " + " | ".join(cells) + " |")
    print()
    invalid = [k for k, r in done.items() if r["code"] == 0 and r["valid"] is False]
    print(f"Invalid plans: {len(invalid)} {invalid[:5]}")
    overshoot = [(k, r["seconds"]) for k, r in done.items() if float(r["seconds"]) > args.time_limit + 1  # type: ignore[arg-type]
                 and k[2].startswith("syrepoe")]
    print(f"syrepoe runs over the time limit + 1 s: {len(overshoot)} {overshoot[:5]}")
    for mine, theirs in (("syrepoe A* LM-cut", "FD astar(lmcut())"), ("syrepoe lama", "FD lama-first"),
                         ("syrepoe GBFS h^FF", "FD lama-first")):
        if mine not in configs or theirs not in configs:
            continue
        ratios, cheaper, equal, dearer, differ = [], 0, 0, 0, []
        for name in names:
            for n in range(1, args.instances + 1):
                a, b = done.get((name, n, mine)), done.get((name, n, theirs))
                if not (solved(a) and solved(b)):
                    continue
                assert a is not None and b is not None
                ta, tb = float(a["seconds"]), float(b["seconds"])  # type: ignore[arg-type]
                if max(ta, tb) >= 1.0:
                    ratios.append(ta / tb)
                ca, cb = int(a["cost"]), int(b["cost"])  # type: ignore[call-overload]
                cheaper, equal, dearer = cheaper + (ca < cb), equal + (ca == cb), dearer + (ca > cb)
                if mine.startswith("syrepoe A*") and ca != cb:
                    differ.append((name, n, ca, cb))
        med = f"{statistics.median(ratios):.2f}x" if ratios else "-"
        print(f"{mine} / {theirs}: both solved {cheaper + equal + dearer}; where one took >= 1 s ({len(ratios)} runs) "
              f"median time ratio {med}; cost: {cheaper} cheaper, {equal} equal, {dearer} dearer"
              + (f"; OPTIMAL COSTS DIFFER: {differ}" if differ else ""))


if __name__ == "__main__":
    raise SystemExit(run_main(main))
