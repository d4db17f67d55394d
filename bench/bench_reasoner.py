"""Benchmark: time of one reasoner update on shelves of 6, 10, 50 and 200 objects.

Each shelf is full; the model knows the front objects by sight and the rest by
inference (after a blocked push per row), the state the stacking loop spends most
of its time in. One update is what the reasoner does between two decisions: an
action result (a blocked push on a random row), an observation of the front
objects, each followed by the full analysis (conflicts, manipulability
propagation, occluded-object inference), and the row-abstraction query with the
shelf-done check. Prints median and p99 per part, in milliseconds.

    .venv/bin/python -m bench.bench_reasoner [--updates 300] [--seed 1]
"""

from __future__ import annotations

import argparse
import platform
import random
import sys
import time
from collections.abc import Callable

from tqdm import tqdm

from bench.stats import percentile, run_main
from syrepoe.services.reasoner.world_model import WorldModel
from syrepoe.shared.messages import ObjectType, Observation, PushResult, ShelfSpec
from syrepoe.shared.shelves import knowledge_base_shelf


def _grid_shelf(rows: int, depth: int) -> ShelfSpec:
    ot = ObjectType("sim_box", 0.06, 0.06, 0.15)
    return ShelfSpec(width=rows * 0.15, depth=depth * 0.06, capacity=rows * depth, inter_row_distance=0.09,
                     object_type=ot, name=f"shelf_{rows}x{depth}")


SHELVES: list[tuple[str, Callable[[], ShelfSpec]]] = [
    ("6 (real, 2x3)", lambda: knowledge_base_shelf("real_shelf")),
    ("10 (simulated, 2x5)", lambda: knowledge_base_shelf("simulated_shelf")),
    ("50 (5x10)", lambda: _grid_shelf(5, 10)),
    ("200 (20x10)", lambda: _grid_shelf(20, 10)),
]


def bench_shelf(shelf: ShelfSpec, updates: int, rng: random.Random) -> dict[str, list[float]]:
    """Times ``updates`` updates on a full shelf; returns the times per part in ms."""
    m = WorldModel(shelf)
    d = shelf.object_type.depth
    fronts = tuple((shelf.row_centre(r), d / 2) for r in range(shelf.rows))
    m.observe(Observation(t=0.0, poses=fronts))
    for r, (x, y) in enumerate(fronts):
        m.apply_action(PushResult(t=0.1 + r * 1e-3, x=x, y=y, distance=d, success=False))
    assert len(m.objects()) == shelf.capacity, "the set-up should infer every hidden object"
    times: dict[str, list[float]] = {"action": [], "observation": [], "rows+done": [], "update": []}
    t = 1.0
    for _ in range(updates):
        x, y = rng.choice(fronts)
        noisy = tuple((fx + rng.uniform(-0.002, 0.002), fy + rng.uniform(-0.002, 0.002)) for fx, fy in fronts)
        t0 = time.perf_counter()
        m.apply_action(PushResult(t=t, x=x, y=y, distance=d, success=False))
        t1 = time.perf_counter()
        m.observe(Observation(t=t + 0.5, poses=noisy))
        t2 = time.perf_counter()
        m.rows()
        m.done()
        t3 = time.perf_counter()
        times["action"].append((t1 - t0) * 1e3)
        times["observation"].append((t2 - t1) * 1e3)
        times["rows+done"].append((t3 - t2) * 1e3)
        times["update"].append((t3 - t0) * 1e3)
        t += 1.0
    assert len(m.objects()) == shelf.capacity and m.done()
    return times


def main() -> None:
    """Runs the benchmark and prints a Markdown table."""
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--updates", type=int, default=300, help="updates timed per shelf (default 300)")
    ap.add_argument("--seed", type=int, default=1, help="the first seed (default 1)")
    args = ap.parse_args()
    rng = random.Random(args.seed)
    print(f"# reasoner update, {args.updates} updates per shelf, seed {args.seed}; "
          f"{platform.processor() or platform.machine()}, Python {platform.python_version()}")
    print("| objects | action p50 | action p99 | observation p50 | observation p99 | rows+done p50 "
          "| update p50 (ms) | update p99 (ms) |")
    print("|---|---|---|---|---|---|---|---|")
    for label, make in tqdm(SHELVES, desc="shelves", unit="shelf", file=sys.stderr, disable=None):
        ts = bench_shelf(make(), args.updates, rng)
        print(f"| {label} | {percentile(ts['action'], .5):.3f} | {percentile(ts['action'], .99):.3f} "
              f"| {percentile(ts['observation'], .5):.3f} | {percentile(ts['observation'], .99):.3f} "
              f"| {percentile(ts['rows+done'], .5):.3f} "
              f"| {percentile(ts['update'], .5):.3f} | {percentile(ts['update'], .99):.3f} |")


if __name__ == "__main__":
    raise SystemExit(run_main(main))
