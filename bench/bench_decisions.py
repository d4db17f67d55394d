"""Benchmark: the decision latency across the processes beside the same work in one process.

A decision is what happens between the arm's result (with the camera image taken after the
action) and the next command: perception finds the markers, the reasoner applies the result
and the observation, the planner plans on the rows. The same seeded episodes of the kinematic
world run twice:

- in one process: the arm's world, ``MarkerPerception.detect``, ``WorldModel`` and
  ``next_command`` called in turn, with the planner's fresh images before acting on an uncertain
  front object (``look_first``; the push judged by the thesis filter in the same process), each
  decision timed from the image to the command;
- through the real processes on one stack (``syrepoe episode --episodes N``): the arm's
  ``decision_ms``, from its result to the next command reaching it.

Also the first decision of a fresh stack (separate ``syrepoe episode`` runs) against a warm
one, and the episodes per second of the run through the processes (its start-up included).
Prints p50 / p99 in milliseconds and the issue's targets. ``--ros2``: the stack with the ROS 2
bridge (what it costs).

    .venv/bin/python -m bench.bench_decisions [--episodes 100] [--fresh 10] [--sizes 2x5] [--ros2]
"""

from __future__ import annotations

import argparse
import json
import platform
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import zenoh
from tqdm import tqdm

from bench.stats import ROOT, percentile, run_episodes, run_main
from syrepoe.processes import free_port
from syrepoe.services.arm.worlds import ArmConfig
from syrepoe.services.arm.worlds.kinematic import KinematicArm
from syrepoe.services.haptics.detector import BlockDetector, DetectorConfig
from syrepoe.services.perception.aruco import MarkerPerception
from syrepoe.services.planner.policy import front_object, look_first, next_command
from syrepoe.services.reasoner.world_model import WorldModel
from syrepoe.shared.bus import open_client
from syrepoe.shared.config import DEFAULTS
from syrepoe.shared.messages import ActionResult, ArmCommand, Observation, PlaceResult, SidewaysPushResult
from syrepoe.shared.shelves import grid_shelf

LOOK_AGAIN = DEFAULTS.planner.look_again / 1000.0  # m, as the planner service takes it


def in_process(rows: int, depth: int, seeds: range) -> list[float]:
    """Every decision's time (ms) with perception, reasoner and planner in this process."""
    shelf = grid_shelf(rows, depth)
    perception = MarkerPerception(shelf.object_type)
    perception.warm_up()
    times: list[float] = []
    for seed in tqdm(seeds, desc=f"in one process {rows}x{depth}", unit="episode", file=sys.stderr, disable=None):
        arm = KinematicArm(ArmConfig(shelf, None, seed))
        model = WorldModel(shelf)
        result: ActionResult | None = None
        cmd: ArmCommand | None = None
        looks: dict[str, int] = {}  # the planner's fresh images before acting on an uncertain object
        placed: set[str] = set()
        for action_id in range(8 * rows * depth + 10):
            frame = arm.frame(action_id)
            start = time.perf_counter()
            image = np.frombuffer(frame.pixels, dtype=np.uint8).reshape(frame.height, frame.width)
            k = np.array([[frame.fx, 0.0, frame.cx], [0.0, frame.fy, frame.cy], [0.0, 0.0, 1.0]])
            seen = perception.detect(image, k)
            if result is not None:
                model.apply_action(result)
            model.observe(Observation(frame.t, seen.poses, action_id))
            state = model.state()
            if cmd is not None and cmd.action == "place" and isinstance(result, PlaceResult) and result.success \
                    and (new := front_object(state, shelf, cmd.row)) is not None:
                placed.add(new.id)
            cmd = None if state.done else next_command(state, shelf, action_id + 1)
            if cmd is not None:  # as the planner does (episode.py): a look first at an uncertain front object
                cmd = look_first(state, shelf, cmd, looks, LOOK_AGAIN, placed) or cmd
            if action_id > 0:  # the first is the observation before any action, as in the stack
                times.append((time.perf_counter() - start) * 1000.0)
            if cmd is None:
                break
            if cmd.action == "observe":  # an image only
                result = None
                continue
            if cmd.action == "push":  # the thesis filter on the push's samples, to the first blocked one
                motion = arm.start_push(cmd)
                detector, n, blocked = BlockDetector(DetectorConfig()), 0, False
                for _, efforts in motion.preview():
                    n += 1
                    if detector.update(efforts).blocked:
                        blocked = True
                        break
                motion.advance(n)
                result = motion.finish(blocked)
            elif cmd.action == "place":
                result = PlaceResult(arm.clock, shelf.row_centre(cmd.row), shelf.object_type.depth / 2,
                                     arm.place(cmd.row))
            else:
                result = SidewaysPushResult(arm.clock, cmd.x, cmd.y, cmd.dx, arm.push_sideways(cmd.x, cmd.y, cmd.dx))
            arm.pass_time(0.5)
    return times


def fresh_first(rows: int, depth: int, seeds: range, logs: Path, *extra: str) -> list[float]:
    """The first decision (ms) of each of separate ``syrepoe episode`` runs (a fresh stack each;
    ``extra``: more options)."""
    out = []
    for seed in tqdm(seeds, desc=f"fresh stacks {rows}x{depth}", unit="stack", file=sys.stderr, disable=None):
        p = subprocess.run([str(ROOT / ".venv/bin/syrepoe"), "episode", "--rows", str(rows), "--depth", str(depth),
                            "--random", "--seed", str(seed), "--json", "--no-record", "--log-dir", str(logs), *extra],
                           capture_output=True, text=True, timeout=300, check=False)
        report = json.loads(p.stdout.strip().splitlines()[-1])
        if report["decision_ms"]:
            out.append(float(report["decision_ms"][0]))
    return out


class RosListener(threading.Thread):
    """A Zenoh client subscribed to every ROS 2 key of domain 0 on the router at ``port`` (which
    it waits for: the episodes' launcher starts it), counting what it hears, until :meth:`stop`."""

    def __init__(self, port: int) -> None:
        super().__init__(daemon=True)
        self.port, self.samples, self.bytes = port, 0, 0
        self.done = threading.Event()

    def heard(self, sample: zenoh.Sample) -> None:
        self.samples += 1
        self.bytes += len(sample.payload)

    def run(self) -> None:
        try:  # the stack's own client set-up, retrying until its router is up
            session = open_client(f"tcp/127.0.0.1:{self.port}", timeout=120.0, give_up=self.done)
        except ConnectionError:
            return
        subscriber = session.declare_subscriber("0/**", self.heard)
        self.done.wait()
        subscriber.undeclare()
        session.close()

    def stop(self) -> None:
        self.done.set()
        self.join(timeout=10)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--episodes", type=int, default=100, help="episodes per shelf, both ways (default 100)")
    ap.add_argument("--fresh", type=int, default=10, help="fresh stacks for the first decision (default 10)")
    ap.add_argument("--sizes", default="2x5", help="shelves, rows x depth, comma-separated (default 2x5)")
    ap.add_argument("--first-seed", type=int, default=1, help="the first seed (default 1)")
    ap.add_argument("--ros2", action="store_true", help="the stack with the ROS 2 bridge (its cost)")
    ap.add_argument("--ros2-subscriber", action="store_true",
                    help="with --ros2: a subscriber to every ROS 2 topic on the stack's router, as RViz would be "
                         "(the bridge then encodes and sends everything)")
    args = ap.parse_args()
    extra: tuple[str, ...] = ("--ros2",) if args.ros2 else ()
    print(f"# decisions, {args.episodes} episodes per shelf (seeds from {args.first_seed}), {args.fresh} fresh "
          f"stacks{'; with the ROS 2 bridge' if args.ros2 else ''}; {platform.machine()}, "
          f"Python {platform.python_version()}")
    print("| shelf | decisions | in one process p50 / p99 (ms) | across the processes p50 / p99 (ms) "
          "| p50 ratio | target p50 <= 1.5 x in-process + 1 ms | fresh first decision p50 (ms) | fresh / warm p50 "
          "| episodes/s across the processes |")
    print("|---|---|---|---|---|---|---|---|---|")
    for size in args.sizes.split(","):
        rows, depth = (int(v) for v in size.split("x"))
        seeds = range(args.first_seed, args.first_seed + args.episodes)
        local = in_process(rows, depth, seeds)
        logs = ROOT / "out/bench-decisions" / size
        listener = None
        if args.ros2 and args.ros2_subscriber:
            port = free_port()
            listener = RosListener(port)
            listener.start()
        began = time.perf_counter()
        try:
            reports, _ = run_episodes(rows, depth, seeds, logs, *extra, *(
                ("--port", str(listener.port)) if listener else ()), timeout_per_episode=60)
        finally:
            if listener is not None:
                listener.stop()
        rate = len(reports) / (time.perf_counter() - began)  # the stack's start-up included
        if listener is not None:
            print(f"# the subscriber heard {listener.samples} ROS 2 samples, {listener.bytes / 1e6:.1f} MB",
                  file=sys.stderr)
        across = [float(d) for r in reports for d in r["decision_ms"]]  # type: ignore[attr-defined]
        fresh = fresh_first(rows, depth, range(args.first_seed, args.first_seed + args.fresh), logs / "fresh", *extra)
        lp50, ap50 = percentile(local, 0.5), percentile(across, 0.5)
        target = 1.5 * lp50 + 1.0
        verdict = "met" if ap50 <= target else "not met"
        print(f"| {size} | {len(across)} | {lp50:.2f} / {percentile(local, 0.99):.2f} | {ap50:.2f} / "
              f"{percentile(across, 0.99):.2f} | {ap50 / lp50:.2f} | {target:.2f}: {verdict} "
              f"| {percentile(fresh, 0.5):.2f} | {percentile(fresh, 0.5) / ap50:.2f} | {rate:.1f} |", flush=True)


if __name__ == "__main__":
    raise SystemExit(run_main(main))
