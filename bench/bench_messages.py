"""Benchmark: decode + validate time per message (``syrepoe.shared.wire.decode``), by message type.

Each message is encoded once; the figure is the median and p99 of one ``decode`` of
its bytes (msgpack parse, type and version check, every field validated), in
microseconds, over ``--repeat`` timed rounds of 100 decodes each.

    .venv/bin/python -m bench.bench_messages [--repeat 200]
"""

from __future__ import annotations

import argparse
import platform
import sys
import time

from tqdm import tqdm

from bench.stats import percentile, run_main
from syrepoe.shared.messages import (
    ArmCommand,
    ArmResult,
    CameraFrame,
    HapticVerdict,
    JointEfforts,
    ObjectState,
    Observation,
    PushResult,
    ReasonerState,
    RowState,
    WorldModelState,
)
from syrepoe.shared.wire import decode, encode


def _world_model(objects: int) -> WorldModelState:
    return WorldModelState(
        objects=tuple(ObjectState(f"object_{i}", 0.075 + 0.15 * (i % 2), 0.035 + 0.07 * (i // 2), None, "sight",
                                  float(i)) for i in range(objects)),
        rows=tuple(RowState(r, 0.075 + 0.15 * r, objects // 2, 5, True, False) for r in range(2)),
        done=False, suggestions=())


MESSAGES: list[tuple[str, object]] = [
    ("JointEfforts (7 joints)", JointEfforts(3, 17, 0.07, (4.0, -12.0, 2.0, 9.0, 0.5, 1.5, 0.2))),
    ("HapticVerdict", HapticVerdict(3, 17, 15.2, 14.9, 16.1, False)),
    ("ArmCommand", ArmCommand(4, "push", 1, 0.225, 0.035, 0.07, 0.0)),
    ("ArmResult (push)", ArmResult(4, "push", 1, PushResult(9.0, 0.225, 0.035, 0.07, False, 0.02), 4.2)),
    ("Observation (10 poses)", Observation(9.0, tuple((0.075 + 0.15 * (i % 2), 0.035 * i) for i in range(10)), 4)),
    ("ReasonerState (10 objects)", ReasonerState(4, 4, _world_model(10))),
    ("ReasonerState (50 objects)", ReasonerState(4, 4, _world_model(50))),
    ("CameraFrame (640x480)", CameraFrame(4, 9.0, 640, 480, 600.0, 600.0, 319.5, 239.5, bytes(640 * 480))),
]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeat", type=int, default=200, help="timed rounds of 100 decodes per message (default 200)")
    args = ap.parse_args()
    print(f"# decode + validate per message, microseconds; {platform.processor() or platform.machine()}, "
          f"Python {platform.python_version()}")
    print(f"{'message':<28} {'bytes':>7} {'median':>8} {'p99':>8}")
    for name, message in tqdm(MESSAGES, desc="messages", unit="type", file=sys.stderr, disable=None):
        payload = encode(message)  # type: ignore[arg-type]
        kind = type(message)
        assert decode(payload, kind) == message
        times = []
        for _ in range(args.repeat):
            start = time.perf_counter()
            for _ in range(100):
                decode(payload, kind)
            times.append((time.perf_counter() - start) / 100 * 1e6)
        print(f"{name:<28} {len(payload):>7} {percentile(times, 0.5):>8.2f} {percentile(times, 0.99):>8.2f}")


if __name__ == "__main__":
    raise SystemExit(run_main(main))
