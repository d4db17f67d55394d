"""Benchmark: seeded episodes through the real processes, SyRePOE beside a vision-only baseline.

One stack (the router and the five services, ``syrepoe episode --episodes N``) runs
all the episodes of a shelf and mode, each on a shelf from the thesis' generator
(Sec. 4.3.3), until the reasoner says done or a bound is hit; between episodes the arm
builds the next world and the reasoner starts an empty world model. The same seeds run
twice: with haptic inference (SyRePOE) and without (the reasoner takes every push as
successful). Reported per shelf and mode: success (the shelf is full and the reasoner
said done), exact world model (every row's count equals the ground truth), situational
awareness (known / present objects), actions against an oracle's minimum (a search over
places and pushes on the true world, which it sees whole), decision latency across the
processes (p50, p99), and episodes per second including the processes' start-up (once
per shelf and mode). "Mean actions / oracle's" is the mean number of actions of the
successful episodes over the oracle's mean on the same episodes.

    .venv/bin/python -m bench.bench_stack [--episodes 100] [--sizes 2x3,2x5,5x10]
"""

from __future__ import annotations

import argparse
import platform
import random
import sys
import time
from pathlib import Path

from bench import plots
from bench.stats import ROOT, percentile, run_episodes, run_main
from syrepoe.services.arm.worlds.geometry import KinematicWorld, generate
from syrepoe.shared.messages import ShelfSpec
from syrepoe.shared.shelves import grid_shelf

LOGS = ROOT / "out" / "bench-stack"


def oracle_actions(world: KinematicWorld) -> int:
    """The fewest actions that fill the shelf for someone who sees everything: per row
    (rows do not interact), a breadth-first search over place and push-back-one-depth on
    the true world's physics (a push moves the chain as far as it can, even when blocked)
    until the row holds its capacity."""
    shelf = world.shelf
    total = 0
    for r in range(shelf.rows):
        centre = shelf.row_centre(r)
        start = [o for o in world.objects if abs(o[0] - centre) < shelf.row_pitch / 2]
        total += _row_oracle(shelf, start, r)
    return total


def _row_oracle(shelf: ShelfSpec, objects: list[tuple[float, float]], row: int) -> int:
    def key(objs: list[tuple[float, float]]) -> tuple[tuple[float, float], ...]:
        return tuple(sorted((round(x, 6), round(y, 6)) for x, y in objs))

    cap, d = shelf.row_capacity, shelf.object_type.depth
    frontier, seen = [objects], {key(objects)}
    for cost in range(4 * cap + 4):
        nxt = []
        for objs in frontier:
            if len(objs) >= cap:
                return cost
            for action in ("place", "push"):
                w = KinematicWorld(shelf)
                w.objects = list(objs)
                if action == "place":
                    w.place(row)
                else:
                    w.push(row, d)
                k = key(w.objects)
                if k not in seen:
                    seen.add(k)
                    nxt.append(w.objects)
        frontier = nxt
    raise ValueError(f"row {row}: no sequence of places and pushes fills it ({objects})")


def run(rows: int, depth: int, seeds: range, vision_only: bool, logs: Path) -> list[dict[str, object]]:
    """The episodes of ``seeds`` on one stack (its processes start once; the arm and the
    reasoner are reset between episodes); one report per seed, a failed one if it did not run."""
    reports_list, stderr = run_episodes(rows, depth, seeds, logs, *(["--vision-only"] if vision_only else []),
                                        timeout_per_episode=600)
    reports = {int(r["seed"]): r for r in reports_list}  # type: ignore[call-overload]
    missing = {"success": False, "error": stderr.strip()[-300:] or "did not run", "actions": [], "decision_ms": []}
    return [reports.get(s, missing) for s in seeds]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--episodes", type=int, default=100, help="episodes per shelf and mode (default 100)")
    ap.add_argument("--sizes", default="2x3,2x5,5x10",
                    help="shelf sizes ROWSxDEPTH, comma-separated (default 2x3,2x5,5x10)")
    ap.add_argument("--first-seed", type=int, default=1, help="the first episode's seed (default 1)")
    ap.add_argument("--modes", default="syrepoe,vision-only", help="syrepoe and/or vision-only (default both)")
    plots.add_option(ap)
    args = ap.parse_args()
    plots.configure(args.figures)
    modes = args.modes.split(",")
    if not set(modes) <= {"syrepoe", "vision-only"}:
        ap.error(f"--modes: expected syrepoe and/or vision-only, got {args.modes!r}")
    sizes = [tuple(int(v) for v in s.split("x")) for s in args.sizes.split(",")]
    print(f"# {args.episodes} episodes per shelf and mode, seeds {args.first_seed}.."
          f"{args.first_seed + args.episodes - 1}; {platform.machine()}, Python {platform.python_version()}")
    print("| shelf | mode | episodes | success | exact world model | known / present | mean actions / oracle's "
          "| decision p50 (ms) | decision p99 (ms) | episodes/s |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    print(f"# the services' logs: {LOGS}", file=sys.stderr)
    latencies: dict[str, list[float]] = {}
    against_oracle: dict[str, list[tuple[int, int]]] = {}
    for rows, depth in sizes:
        shelf = grid_shelf(rows, depth)
        oracle = {s: oracle_actions(generate(shelf, random.Random(s)))
                  for s in range(args.first_seed, args.first_seed + args.episodes)}
        for vision_only in [m == "vision-only" for m in modes]:
            t0 = time.monotonic()
            reports = run(rows, depth, range(args.first_seed, args.first_seed + args.episodes), vision_only,
                          LOGS / f"{rows}x{depth}-{'vision-only' if vision_only else 'syrepoe'}")
            elapsed = time.monotonic() - t0
            ok = [r for r in reports if r["success"]]
            exact = [r for r in reports if r.get("model_exact")]
            known = sum(int(r.get("objects_known", 0)) for r in reports)  # type: ignore[call-overload]
            present = sum(int(r.get("objects_present", 0)) for r in reports)  # type: ignore[call-overload]
            done = [(len(r["actions"]), oracle[s]) for s, r in zip(oracle, reports, strict=True)  # type: ignore[arg-type]
                    if r["success"]]
            # mean actions against the oracle's mean, over the successful episodes
            ratio = sum(a for a, _ in done) / max(1, sum(o for _, o in done))
            lat = [float(x) for r in reports for x in r["decision_ms"]]  # type: ignore[attr-defined]
            n = len(reports)
            print(f"| {rows}x{depth} | {'vision only' if vision_only else 'SyRePOE'} | {n} "
                  f"| {100 * len(ok) / n:.1f}% | {100 * len(exact) / n:.1f}% "
                  f"| {100 * known / max(1, present):.1f}% "
                  f"| {ratio:.3f} "
                  f"| {percentile(lat, 0.5):.1f} | {percentile(lat, 0.99):.1f} | {n / elapsed:.2f} |", flush=True)
            for s, r in zip(oracle, reports, strict=True):
                if not r["success"]:
                    print(f"  seed {s}: {r.get('error', '')}", file=sys.stderr)
            label = f"{rows}x{depth} {'vision only' if vision_only else 'SyRePOE'}"
            latencies[label], against_oracle[label] = lat, done
    plots.decision_latency(latencies)
    plots.actions_against_oracle(against_oracle)


if __name__ == "__main__":
    raise SystemExit(run_main(main))
