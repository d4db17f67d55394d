"""The planner's wait for the reasoner's state (services/planner/episode.py ``_await_state``)."""

from __future__ import annotations

import threading

import pytest

from syrepoe.services.planner import episode
from syrepoe.services.planner.liveness import Liveness
from syrepoe.shared.messages import ReasonerState, WorldModelState
from syrepoe.shared.node import Inbox, Stats
from syrepoe.shared.wire import encode


def _state(applied: int, observed: int) -> ReasonerState:
    return ReasonerState(applied, observed, WorldModelState((), (), False, ()))


def test_a_state_whose_publication_never_came_is_asked_for(monkeypatch: pytest.MonkeyPatch) -> None:
    """A store visit's first state was, now and then, published before the reasoner's session
    knew the visit's new subscription: lost, and the planner waited out the step's 30 s. Now a
    state not published within STATE_POLL is asked for; a stale answer (an earlier action) is not
    taken, the one for the action is."""
    states: Inbox[ReasonerState] = Inbox(Stats("planner"))
    liveness = Liveness(states, threading.Event())
    answers = [None, _state(2, 2), _state(3, 2), _state(3, 3)]
    asked: list[int] = []

    def ask() -> ReasonerState | None:
        asked.append(1)
        return answers[len(asked) - 1]

    monkeypatch.setattr(episode, "STATE_POLL", 0.01)
    got = episode._await_state(states, liveness, 3, timeout=5.0, recovery_timeout=5.0, ask=ask)
    assert (got.applied_action, got.observed_after, len(asked)) == (3, 3, 4)


def test_a_published_state_is_taken_without_asking() -> None:
    states: Inbox[ReasonerState] = Inbox(Stats("planner"))
    states.deliver("robot1/reasoner/state", ReasonerState, encode(_state(0, 0)))
    liveness = Liveness(states, threading.Event())

    def ask() -> ReasonerState | None:
        raise AssertionError("asked although the state was published")

    got = episode._await_state(states, liveness, 0, timeout=5.0, recovery_timeout=5.0, ask=ask)
    assert (got.applied_action, got.observed_after) == (0, 0)
