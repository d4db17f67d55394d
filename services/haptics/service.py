"""The haptics service: joint efforts in (``arm/efforts``), verdicts and blocked events out.

Every sample gets a verdict on ``haptics/verdict`` (the filtered signal, its threshold,
blocked or not), so the arm can run in step with the filter and stop a push at the
first blocked sample; the first blocked sample of an action is also announced on
``haptics/blocked``. One detector per action: a new ``action_id`` starts it afresh.
"""

from __future__ import annotations

import argparse
import logging
import queue
import threading

import rerun as rr
import zenoh

from services.haptics.detector import BlockDetector, DetectorConfig
from shared.bus import Stats, publisher
from shared.keys import Keys
from shared.messages import BlockedEvent, HapticVerdict, JointEfforts, ShelfSpec
from shared.service import ServiceContext, serve, service_parser
from shared.wire import WireError, decode, encode

log = logging.getLogger("syrepoe.haptics")


def run(session: zenoh.Session, keys: Keys, config: DetectorConfig, stop: threading.Event,
        rec: rr.RecordingStream | None = None) -> Stats:
    """Serves until ``stop`` is set; returns the counters. ``rec``: where to plot the signal."""
    stats = Stats("haptics")
    inbox: queue.Queue[bytes] = queue.Queue()
    sub = session.declare_subscriber(keys.efforts, lambda s: inbox.put(s.payload.to_bytes()))
    pub = publisher(session, keys.blocked)
    verdicts = publisher(session, keys.verdict)
    stats_q = stats.serve(session, keys)
    token = session.liveliness().declare_token(keys.alive("haptics"))  # last: alive means ready
    detector = BlockDetector(config)
    action: int | None = None
    reported = False
    samples = 0
    try:
        while not stop.is_set():
            try:
                payload = inbox.get(timeout=0.1)
            except queue.Empty:
                continue
            try:
                sample = decode(payload, JointEfforts, keys.efforts)
                # a new push: a new action, or sample 0 again (a new episode restarts the action ids)
                if sample.action_id != action or sample.seq == 0:
                    detector.reset()
                    action, reported = sample.action_id, False
                out = detector.update(sample.efforts)
            except (WireError, ValueError) as e:
                stats.reject(keys.efforts, str(e))
                continue
            stats.accept(keys.efforts)
            if rec is not None:
                samples += 1
                rec.set_time("sample", sequence=samples)
                rec.set_time("action", sequence=sample.action_id)
                rec.log("haptics/effort", rr.Scalars(out.effort))
                rec.log("haptics/filtered", rr.Scalars(out.filtered))
                if out.threshold is not None:
                    rec.log("haptics/threshold", rr.Scalars(out.threshold))
            verdicts.put(encode(HapticVerdict(sample.action_id, sample.seq, out.effort, out.filtered, out.threshold,
                                              out.blocked)))
            if out.blocked and not reported:
                assert out.threshold is not None
                pub.put(encode(BlockedEvent(sample.action_id, sample.seq, sample.t, out.filtered, out.threshold)))
                reported = True
    finally:
        token.undeclare()
        stats_q.undeclare()
        sub.undeclare()
        pub.undeclare()
        verdicts.undeclare()
    return stats


def main(argv: list[str] | None = None) -> int:
    """``syrepoe-haptics``: the service as a process."""
    ap = service_parser("haptics", __doc__, shelf=False)
    ap.add_argument("--sample-rate", type=float, default=240.0, help="effort samples per second (default 240)")
    ap.add_argument("--cutoff-hz", type=float, default=4.0)
    ap.add_argument("--threshold", type=float, default=2.0, help="Nm above the window mean (default 2.0)")
    ap.add_argument("--window", type=int, default=10, help="samples (default 10)")

    def configure(args: argparse.Namespace, _: ShelfSpec | None) -> DetectorConfig:
        return DetectorConfig(args.sample_rate, args.cutoff_hz, args.threshold, args.window)

    def body(ctx: ServiceContext, config: DetectorConfig) -> int:
        run(ctx.session, ctx.keys, config, ctx.stop, ctx.rec)
        return 0

    return serve("haptics", ap, argv, configure, body)

if __name__ == "__main__":
    raise SystemExit(main())
