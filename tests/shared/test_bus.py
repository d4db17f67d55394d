"""shared/bus.py: how a reset that does not go through says why (on a local Zenoh session: real
queries, nothing leaves the process)."""

from __future__ import annotations

from collections.abc import Iterator

import pytest
import zenoh

from syrepoe.shared.bus import reset_services, timed_out
from syrepoe.shared.keys import Keys
from syrepoe.shared.messages import EpisodeReset
from syrepoe.shared.node import local_session

KEYS = Keys()


@pytest.fixture
def session() -> Iterator[zenoh.Session]:
    s = local_session()
    try:
        yield s
    finally:
        s.close()  # type: ignore[no-untyped-call]


def test_a_service_that_is_not_up_is_named_at_once(session: zenoh.Session) -> None:
    with pytest.raises(TimeoutError, match=r"arm did not confirm the reset for episode 3 \(no answer after .* "
                                           r"it is not up\)"):
        reset_services(session, KEYS, EpisodeReset(3, 1), ["arm"], timeout=0.5)  # at once, not after 0.5 s


def test_a_service_that_holds_the_reset_is_said_to_be_silent_for_the_whole_wait(session: zenoh.Session) -> None:
    held: list[zenoh.Query] = []  # a query kept is one not answered (dropping it would end it at once)
    q = session.declare_queryable(KEYS.reset("arm"), held.append)
    try:
        # before: "arm refused episode 3: Timeout" (Zenoh ends a query nobody answers with an error reply)
        with pytest.raises(TimeoutError, match=r"arm did not confirm the reset for episode 3 within 0.3 s$"):
            reset_services(session, KEYS, EpisodeReset(3, 1), ["arm"], timeout=0.3)
        assert len(held) == 1
        assert [timed_out(r) for r in session.get(KEYS.reset("arm"), timeout=0.1)] == [True]
    finally:
        held.clear()
        q.undeclare()  # type: ignore[no-untyped-call]


def test_a_refusal_carries_the_service_s_own_words(session: zenoh.Session) -> None:
    def refuse(query: zenoh.Query) -> None:
        query.reply_err(b"episode 3 is older than episode 7")

    q = session.declare_queryable(KEYS.reset("arm"), refuse)
    try:
        with pytest.raises(RuntimeError, match="arm refused episode 3: episode 3 is older than episode 7"):
            reset_services(session, KEYS, EpisodeReset(3, 1), ["arm"], timeout=5)
        assert [timed_out(r) for r in session.get(KEYS.reset("arm"), timeout=5)] == [False]
    finally:
        q.undeclare()  # type: ignore[no-untyped-call]
