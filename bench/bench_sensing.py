"""Robustness to sensing noise: the world model under a noisy camera (issue 23).

One stack per condition (``syrepoe episode --random --episodes N``, kinematic) over a grid of the
sensing model: pose noise (mm at 1 m), miss rate, spurious rate; for the Kalman pose filter, the
paper's last-pose rule (``--pose-filter last``) and the vision-only baseline (``--vision-only``).
Reported per condition: success in the honest sense (the reasoner said done, the shelf is full and
the world model exact: every object in it within the pose margin, no belief without an object,
every row's count right), the largest pose error of a belief at the end (p50 and max over the
episodes), and the actions of the successful episodes over the oracle's (the fewest that stock
the true shelf, known to it). Figure: success against pose noise, a line per filter and miss rate.
"""

from __future__ import annotations

import argparse
import itertools
import platform
import random
import sys
import time

from bench import plots
from bench.bench_stack import oracle_actions
from bench.stats import ROOT, percentile, run_episodes, run_main
from syrepoe.services.arm.worlds.geometry import generate
from syrepoe.shared.shelves import grid_shelf

LOGS = ROOT / "out/bench_sensing"
MODES = {"kalman": ("--pose-filter", "kalman"), "last": ("--pose-filter", "last"),
         "vision-only": ("--pose-filter", "kalman", "--vision-only")}


def _floats(text: str) -> list[float]:
    return [float(v) for v in text.split(",")]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--episodes", type=int, default=20, help="episodes per condition (default 20)")
    ap.add_argument("--sizes", default="2x5,4x6", help="shelf sizes ROWSxDEPTH, comma-separated (default 2x5,4x6)")
    ap.add_argument("--pose-noise", default="0,2,5,10", help="pose noise values, mm at 1 m (default 0,2,5,10)")
    ap.add_argument("--miss-rate", default="0,0.05,0.1,0.2", help="miss rates (default 0,0.05,0.1,0.2)")
    ap.add_argument("--spurious-rate", default="0,0.01", help="spurious rates (default 0,0.01)")
    ap.add_argument("--modes", default="kalman,last,vision-only",
                    help="kalman, last and/or vision-only (default all three)")
    ap.add_argument("--first-seed", type=int, default=1, help="the first episode's seed (default 1)")
    plots.add_option(ap)
    args = ap.parse_args()
    plots.configure(args.figures)
    modes = args.modes.split(",")
    if not set(modes) <= set(MODES):
        ap.error(f"--modes: expected some of {', '.join(MODES)}, got {args.modes!r}")
    sizes = [tuple(int(v) for v in s.split("x")) for s in args.sizes.split(",")]
    seeds = range(args.first_seed, args.first_seed + args.episodes)
    print(f"# {args.episodes} episodes per condition, seeds {seeds.start}..{seeds.stop - 1}, kinematic; "
          f"{platform.machine()}, Python {platform.python_version()}")
    print("| shelf | filter | pose noise (mm at 1 m) | miss rate | spurious rate | success | done, not full "
          "| full, model wrong | max pose error p50 / max (mm) | actions / oracle's | seconds |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    curves: dict[str, list[tuple[float, float]]] = {}
    for rows, depth in sizes:
        shelf = grid_shelf(rows, depth)
        oracle = {s: oracle_actions(generate(shelf, random.Random(s))) for s in seeds}
        for mode, noise, miss, spurious in itertools.product(modes, _floats(args.pose_noise), _floats(args.miss_rate),
                                                             _floats(args.spurious_rate)):
            t0 = time.monotonic()
            reports, stderr = run_episodes(
                rows, depth, seeds, LOGS / f"{rows}x{depth}-{mode}-{noise:g}-{miss:g}-{spurious:g}",
                *MODES[mode], "--pose-noise", str(noise), "--miss-rate", str(miss), "--spurious-rate", str(spurious),
                timeout_per_episode=120)
            elapsed = time.monotonic() - t0
            if len(reports) < len(seeds):
                print(f"  {len(seeds) - len(reports)} episodes did not report: {stderr.strip()[-300:]}",
                      file=sys.stderr)
            n = len(seeds)
            ok = [r for r in reports if r["success"]]
            done_not_full = sum(bool(r["done_reported"]) and not r["full"] for r in reports)
            wrong = sum(bool(r["full"]) and not r["model_exact"] for r in reports)
            errors = [float(r["max_pose_error_mm"]) for r in reports if r.get("max_pose_error_mm") is not None]
            by_seed = {int(r["seed"]): r for r in reports}  # type: ignore[call-overload]
            done = [(len(by_seed[s]["actions"]), oracle[s]) for s in seeds  # type: ignore[arg-type]
                    if s in by_seed and by_seed[s]["success"]]
            ratio = sum(a for a, _ in done) / max(1, sum(o for _, o in done))
            print(f"| {rows}x{depth} | {mode} | {noise:g} | {miss:g} | {spurious:g} | {100 * len(ok) / n:.1f}% "
                  f"| {done_not_full} | {wrong} | {percentile(errors, 0.5):.1f} / {max(errors, default=0.0):.1f} "
                  f"| {ratio:.3f} | {elapsed:.1f} |", flush=True)
            if spurious == 0:
                curves.setdefault(f"{rows}x{depth} {mode}, miss {miss:g}", []).append((noise, 100 * len(ok) / n))
    plots.sensing_success(curves)
    return 0


if __name__ == "__main__":
    raise SystemExit(run_main(main))
