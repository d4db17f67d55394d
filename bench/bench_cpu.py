"""Benchmark: a run of the whole stack in wall time and in CPU time, for one checkout or two in turns.

On a 2-core machine the wall time of a run moves with whatever else the machine does; the CPU
time every process of the run spent (the launcher and each service it waited for:
``getrusage(RUSAGE_CHILDREN)``) moves much less. Two checkouts (each with its own ``.venv``, e.g.
a worktree of an earlier commit) are measured in turns, so that a drift of the machine falls on
both alike. Per run: ``syrepoe episode --random --seed 1 --rows R --depth D --episodes N --json
--no-record``; then the start-up: single-episode runs (start, one episode, stop), the report's
``seconds``, and the CPU they took.

    .venv/bin/python -m bench.bench_cpu [--roots .,/tmp/old] [--episodes 200] [--runs 4] [--starts 10]

Byte-compile both first (``python -m compileall``): where PYTHONDONTWRITEBYTECODE is set, an
uncompiled module is compiled again at every process start.
"""

from __future__ import annotations

import argparse
import json
import platform
import resource
import statistics
import subprocess
import tempfile
import time
from pathlib import Path

from bench.stats import run_main


def run(root: Path, episodes: int, rows: int, depth: int, logs: Path) -> tuple[float, float, list[dict[str, object]]]:
    """One ``syrepoe episode --episodes N`` of the checkout at ``root``: (wall s, CPU s, reports)."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.monotonic()
    p = subprocess.run([str(root / ".venv" / "bin" / "syrepoe"), "episode", "--random", "--seed", "1", "--rows",
                        str(rows), "--depth", str(depth), "--episodes", str(episodes), "--json", "--no-record",
                        "--log-dir", str(logs), "--max-actions", str(8 * rows * depth + 10)],
                       capture_output=True, text=True, cwd=root, check=False)
    wall = time.monotonic() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime
    reports = [json.loads(line) for line in p.stdout.splitlines() if line.startswith("{")]
    if len(reports) != episodes:
        raise SystemExit(f"{root}: {len(reports)} of {episodes} reports (exit {p.returncode}): {p.stderr[-500:]}")
    return wall, cpu, reports


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--roots", default=".", help="checkouts, comma-separated, measured in turns (default this one)")
    ap.add_argument("--episodes", type=int, default=200, help="episodes per run (default 200)")
    ap.add_argument("--runs", type=int, default=4, help="runs per checkout (default 4)")
    ap.add_argument("--starts", type=int, default=10, help="single-episode runs per checkout (default 10)")
    ap.add_argument("--size", default="2x5", help="the shelf, ROWSxDEPTH (default 2x5)")
    args = ap.parse_args()
    roots = [Path(r).resolve() for r in args.roots.split(",")]
    rows, depth = (int(x) for x in args.size.split("x"))
    runs: dict[Path, list[tuple[float, float, list[dict[str, object]]]]] = {r: [] for r in roots}
    starts: dict[Path, list[tuple[float, float]]] = {r: [] for r in roots}
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(args.runs):
            for root in roots:
                runs[root].append(run(root, args.episodes, rows, depth, Path(tmp) / root.name))
        for _ in range(args.starts):
            for root in roots:
                _, cpu, (report,) = run(root, 1, rows, depth, Path(tmp) / root.name)
                starts[root].append((float(report["seconds"]), cpu))  # type: ignore[arg-type]
    print(f"# {args.runs} runs of {args.episodes} episodes ({args.size}) and {args.starts} single-episode runs per "
          f"checkout, in turns; {platform.machine()}, Python {platform.python_version()}")
    print("| checkout | episodes/s (each run) | CPU ms per episode (each run) | decision p50 (ms) | success | "
          "single-episode run: seconds median (min) | its CPU s median |")
    print("|---|---|---|---|---|---|---|")
    for root in roots:
        eps = [args.episodes / wall for wall, _, _ in runs[root]]
        cpu = [1000 * c / args.episodes for _, c, _ in runs[root]]
        decisions = sorted(float(d) for _, _, reports in runs[root] for r in reports
                           for d in r["decision_ms"])  # type: ignore[attr-defined]
        ok = sum(bool(r["success"]) for _, _, reports in runs[root] for r in reports)
        secs = [s for s, _ in starts[root]]
        start_cpu = statistics.median(c for _, c in starts[root])
        print(f"| {root} | {statistics.mean(eps):.2f} ({', '.join(f'{x:.2f}' for x in eps)}) | "
              f"{statistics.mean(cpu):.1f} ({', '.join(f'{x:.0f}' for x in cpu)}) | "
              f"{decisions[len(decisions) // 2]:.2f} | {ok}/{args.runs * args.episodes} | "
              f"{statistics.median(secs):.3f} ({min(secs):.3f}) | {start_cpu:.2f} |")


if __name__ == "__main__":
    raise SystemExit(run_main(main))
