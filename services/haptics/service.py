"""The haptics service: joint efforts in (``arm/efforts``), verdicts and blocked events out.

Every sample gets a verdict on ``haptics/verdict`` (the filtered signal, its threshold,
blocked or not), so the arm can run in step with the filter and stop a push at the
first blocked sample; the first blocked sample of an action is also announced on
``haptics/blocked``. One detector per push: a new ``action_id`` (or sample 0) starts it
afresh. A push that the arm's world can foresee (the kinematic one) comes as one batch
(``arm/efforts_batch``): the same verdicts, sample by sample, up to and including the first
blocked one, go back in one message (``haptics/verdicts``). A work order (``haptics/reset``)
starts the filter afresh and, at a store visit, puts the signal under the shelf's entity path.
"""

from __future__ import annotations

import argparse
import logging
import math

from services.haptics.detector import BlockDetector, DetectorConfig, DetectorSample
from shared.messages import (
    BlockedEvent,
    EpisodeReset,
    HapticVerdict,
    HapticVerdicts,
    JointEfforts,
    JointEffortsBatch,
    ShelfSpec,
    Verdict,
)
from shared.node import Node, Received, Stats
from shared.recording import at
from shared.service import serve, service_parser

log = logging.getLogger("syrepoe.haptics")


def run(node: Node, config: DetectorConfig) -> Stats:
    """Serves until ``node.stop`` is set; returns the counters. ``node.rec``: where to plot the signal."""
    keys, rec = node.keys, node.rec
    efforts = node.subscribe(keys.efforts, JointEfforts)
    node.subscribe(keys.efforts_batch, JointEffortsBatch, efforts)  # one inbox: samples and batches in order
    node.requests(keys.reset("haptics"), EpisodeReset, efforts)  # the work order: where the signal is recorded
    blocked_events = node.publisher(keys.blocked)
    verdicts = node.publisher(keys.verdict)
    batch_verdicts = node.publisher(keys.verdicts)
    def name_the_series() -> None:
        """What the three series are (static): names with units, the thesis' colours."""
        import rerun as rr

        assert rec is not None
        for entity, name, colour in (("effort", "effort norm (Nm)", (120, 120, 120)),
                                     ("filtered", "filtered, 4 Hz low-pass (Nm)", (30, 110, 220)),
                                     ("threshold", "threshold: window mean + 2.0 Nm (Nm)", (220, 30, 30))):
            rec.log(f"haptics/{entity}", rr.SeriesLines(names=name, colors=colour), static=True)

    if rec is not None:
        import rerun as rr
    named: set[str] = set()  # the entity paths (a store run's shelves) whose series are named
    node.ready()
    detector = BlockDetector(config)
    action: int | None = None
    reported = False
    samples = 0

    def judge(action_id: int, seq: int, t: float, joint_efforts: tuple[float, ...]) -> DetectorSample:
        """One sample through the filter (a new push starts it afresh), recorded; the first
        blocked one of a push is announced."""
        nonlocal action, reported, samples
        # a new push: a new action, or sample 0 again (a new episode restarts the action ids)
        if action_id != action or seq == 0:
            detector.reset()
            action, reported = action_id, False
        out = detector.update(joint_efforts)  # ValueError for a bad sample: rejected, the filter unchanged
        if rec is not None:
            if rec.root not in named:  # the first sample under this path
                name_the_series()
                named.add(rec.root)
            if seq == 0 and samples:  # a gap before a new push: no line joins two pushes
                at(rec, action_id, max(0.0, t - 1e-3))
                for entity in ("effort", "filtered", "threshold"):
                    rec.log(f"haptics/{entity}", rr.Scalars(math.nan))
            samples += 1
            rec.set_time("sample", sequence=samples)
            at(rec, action_id, t)  # each sample at its own time on the episode's clock
            rec.log("haptics/effort", rr.Scalars(out.effort))
            rec.log("haptics/filtered", rr.Scalars(out.filtered))
            if out.threshold is not None:
                rec.log("haptics/threshold", rr.Scalars(out.threshold))
        if out.blocked and not reported:
            assert out.threshold is not None
            blocked_events.put(BlockedEvent(action_id, seq, t, out.filtered, out.threshold))
            reported = True
        return out

    def handle(received: Received[JointEfforts | JointEffortsBatch | EpisodeReset]) -> None:
        nonlocal action
        m = received.message
        if isinstance(m, EpisodeReset):  # a new episode: a new filter; at a store visit, the shelf's path
            detector.reset()
            action = None
            if rec is not None:
                rec.at_order(m)
            return
        if isinstance(m, JointEfforts):
            out = judge(m.action_id, m.seq, m.t, m.efforts)
            verdicts.put(HapticVerdict(m.action_id, m.seq, out.effort, out.filtered, out.threshold, out.blocked))
            return
        # a batch: the same verdicts, sample by sample, up to and including the first blocked one
        judged = []
        for i, (t, joint_efforts) in enumerate(zip(m.times, m.efforts, strict=True)):
            out = judge(m.action_id, m.first_seq + i, t, joint_efforts)
            judged.append(Verdict(out.effort, out.filtered, out.threshold, out.blocked))
            if out.blocked:
                break
        batch_verdicts.put(HapticVerdicts(m.action_id, m.first_seq, tuple(judged)))

    with node:
        node.run(efforts, handle)
    return node.stats


def parser() -> argparse.ArgumentParser:
    """The options of ``syrepoe-haptics``."""
    ap = service_parser("haptics", __doc__, shelf=False)
    ap.add_argument("--sample-rate", type=float, default=240.0, help="effort samples per second")
    ap.add_argument("--cutoff-hz", type=float, default=4.0, help="the low-pass filter's cutoff (Hz; thesis: 4)")
    ap.add_argument("--threshold", type=float, default=2.0,
                    help="Nm above the mean of the window that make a sample blocked (thesis: 2.0)")
    ap.add_argument("--window", type=int, default=10, help="samples in the window (thesis: 10)")
    return ap


def main(argv: list[str] | None = None) -> int:
    """``syrepoe-haptics``: the service as a process."""
    ap = parser()

    def configure(args: argparse.Namespace, _: ShelfSpec | None) -> DetectorConfig:
        return DetectorConfig(args.sample_rate, args.cutoff_hz, args.threshold, args.window)

    return serve("haptics", ap, argv, configure, run)

if __name__ == "__main__":
    raise SystemExit(main())
