"""The haptics service: joint efforts in (``arm/efforts``), verdicts and blocked events out.

Every sample gets a verdict on ``haptics/verdict`` (the filtered signal, its threshold,
blocked or not), so the arm can run in step with the filter and stop a push at the
first blocked sample; the first blocked sample of an action is also announced on
``haptics/blocked``. One detector per action: a new ``action_id`` starts it afresh.
"""

from __future__ import annotations

import argparse
import logging
import math

import rerun as rr

from services.haptics.detector import BlockDetector, DetectorConfig
from shared.messages import BlockedEvent, HapticVerdict, JointEfforts, ShelfSpec
from shared.node import Node, Received, Stats
from shared.recording import at
from shared.service import serve, service_parser

log = logging.getLogger("syrepoe.haptics")


def run(node: Node, config: DetectorConfig) -> Stats:
    """Serves until ``node.stop`` is set; returns the counters. ``node.rec``: where to plot the signal."""
    keys, rec = node.keys, node.rec
    efforts = node.subscribe(keys.efforts, JointEfforts)
    blocked_events = node.publisher(keys.blocked)
    verdicts = node.publisher(keys.verdict)
    if rec is not None:  # what the three series are, once: names with units, the thesis' colours
        for entity, name, colour in (("effort", "effort norm (Nm)", (120, 120, 120)),
                                     ("filtered", "filtered, 4 Hz low-pass (Nm)", (30, 110, 220)),
                                     ("threshold", "threshold: window mean + 2.0 Nm (Nm)", (220, 30, 30))):
            rec.log(f"haptics/{entity}", rr.SeriesLines(names=name, colors=colour), static=True)
    node.ready()
    detector = BlockDetector(config)
    action: int | None = None
    reported = False
    samples = 0

    def handle(received: Received[JointEfforts]) -> None:
        nonlocal action, reported, samples
        sample = received.message
        # a new push: a new action, or sample 0 again (a new episode restarts the action ids)
        if sample.action_id != action or sample.seq == 0:
            detector.reset()
            action, reported = sample.action_id, False
        out = detector.update(sample.efforts)  # ValueError for a bad sample: rejected, the filter unchanged
        if rec is not None:
            if sample.seq == 0 and samples:  # a gap before a new push: no line joins two pushes
                at(rec, sample.action_id, max(0.0, sample.t - 1e-3))
                for entity in ("effort", "filtered", "threshold"):
                    rec.log(f"haptics/{entity}", rr.Scalars(math.nan))
            samples += 1
            rec.set_time("sample", sequence=samples)
            at(rec, sample.action_id, sample.t)  # each sample at its own time on the episode's clock
            rec.log("haptics/effort", rr.Scalars(out.effort))
            rec.log("haptics/filtered", rr.Scalars(out.filtered))
            if out.threshold is not None:
                rec.log("haptics/threshold", rr.Scalars(out.threshold))
        verdicts.put(HapticVerdict(sample.action_id, sample.seq, out.effort, out.filtered, out.threshold, out.blocked))
        if out.blocked and not reported:
            assert out.threshold is not None
            blocked_events.put(BlockedEvent(sample.action_id, sample.seq, sample.t, out.filtered, out.threshold))
            reported = True

    with node:
        node.run(efforts, handle)
    return node.stats


def main(argv: list[str] | None = None) -> int:
    """``syrepoe-haptics``: the service as a process."""
    ap = service_parser("haptics", __doc__, shelf=False)
    ap.add_argument("--sample-rate", type=float, default=240.0, help="effort samples per second (default 240)")
    ap.add_argument("--cutoff-hz", type=float, default=4.0)
    ap.add_argument("--threshold", type=float, default=2.0, help="Nm above the window mean (default 2.0)")
    ap.add_argument("--window", type=int, default=10, help="samples (default 10)")

    def configure(args: argparse.Namespace, _: ShelfSpec | None) -> DetectorConfig:
        return DetectorConfig(args.sample_rate, args.cutoff_hz, args.threshold, args.window)

    return serve("haptics", ap, argv, configure, run)

if __name__ == "__main__":
    raise SystemExit(main())
