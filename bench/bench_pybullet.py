"""Benchmark: SyRePOE in the PyBullet world (a Franka Panda, rendered markers, real joint torques).

Two parts, per shelf (the paper's 2 x 3 milk-carton shelf and its 2 x 5 simulated shelf):

1. Episodes through the real processes: one stack (``syrepoe episode --world pybullet
   --episodes N``) runs seeded episodes from the thesis generator (Sec. 4.3.3). Reported:
   success (the shelf full and the reasoner said done), exact world model (every row's
   count equals the ground truth), haptic false triggers (pushes the arm stopped as
   blocked that the world did not block) and missed blocks (the reverse; pushes whose
   chain stops less than 3 mm short of the push's end count as neither), time from
   the block's contact to the stop (simulated ms: p50 / p95 / max), simulated time over
   wall time, wall time per episode.
2. Perception against PyBullet's ground truth, in one process: the generator's initial
   configurations of the same seeds rendered (TinyRenderer) and detected (the perception
   service's code); each detected pose against the nearest true object: median, p95, max (mm).

    .venv/bin/python -m bench.bench_pybullet [--episodes 100] [--sizes 2x3,2x5]
"""

from __future__ import annotations

import argparse
import platform
import sys

import numpy as np

from bench import plots
from bench.stats import ROOT, percentile, run_episodes, run_main
from syrepoe.services.arm.worlds import ArmConfig
from syrepoe.services.arm.worlds.pybullet import GRAZING, PyBulletArm
from syrepoe.services.perception.aruco import MarkerPerception, NoShelfMarker
from syrepoe.shared.shelves import grid_shelf


def _spread(xs: list[float]) -> str:
    return f"{percentile(xs, 0.5):.1f} / {percentile(xs, 0.95):.1f} / {max(xs, default=float('nan')):.1f}"


def pose_errors(rows: int, depth: int, seeds: range) -> tuple[list[float], int, int]:
    """Errors (mm) of every detected pose against the nearest true object; images without the
    shelf marker; detections farther than 3 cm from any object."""
    shelf = grid_shelf(rows, depth)
    perception = MarkerPerception(shelf.object_type)
    errors: list[float] = []
    no_shelf_marker = stray = 0
    for seed in seeds:
        arm = PyBulletArm(ArmConfig(shelf, None, seed, world="pybullet"))
        try:
            f = arm.frame(0)
            truth = arm.ground_truth().objects
        finally:
            arm.close()
        image = np.frombuffer(f.pixels, dtype=np.uint8).reshape(f.height, f.width)
        k = np.array([[f.fx, 0.0, f.cx], [0.0, f.fy, f.cy], [0.0, 0.0, 1.0]])
        try:
            poses = perception.detect(image, k).poses
        except NoShelfMarker:
            no_shelf_marker += 1
            continue
        for x, y in poses:
            e = min((float(np.hypot(x - tx, y - ty)) for tx, ty in truth), default=float("inf"))
            if e > 0.03:
                stray += 1
            else:
                errors.append(1000.0 * e)
    return errors, no_shelf_marker, stray


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--episodes", type=int, default=100, help="episodes per shelf (default 100)")
    ap.add_argument("--sizes", default="2x3,2x5", help="shelf sizes ROWSxDEPTH, comma-separated (default 2x3,2x5)")
    ap.add_argument("--first-seed", type=int, default=1, help="the first episode's seed (default 1)")
    ap.add_argument("--pose-noise", type=float, default=0.0,
                    help="the sensing model's pose noise, mm at 1 m (default 0)")
    ap.add_argument("--miss-rate", type=float, default=0.0, help="the sensing model's miss rate (default 0)")
    ap.add_argument("--pose-filter", choices=("kalman", "last"), default="kalman",
                    help="the world model's pose filter (default kalman)")
    plots.add_option(ap)
    args = ap.parse_args()
    plots.configure(args.figures)
    sizes = [tuple(int(v) for v in s.split("x")) for s in args.sizes.split(",")]
    print(f"# {args.episodes} episodes per shelf, seeds {args.first_seed}..{args.first_seed + args.episodes - 1}; "
          f"pose noise {args.pose_noise:g} mm at 1 m, miss rate {args.miss_rate:g}, pose filter {args.pose_filter}; "
          f"{platform.machine()}, Python {platform.python_version()}")
    sensing = ("--pose-noise", str(args.pose_noise), "--miss-rate", str(args.miss_rate),
               "--pose-filter", args.pose_filter)
    print("| shelf | episodes | success | exact world model | false triggers | missed blocks "
          "| contact to stop p50 / p95 / max (ms) | sim / wall | wall per episode (s) "
          "| pose error median / p95 / max (mm) |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    logs = ROOT / "out" / "bench-pybullet"
    print(f"# the services' logs: {logs}", file=sys.stderr)
    stops: dict[str, list[float]] = {}
    for rows, depth in sizes:
        reports, stderr = run_episodes(rows, depth, range(args.first_seed, args.first_seed + args.episodes),
                                       logs / f"{rows}x{depth}", "--world", "pybullet", *sensing,
                                       timeout_per_episode=900)
        if len(reports) < args.episodes:
            print(f"  only {len(reports)} of {args.episodes} episodes reported: {stderr.strip()[-300:]}",
                  file=sys.stderr)
        n = len(reports)
        ok = sum(bool(r["success"]) for r in reports)
        exact = sum(bool(r.get("model_exact")) for r in reports)
        pushes = [p for r in reports for p in r.get("simulation", {}).get("pushes", [])]  # type: ignore[attr-defined]
        free = [p for p in pushes if p["should_block"] is False]
        blocking = [p for p in pushes if p["should_block"] is True]
        grazing = [p for p in pushes if p["should_block"] is None]
        false_triggers = sum(p["blocked"] for p in free)
        missed = sum(not p["blocked"] for p in blocking)
        c2s = [float(p["contact_to_stop_ms"]) for p in blocking if p["blocked"] and
               p["contact_to_stop_ms"] is not None]
        sim = sum(float(r.get("simulation", {}).get("sim_time", 0.0)) for r in reports)  # type: ignore[attr-defined]
        wall = sum(float(r.get("episode_seconds", 0.0)) for r in reports)  # type: ignore[arg-type]
        errors, no_marker, stray = pose_errors(rows, depth, range(args.first_seed, args.first_seed + args.episodes))
        print(f"| {rows}x{depth} | {n} | {100 * ok / max(1, n):.1f}% | {100 * exact / max(1, n):.1f}% "
              f"| {false_triggers} / {len(free)} | {missed} / {len(blocking)} "
              f"| {_spread(c2s)} | {sim / max(wall, 1e-9):.1f}x | {wall / max(1, n):.1f} | {_spread(errors)} |",
              flush=True)
        print(f"  {rows}x{depth}: {len(grazing)} pushes grazed a block at their very end ({GRAZING * 1000:g} mm), "
              f"{sum(p['blocked'] for p in grazing)} of them stopped as blocked", file=sys.stderr)
        if no_marker or stray:
            print(f"  {rows}x{depth}: {no_marker} images without the shelf marker, {stray} detections "
                  "farther than 3 cm from any object", file=sys.stderr)
        for r in reports:
            if not r["success"]:
                print(f"  seed {r.get('seed')}: {str(r.get('error', ''))[:200]}", file=sys.stderr)
        stops[f"{rows}x{depth}"] = c2s
    plots.contact_to_stop(stops)


if __name__ == "__main__":
    raise SystemExit(run_main(main))
