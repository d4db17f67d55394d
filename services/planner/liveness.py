"""The required services during an episode, as their liveliness tokens tell (the launcher
restarts a crashed process): which are away and since when, and which came back."""

from __future__ import annotations

import logging
import queue
import threading
import time

from syrepoe.shared.messages import ReasonerState
from syrepoe.shared.node import Inbox
from syrepoe.shared.stack import REQUIRED

log = logging.getLogger("syrepoe.planner")


class EpisodeFailed(RuntimeError):
    """The episode cannot go on; the message says why."""


class Liveness:
    """The required services during an episode, as their liveliness tokens tell: which are away
    and since when. A service that comes back (the launcher restarts what crashes) is reported
    once, so that the planner sends its command again; so is one whose token is declared anew
    without the episode having seen it go (it died between the work order and the episode's
    watch: the subscription has no history, so a new token is a new process)."""

    def __init__(self, wake: Inbox[ReasonerState], stop: threading.Event) -> None:
        self._changes: queue.Queue[tuple[str, bool]] = queue.Queue()
        self._wake, self._stop = wake, stop
        self.away: dict[str, float] = {}  # service -> when it went

    def on_change(self, service: str, up: bool) -> None:
        """Zenoh's liveliness callback (it must not block)."""
        if service in REQUIRED:
            self._changes.put((service, up))
            self._wake.interrupt()  # wake the planner's wait for a state

    def returned(self) -> list[str]:
        """The services that came back since the last call (the changes taken in order)."""
        back = []
        while not self._changes.empty():
            service, up = self._changes.get()
            if not up:
                self.away.setdefault(service, time.monotonic())
                log.warning("the %s service went away", service)
            elif service in self.away:
                log.info("the %s service is back after %.2f s", service, time.monotonic() - self.away.pop(service))
                back.append(service)
            else:  # a token declared anew: it restarted before this episode watched it go (at the boundary)
                log.info("the %s service started again", service)
                back.append(service)
        return back

    def check(self, recovery_timeout: float) -> None:
        """EpisodeFailed if a service has been away longer than ``recovery_timeout`` s, or if the
        planner is told to stop."""
        if self._stop.is_set():
            raise EpisodeFailed("stopped")
        for service, since in self.away.items():
            if time.monotonic() - since > recovery_timeout:
                raise EpisodeFailed(f"the {service} service went away during the episode and did not come back "
                                    f"within {recovery_timeout:g} s")
