"""The recorder: the run's Rerun recording, written by one process.

The recorded services do not load Rerun's SDK (half a second of every process's start, and of
a 5 x 10 episode's): each sends what it shows (:class:`~syrepoe.shared.messages.Shown`, made
with :data:`syrepoe.shared.recording.Rerun`) on ``<service>/record``, and the recorder logs it
into one file with the views' blueprint, and live to a viewer (``--connect``); nothing is merged
afterwards. It takes the work orders (the planner's first waits for it, so nothing shown is sent
before it listens), and at its stop waits for every service's last message (at most
``--drain`` s: a service killed without one is named in its log). A message Rerun refuses is
counted as rejected with why, and the rest goes on.
"""

from __future__ import annotations

import argparse
import logging
import os
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

from syrepoe.shared import argtypes
from syrepoe.shared.config import StackConfig
from syrepoe.shared.messages import EpisodeReset, ShelfSpec, Shown, ShownEnd
from syrepoe.shared.node import Inbox, Node, Received
from syrepoe.shared.recording import apply, blueprint, part_path, store_blueprint, stream_to
from syrepoe.shared.service import serve, service_parser
from syrepoe.shared.stack import RECORDER, STACK

if TYPE_CHECKING:
    import rerun as rr

log = logging.getLogger("syrepoe.recorder")
RECORDER_STACK = STACK.plus(RECORDER)
DRAIN = 5.0  # s the recorder waits at its stop for the services' last messages


@dataclass(frozen=True)
class RecorderConfig:
    """Where the recording goes (``out``: the file; ``connect``: a live viewer's gRPC server; at
    least one), its id, and its blueprint's layout: ``scene`` the PyBullet world's 3D view,
    ``shelves`` a store run's tabs (none: one shelf)."""

    recording_id: str
    out: Path | None = None
    connect: str | None = None
    scene: bool = False
    shelves: tuple[str, ...] = ()
    expect: tuple[str, ...] = ()  # the services whose last message it waits for at its stop
    drain: float = DRAIN

    def __post_init__(self) -> None:
        if self.out is None and self.connect is None:
            raise ValueError("the recorder needs --out FILE or --connect URL (or both)")


@dataclass
class Recorder:
    """What came, into ``stream``: the services that showed something (by service and process)
    and those whose last message came; ``expect``: services waited for even if nothing of theirs came."""

    stream: rr.RecordingStream
    expect: tuple[str, ...] = ()
    shown: set[tuple[str, int]] = field(default_factory=set)
    ended: set[tuple[str, int]] = field(default_factory=set)
    messages: int = 0

    def handle(self, received: Received[Shown | EpisodeReset]) -> None:
        """Logs one service's message; ValueError (counted as rejected by the node) if Rerun refuses it."""
        m = received.message
        if isinstance(m, EpisodeReset):  # the work order: answered by the node (echoed); nothing to do
            return
        # <prefix>/<service>/record: that service's row alone may publish there (the wildcard: anyone's)
        sender = received.key.rsplit("/", 2)[-2] if received.key.endswith("/record") else "*"
        if sender not in ("*", m.service):
            raise ValueError(f"{received.key}: a message that says it is {m.service}'s came on {sender}'s key")
        who = (m.service, m.instance)
        self.shown.add(who)
        self.messages += 1
        if isinstance(m.what, ShownEnd):
            self.ended.add(who)
            return
        apply(self.stream, m)

    @property
    def waiting(self) -> list[str]:
        """The services whose last message has not come (a restarted one's last process counts)."""
        return sorted({*self.expect, *(s for s, _ in self.shown)} - {s for s, _ in self.ended})


def open_stream(config: RecorderConfig) -> rr.RecordingStream:
    """The recording's stream: to its file (a restarted recorder's goes beside it: ``<out>.1.rrd``)
    and its viewer, with the blueprint."""
    import rerun as rr

    rr.set_strict_mode(True)  # a bad component is an error (the message refused, named), not a warning
    path = config.out
    if path is not None and path.exists():
        path = part_path(path.parent, path.stem)
        log.warning("%s exists (a restart?): recording into %s", config.out, path)
    stream = stream_to(config.recording_id, path, config.connect)
    layout = store_blueprint(list(config.shelves), config.scene) if config.shelves else blueprint(config.scene)
    stream.send_blueprint(layout, make_active=True, make_default=True)
    return stream


def record(node: Node, config: RecorderConfig,
           open_stream: Callable[[RecorderConfig], rr.RecordingStream] = open_stream) -> int:
    """Records what the services show into the stream ``open_stream(config)`` gives until
    ``node.stop``, then waits for their last messages (at most ``config.drain`` s) and flushes the
    file. It listens, and says it is ready, before it opens the stream (loading Rerun's SDK and
    making the blueprint take ~0.6 s): what comes meanwhile waits in its inbox, and the planner's
    first action does not wait for that."""
    # a recorder behind its senders slows them (Zenoh's congestion control blocks) rather than lose what they show
    inbox: Inbox[Shown | EpisodeReset] = Inbox(node.stats, wait_when_full=True)
    # each expected service on its own key, so that a message is known to come from the service it names (the
    # router's access control lets a service publish on its own key only); without --expect, all of them
    for key in [node.keys.record(s) for s in config.expect] or [node.keys.record_all]:
        node.subscribe(key, Shown, inbox)
    node.requests(node.keys.reset(RECORDER.name), EpisodeReset, inbox)
    node.ready()
    with node:
        try:
            recorder = Recorder(open_stream(config), config.expect)
            node.run(inbox, recorder.handle)
            # what came already, then the last messages still on their way (the launcher stops the services
            # first): a turn that takes nothing is the stop's one interrupt, or the inbox empty
            deadline, empty = time.monotonic() + config.drain, 0
            while empty < 2 and (left := deadline - time.monotonic()) > 0:
                took = node.turn(inbox, recorder.handle, poll=left if recorder.waiting else 0)
                empty = 0 if took or recorder.waiting else empty + 1
        finally:  # before the node closes: a sender blocked on a full inbox goes on (its message dropped, counted)
            inbox.close()
    if recorder.waiting:
        log.warning("no last message from %s within %g s: what they sent before is recorded",
                    ", ".join(recorder.waiting), config.drain)
    recorder.stream.flush()
    recorder.stream.disconnect()
    stats = node.stats.snapshot()
    log.info("recorded %d messages of %d service processes (%d refused, %d dropped)", recorder.messages,
             len(recorder.shown), sum(stats.rejected.values()), sum(stats.dropped.values()))
    return 0


NICENESS = 10  # the recorder's CPU priority below the services': it takes the CPU they leave (see main)


def parser() -> argparse.ArgumentParser:
    """The recorder's command line: the service's options and where the recording goes."""
    ap = service_parser(RECORDER.name, __doc__, stack=RECORDER_STACK)
    ap.add_argument("--recording-id", required=True, help="the recording's id (Rerun's)")
    ap.add_argument("--out", type=argtypes.file_in_a_folder, help="the recording's file (.rrd)")
    ap.add_argument("--connect", metavar="URL", help="stream live to a Rerun viewer's gRPC server too, e.g. "
                                                     "rerun+http://127.0.0.1:9876/proxy")
    ap.add_argument("--scene", action="store_true", help="the blueprint with the PyBullet world's 3D view")
    ap.add_argument("--shelves", type=lambda v: tuple(n for n in v.split(",") if n), default=(),
                    help="a store run's shelves, comma-separated: a tab of the blueprint each")
    ap.add_argument("--expect", type=lambda v: tuple(n for n in v.split(",") if n), default=(),
                    help="the recorded services, comma-separated: at the stop, wait for each one's last message")
    ap.add_argument("--drain", type=argtypes.seconds, default=DRAIN,
                    help=f"seconds to wait at the stop for the services' last messages (default {DRAIN:g})")
    return ap


def main(argv: list[str] | None = None) -> int:
    # below the services' priority: on a busy machine (two cores) the run goes at its own pace and the
    # recorder catches up in the gaps and at the end (its inbox holds what it has not logged yet)
    os.nice(NICENESS)
    ap = parser()

    def configure(args: argparse.Namespace, shelf: ShelfSpec | None, settings: StackConfig) -> RecorderConfig:
        return RecorderConfig(args.recording_id, args.out, args.connect, args.scene, args.shelves, args.expect,
                              args.drain)

    return serve(RECORDER.name, ap, argv, configure, record, stack=RECORDER_STACK)


if __name__ == "__main__":
    raise SystemExit(main())
