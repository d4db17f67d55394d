"""Benchmark: many robots through one router. N robots, each with its own five services and
its own shelf (keys ``syrepoe/robotK/shelf1/...``), run their episodes at once through one
secure router (mutual TLS, the access control admitting robot1..robotN, each identity its own
robot's keys only). Each robot runs ``--episodes E`` seeded episodes on the kinematic world
(robot K's seeds start at K * 1000). Reported per N: success, decision latency across the
processes (p50, p99, all robots' decisions), and episodes per second of the whole fleet (from
the first service's start to the last report).

    .venv/bin/python -m bench.bench_robots [--robots 1,2,4,8] [--episodes 20] [--rows 2 --depth 5]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import threading
import time
from pathlib import Path

from bench.stats import ROOT, percentile, run_main
from syrepoe.processes import Wiring, commands, free_port
from syrepoe.shared.security import create_certificates
from syrepoe.shared.stack import STACK
from syrepoe.supervisor import BIN, stop_processes

SERVICES = STACK.where(router=False)


def fleet(n: int, episodes: int, rows: int, depth: int, logs: Path, tls: Path,
          timeout: float = 600.0) -> tuple[list[dict[str, object]], float]:
    """Runs ``n`` robots' episodes through one secure router: every report, and the wall time."""
    logs.mkdir(parents=True, exist_ok=True)
    router = f"tls/127.0.0.1:{free_port()}"
    robots = [f"robot{k}" for k in range(1, n + 1)]
    procs: dict[str, subprocess.Popen[str]] = {}  # by log name
    reports: list[dict[str, object]] = []
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}

    def spawn(argv: list[str], log: Path, capture: bool = False) -> subprocess.Popen[str]:
        out = log.open("w", encoding="utf-8")
        p = subprocess.Popen([str(BIN / argv[0]), *argv[1:]], stdout=subprocess.PIPE if capture else out,
                             stderr=out, text=True, env=env, start_new_session=True)
        procs[log.name] = p
        return p

    start = time.monotonic()
    try:
        first = commands(Wiring(router, robots[0], rows=rows, depth=depth, tls=tls))
        spawn([*first["router"], "--robots", ",".join(robots)], logs / "router.log")
        planners = []
        for k, robot in enumerate(robots, start=1):
            seed = ["--seed", str(k * 1000)]
            cmds = commands(Wiring(router, robot, rows=rows, depth=depth, tls=tls), {
                "arm": seed, "planner": ["--episodes", str(episodes), *seed,
                                         "--set", f"planner.max_actions={8 * rows * depth + 10}"]})
            for name in SERVICES:
                p = spawn(cmds[name], logs / f"{robot}-{name}.log", capture=name == "planner")
                if name == "planner":
                    planners.append(p)
        timer = threading.Timer(timeout, lambda: [p.kill() for p in planners])
        timer.start()
        try:
            for p in planners:
                out, _ = p.communicate()
                reports += [json.loads(line) for line in out.splitlines() if line.startswith("{")]
        finally:
            timer.cancel()
        return reports, time.monotonic() - start
    finally:
        stop_processes(procs)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--robots", default="1,2,4,8", help="the fleet sizes to run, comma-separated")
    ap.add_argument("--episodes", type=int, default=20, help="episodes per robot")
    ap.add_argument("--rows", type=int, default=2, help="rows of the shelf (default 2)")
    ap.add_argument("--depth", type=int, default=5, help="objects per row (default 5)")
    args = ap.parse_args(argv)
    sizes = [int(n) for n in args.robots.split(",")]
    logs = ROOT / "out" / "bench-robots"
    tls = logs / "tls"
    create_certificates(tls, [f"robot{k}" for k in range(1, max(sizes) + 1)])
    print(f"# many robots, one secure router: {args.episodes} episodes per robot on {args.rows}x{args.depth}, "
          f"{platform.node()}, {os.cpu_count()} cores, {time.strftime('%Y-%m-%d')}")
    print("| robots | episodes | success | decision p50 (ms) | decision p99 (ms) | episodes/s (fleet) |")
    print("|---|---|---|---|---|---|")
    ok_all = True
    for n in sizes:
        reports, seconds = fleet(n, args.episodes, args.rows, args.depth, logs / f"n{n}", tls)
        ok = sum(bool(r["success"]) for r in reports)
        ms = [float(d) for r in reports for d in r["decision_ms"]]  # type: ignore[attr-defined]
        ok_all &= ok == n * args.episodes
        print(f"| {n} | {len(reports)}/{n * args.episodes} | {ok} | {percentile(ms, 0.5):.2f} | "
              f"{percentile(ms, 0.99):.2f} | {len(reports) / seconds:.2f} |", flush=True)
    return 0 if ok_all else 1


if __name__ == "__main__":
    raise SystemExit(run_main(main))
