"""The haptics service as a real process behind a real Zenoh router."""

from __future__ import annotations

import math
import queue
from collections.abc import Iterator

import msgpack
import pytest
import zenoh

from syrepoe.shared.bus import open_client, query_stats, wait_alive
from syrepoe.shared.keys import Keys
from syrepoe.shared.messages import BlockedEvent, JointEfforts, ServiceStats
from syrepoe.shared.wire import decode, encode
from tests.haptics.test_detector import _push
from tests.nodes import stats_until
from tests.processes import Stack, router

KEYS = Keys("robot1", "shelf1")


@pytest.fixture
def haptics() -> Iterator[tuple[Stack, zenoh.Session, queue.Queue[BlockedEvent]]]:
    with router() as stack:
        stack.start("haptics", "syrepoe.services.haptics.service", "--router", stack.endpoint)
        session = open_client(stack.endpoint)
        try:
            wait_alive(session, KEYS, ["router", "haptics"], timeout=20)
            events: queue.Queue[BlockedEvent] = queue.Queue()
            session.declare_subscriber(KEYS.blocked, lambda s: events.put(decode(s.payload.to_bytes(), BlockedEvent)))
            yield stack, session, events
        finally:
            session.close()


def _stream(session: zenoh.Session, action_id: int, samples: list[list[float]]) -> None:
    for seq, efforts in enumerate(samples):
        # blocking, as the services' publishers: Zenoh's default drops under load (a loaded CI machine)
        session.put(KEYS.efforts, encode(JointEfforts(action_id, seq, seq / 240.0, tuple(efforts))),
                    congestion_control=zenoh.CongestionControl.BLOCK)


def _processed(session: zenoh.Session, n: int, timeout: float = 60.0) -> None:
    """Waits (on the service's own counters) until it has taken n samples."""
    def taken(s: ServiceStats) -> int:
        return s.accepted.get(KEYS.efforts, 0) + s.rejected.get(KEYS.efforts, 0)

    s = stats_until(lambda: query_stats(session, KEYS, "haptics"), lambda s: taken(s) >= n, timeout)
    assert taken(s) >= n, f"haptics did not process {n} messages within {timeout:g} s: {s}"


def test_blocked_push_gives_one_event_and_a_free_push_none(
        haptics: tuple[Stack, zenoh.Session, queue.Queue[BlockedEvent]]) -> None:
    _, session, events = haptics
    free = _push(slope=3.3, contact_at=0.5, saturation=0.33)
    _stream(session, 1, free)
    blocked = _push(slope=250.0, contact_at=0.8, saturation=15.0)
    _stream(session, 2, blocked)
    e = events.get(timeout=10)
    assert e.action_id == 2 and 0.8 * 240 < e.seq <= (0.8 + 0.08) * 240
    _processed(session, len(free) + len(blocked))
    # one event for action 2, none for the free push 1: by haptics' own count of what it published
    # (a queue found empty could be one whose event is still on its way)
    assert query_stats(session, KEYS, "haptics").published.get(KEYS.blocked, 0) == 1


def test_a_push_that_reuses_an_action_id_starts_afresh(
        haptics: tuple[Stack, zenoh.Session, queue.Queue[BlockedEvent]]) -> None:
    # a new episode on a running stack numbers its actions from 1 again: the filter must not
    # carry the last push into the next one with the same id (a posture with a higher load
    # would look like a block)
    _, session, events = haptics
    light, heavy = [[4.0] * 7] * 120, [[9.0] * 7] * 120
    _stream(session, 2, light)
    _stream(session, 2, heavy)
    _processed(session, len(light) + len(heavy))
    assert query_stats(session, KEYS, "haptics").published.get(KEYS.blocked, 0) == 0 and events.empty()


def test_malformed_messages_are_counted_and_the_service_goes_on(
        haptics: tuple[Stack, zenoh.Session, queue.Queue[BlockedEvent]]) -> None:
    stack, session, events = haptics
    bad = [b"not msgpack \xff\xfe", msgpack.packb([1, 2, 3]),
           msgpack.packb({"type": "joint_efforts", "schema_version": 99, "action_id": 1, "seq": 0, "t": 0.0,
                          "efforts": [1.0]}),
           msgpack.packb({"type": "joint_efforts", "schema_version": 1, "action_id": 1, "seq": 0, "t": 0.0,
                          "efforts": [1.0, math.nan]}),
           msgpack.packb({"type": "teleport", "schema_version": 1}),
           encode(BlockedEvent(1, 0, 0.0, 1.0, 2.0))]  # a valid message of the wrong type
    for b in bad:
        session.put(KEYS.efforts, b)
    _processed(session, len(bad))
    s = query_stats(session, KEYS, "haptics")
    assert s.rejected[KEYS.efforts] == len(bad) and s.accepted.get(KEYS.efforts, 0) == 0
    assert "expected a JointEfforts, got a BlockedEvent" in s.last_error
    _stream(session, 7, _push(slope=250.0, contact_at=0.5, saturation=15.0))
    assert events.get(timeout=10).action_id == 7  # still working
    assert stack.processes["haptics"].poll() is None
    log = stack.output("haptics")
    assert "not msgpack" in log and "schema_version 99" in log and "efforts[1]" in log
