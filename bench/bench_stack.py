"""Benchmark: seeded episodes through the real processes, SyRePOE beside a vision-only baseline.

Each episode starts the router and the five services (``syrepoe episode``), on a shelf
from the thesis' generator (Sec. 4.3.3), and runs until the reasoner says done or a
bound is hit. The same seeds run twice: with haptic inference (SyRePOE) and without
(the reasoner takes every push as successful). Reported per shelf and mode: success
(the shelf is full and the reasoner said done), exact world model (every row's count
equals the ground truth), situational awareness (known / present objects), actions
against an oracle's minimum (the row abstraction's optimum on the true rows), decision
latency across the processes (p50, p99), and episodes per second including the
processes' start-up. "Mean actions / oracle's" is the mean number of actions of the
successful episodes over the oracle's mean on the same episodes.

    .venv/bin/python -m bench.bench_stack [--episodes 30] [--sizes 2x3,2x5,5x10]
"""

from __future__ import annotations

import argparse
import json
import platform
import random
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from services.arm.kinematic import KinematicWorld, generate
from services.planner.rows import Row
from shared.ontology import grid_shelf

ROOT = Path(__file__).resolve().parents[1]


def oracle_actions(world: KinematicWorld) -> int:
    """The fewest actions that fill the shelf for someone who sees everything: the row
    abstraction's optimum on the true rows (front occupied by the same rule as the
    reasoner's, blocked when the front object cannot go back one object depth)."""
    shelf = world.shelf
    d, margin = shelf.object_type.depth, 0.2 * shelf.object_type.depth
    total = 0
    for r, n in enumerate(world.row_counts()):
        front = world.front_object(r)
        occupied = front is not None and world.objects[front][1] - d / 2 < d - margin
        blocked = occupied and front is not None and world.free_travel(front, {}) < d - 1e-9
        total += Row(min(n, shelf.row_capacity), occupied, blocked, shelf.row_capacity).optimal_cost()
    return total


def _pct(xs: list[float], q: float) -> float:
    s = sorted(xs)
    return s[min(len(s) - 1, round(q * (len(s) - 1)))] if s else float("nan")


def run(rows: int, depth: int, seed: int, vision_only: bool, logs: Path) -> dict[str, object]:
    cmd = [str(ROOT / ".venv/bin/syrepoe"), "episode", "--rows", str(rows), "--depth", str(depth), "--random",
           "--seed", str(seed), "--json", "--log-dir", str(logs), "--max-actions", str(8 * rows * depth + 10),
           "--no-record"]
    if vision_only:
        cmd.append("--vision-only")
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=600, check=False)
    if not p.stdout.strip():
        return {"success": False, "error": p.stderr.strip()[-300:], "actions": [], "decision_ms": []}
    report: dict[str, object] = json.loads(p.stdout)
    return report


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--episodes", type=int, default=30, help="episodes per shelf and mode (default 30)")
    ap.add_argument("--sizes", default="2x3,2x5,5x10")
    ap.add_argument("--first-seed", type=int, default=1)
    args = ap.parse_args()
    sizes = [tuple(int(v) for v in s.split("x")) for s in args.sizes.split(",")]
    print(f"# {args.episodes} episodes per shelf and mode, seeds {args.first_seed}.."
          f"{args.first_seed + args.episodes - 1}; {platform.machine()}, Python {platform.python_version()}")
    print("| shelf | mode | episodes | success | exact world model | known / present | mean actions / oracle's "
          "| decision p50 (ms) | decision p99 (ms) | episodes/s |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as tmp:
        for rows, depth in sizes:
            shelf = grid_shelf(rows, depth)
            oracle = {s: oracle_actions(generate(shelf, random.Random(s)))
                      for s in range(args.first_seed, args.first_seed + args.episodes)}
            for vision_only in (False, True):
                t0 = time.monotonic()
                reports = [run(rows, depth, s, vision_only, Path(tmp)) for s in oracle]
                elapsed = time.monotonic() - t0
                ok = [r for r in reports if r["success"]]
                exact = [r for r in reports if r.get("world_model") and r["world_model"] == r.get("ground_truth")]
                known = sum(int(r.get("objects_known", 0)) for r in reports)  # type: ignore[call-overload]
                present = sum(int(r.get("objects_present", 0)) for r in reports)  # type: ignore[call-overload]
                done = [(len(r["actions"]), oracle[s]) for s, r in zip(oracle, reports, strict=True)  # type: ignore[arg-type]
                        if r["success"]]
                # mean actions against the oracle's mean, over the successful episodes
                ratio = sum(a for a, _ in done) / max(1, sum(o for _, o in done))
                lat = [float(x) for r in reports for x in r["decision_ms"]]  # type: ignore[attr-defined]
                n = len(reports)
                print(f"| {rows}x{depth} | {'vision only' if vision_only else 'SyRePOE'} | {n} "
                      f"| {100 * len(ok) / n:.0f}% | {100 * len(exact) / n:.0f}% "
                      f"| {100 * known / max(1, present):.1f}% "
                      f"| {ratio:.3f} "
                      f"| {_pct(lat, 0.5):.1f} | {_pct(lat, 0.99):.1f} | {n / elapsed:.2f} |", flush=True)
                for s, r in zip(oracle, reports, strict=True):
                    if not r["success"]:
                        print(f"  seed {s}: {str(r.get('error', ''))[:160]}", file=sys.stderr)


if __name__ == "__main__":
    main()
