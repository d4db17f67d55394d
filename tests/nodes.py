"""A service's ``run(node, config)`` in this process, on a Zenoh session without endpoints
(:func:`syrepoe.shared.node.local_session`): its unit tests talk to it through the same session, with
no router and no other process."""

from __future__ import annotations

import queue
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Any, TypeVar

import zenoh

from syrepoe.shared.keys import Keys
from syrepoe.shared.messages import Message, ServiceStats
from syrepoe.shared.node import Node, local_session
from syrepoe.shared.wire import decode, encode

M = TypeVar("M", bound=Message)
C = TypeVar("C")


@dataclass
class Harness:
    """The test's side of an in-process service."""

    session: zenoh.Session
    keys: Keys
    node: Node
    outcome: dict[str, Any] = field(default_factory=dict)

    def put(self, key: str, message: Message | bytes) -> None:
        self.session.put(key, message if isinstance(message, bytes) else encode(message))

    def collect(self, key: str, kind: type[M]) -> queue.Queue[M]:
        """Every message of type ``kind`` published on ``key`` from now on."""
        out: queue.Queue[M] = queue.Queue()
        self.session.declare_subscriber(key, lambda s: out.put(decode(s.payload.to_bytes(), kind, key)))
        return out

    def ask(self, key: str, message: Message | None = None, timeout: float = 10.0) -> zenoh.Reply:
        """The first reply to a query on ``key``."""
        for reply in self.session.get(key, payload=None if message is None else encode(message), timeout=timeout):
            return reply
        raise TimeoutError(f"no reply on {key} within {timeout:g} s")

    def stats(self, key: str | None = None, counted: int = 0, timeout: float = 10.0) -> ServiceStats:
        """The counters, as the service serves them on ``<service>/stats``; with ``key``, once
        ``counted`` messages on it are counted (a service counts a message after handling it,
        so its output can come first): asked again until then, for ``timeout`` s at most."""
        def ask() -> ServiceStats:
            reply = self.ask(self.keys.stats(self.node.service))
            assert reply.ok is not None
            return decode(reply.ok.payload.to_bytes(), ServiceStats)

        def done(s: ServiceStats) -> bool:
            return key is None or s.accepted.get(key, 0) + s.rejected.get(key, 0) >= counted

        s = stats_until(ask, done, timeout)
        assert done(s), f"{counted} messages on {key} not counted within {timeout:g} s: {s}"
        return s


def stats_until(ask: Callable[[], ServiceStats], done: Callable[[ServiceStats], bool],
                timeout: float) -> ServiceStats:
    """``ask()`` again until ``done`` says yes of its answer or ``timeout`` s have passed; the last
    answer. The counters are served, not published (nothing to wait on): asked again, backing off
    from 1 to 50 ms."""
    deadline, pause = time.monotonic() + timeout, 0.001
    while not done(s := ask()) and time.monotonic() < deadline:
        time.sleep(pause)
        pause = min(0.05, 2 * pause)
    return s


@contextmanager
def in_process(service: str, run: Callable[[Node, C], object], config: C, keys: Keys | None = None,
               ready_timeout: float = 60.0) -> Iterator[Harness]:
    """Runs ``run(node, config)`` in a thread until the block ends; yields once the service's
    liveliness token is up. An exception in the service fails the test at the end."""
    keys = keys or Keys()
    session = local_session()
    stop = threading.Event()
    node = Node(service, session, keys, stop)
    alive = threading.Event()
    session.liveliness().declare_subscriber(
        keys.alive(service), lambda s: alive.set() if s.kind == zenoh.SampleKind.PUT else None, history=True)
    harness = Harness(session, keys, node)

    def target() -> None:
        try:
            harness.outcome["value"] = run(node, config)
        except BaseException as e:  # handed to the test below
            harness.outcome["error"] = e
        finally:
            alive.set()  # wake the wait below if the service ended before it was ready

    thread = threading.Thread(target=target, name=f"{service}-under-test", daemon=True)
    thread.start()
    try:
        assert alive.wait(ready_timeout), f"{service} was not ready within {ready_timeout:g} s"
        if "error" in harness.outcome:
            raise harness.outcome["error"]
        yield harness
    finally:
        stop.set()
        thread.join(30)
        session.close()
    assert not thread.is_alive(), f"{service} did not stop"
    if "error" in harness.outcome:
        raise harness.outcome["error"]
