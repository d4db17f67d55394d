"""Benchmark: the successor generator against a scan of every action, per state.

States along a seeded random walk (200 steps) on competition instances extracted by
:mod:`bench.ipc`; the time per state of each way to find the applicable actions and their
successors (the same lists: tests/planning/test_successors.py).

    .venv/bin/python -m bench.bench_successors [--ipc out/ipc]
"""

from __future__ import annotations

import argparse
import random
import time
from pathlib import Path

from bench.ipc import domain_of
from bench.stats import run_main
from syrepoe.planning.grounding import Task, ground
from syrepoe.planning.pddl import parse_domain, parse_problem
from syrepoe.planning.successors import SuccessorGenerator

CASES = [("logistics98", 3), ("grid98", 5), ("parking11", 3), ("tidybot11", 1), ("freecell00", 1),
         ("nomystery11", 5), ("gripper98", 5)]


def scan(task: Task, state: int) -> list[tuple[int, int]]:
    """The successors by testing every action (what the searches did before the generator)."""
    return [(i, (state & ~a.delete) | a.add) for i, a in enumerate(task.actions)
            if state & a.pre == a.pre and not state & a.pre_neg]


def main(argv: list[str] | None = None) -> int:
    """Prints one line per instance."""
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--ipc", type=Path, default=Path("out/ipc"), help="the extracted instances (bench.ipc)")
    args = ap.parse_args(argv)
    for name, n in CASES:
        folder = args.ipc / name
        d = parse_domain(domain_of(folder, n).read_text())
        task = ground(d, parse_problem((folder / f"instance-{n}.pddl").read_text(), d))
        gen = SuccessorGenerator(task)
        states, s, rng = [task.init], task.init, random.Random(1)
        for _ in range(200):
            succ = gen.successors(s)
            if not succ:
                break
            s = rng.choice(succ)[1]
            states.append(s)
        t0 = time.perf_counter()
        for s in states:
            scan(task, s)
        t1 = time.perf_counter()
        for s in states:
            gen.successors(s)
        t2 = time.perf_counter()
        print(f"{name} p{n}: {len(task.actions)} actions; scan {1e6 * (t1 - t0) / len(states):.0f} us a state, "
              f"generator {1e6 * (t2 - t1) / len(states):.0f} us, {(t1 - t0) / (t2 - t1):.1f}x")
    return 0


if __name__ == "__main__":
    raise SystemExit(run_main(main))
