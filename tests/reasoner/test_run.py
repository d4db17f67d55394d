"""The reasoner service's ``run`` in this process (no router): action results and observations
in whatever order they come, the state once both are in, bad events refused, resets."""

from __future__ import annotations

import queue

from syrepoe.services.reasoner.service import ReasonerConfig, run
from syrepoe.shared.messages import ArmResult, EpisodeReset, Observation, PushResult, ReasonerState
from syrepoe.shared.shelves import knowledge_base_shelf
from syrepoe.shared.wire import decode
from tests.nodes import Harness, in_process

REAL = knowledge_base_shelf("real_shelf")
X0, X1, D = REAL.row_centre(0), REAL.row_centre(1), REAL.object_type.depth


def _observe(h: Harness, action_id: int, t: float, *poses: tuple[float, float]) -> None:
    h.put(h.keys.observation, Observation(t, poses, action_id))


def _after(states: queue.Queue[ReasonerState], action_id: int) -> ReasonerState:
    """The first state with action ``action_id``'s result and the observation after it (Zenoh keeps
    the order of one key, not across keys: a state may come between, as it may in the stack)."""
    while True:
        s = states.get(timeout=20)
        assert s.applied_action <= action_id and s.observed_after <= action_id
        if s.applied_action == s.observed_after == action_id:
            return s


def test_the_state_is_published_once_a_result_and_the_observation_after_it_are_in() -> None:
    with in_process("reasoner", run, ReasonerConfig(REAL)) as h:
        states = h.collect(h.keys.reasoner_state, ReasonerState)
        h.put(h.keys.result, ArmResult(0, "observe", 0, None))
        _observe(h, 0, 1.0, (X0, D / 2), (X1, D / 2))
        s0 = _after(states, 0)
        # the observation after action 1 comes before its result: it waits for the result
        _observe(h, 1, 3.0, (X0, D / 2), (X1, D / 2))
        h.put(h.keys.result, ArmResult(1, "push", 0, PushResult(2.0, X0, D / 2, D, False, 0.0)))
        s1 = _after(states, 1)
    assert len(s0.state.objects) == 2
    # the blocked push on row 0: its front carton is not manipulable, and the cartons behind it inferred
    row0 = [o for o in s1.state.objects if abs(o.x - X0) < 0.01]
    assert len(row0) == 3 and row0[0].manipulable is False
    assert sorted(o.detection for o in row0) == ["inference", "inference", "sight"]
    assert s1.state.rows[0].front_blocked and s1.state.rows[0].count == 3


def test_an_event_wrong_for_the_model_is_refused_and_changes_nothing() -> None:
    with in_process("reasoner", run, ReasonerConfig(REAL)) as h:
        states = h.collect(h.keys.reasoner_state, ReasonerState)
        h.put(h.keys.result, ArmResult(0, "observe", 0, None))
        _observe(h, 0, 1.0, (X0, D / 2))
        before = _after(states, 0)
        h.put(h.keys.result, ArmResult(1, "push", 1, PushResult(2.0, X1, D / 2, D, False)))  # nothing there
        _observe(h, 1, 3.0, (X0, 5.0))  # off the shelf
        h.put(h.keys.result, ArmResult(1, "observe", 0, None))
        _observe(h, 1, 4.0, (X0, D / 2))
        after = _after(states, 1)
        stats = h.stats(h.keys.observation, 3)
    assert after.errors == 2 and stats.rejected[h.keys.result] == 1 and stats.rejected[h.keys.observation] == 1
    assert [(o.x, o.y, o.manipulable) for o in after.state.objects] == [
        (o.x, o.y, o.manipulable) for o in before.state.objects]


def test_a_reset_empties_the_model_and_is_answered_when_done() -> None:
    with in_process("reasoner", run, ReasonerConfig(REAL)) as h:
        states = h.collect(h.keys.reasoner_state, ReasonerState)
        h.put(h.keys.result, ArmResult(0, "observe", 0, None))
        _observe(h, 0, 1.0, (X0, D / 2))
        assert len(_after(states, 0).state.objects) == 1
        reply = h.ask(h.keys.reset("reasoner"), EpisodeReset(1, 7))
        assert reply.ok is not None and decode(reply.ok.payload.to_bytes(), EpisodeReset) == EpisodeReset(1, 7)
        now = h.ask(h.keys.reasoner_state)
        assert now.ok is not None
        state = decode(now.ok.payload.to_bytes(), ReasonerState)
        refused = h.ask(h.keys.reset("reasoner"), Observation(0.0, ()))
    assert (state.applied_action, state.observed_after, state.state.objects) == (-1, -1, ())
    assert refused.err is not None and b"expected a EpisodeReset" in refused.err.payload.to_bytes()


def test_a_refused_observation_still_answers_the_planner() -> None:
    """A false marker pasted beside a real one came out far off the shelf: the reasoner refused the
    image after action 5, published nothing, and the planner waited out its 30 s step. Now the
    state after that action comes, the model as it was; the refusal is counted as before."""
    with in_process("reasoner", run, ReasonerConfig(REAL)) as h:
        states = h.collect(h.keys.reasoner_state, ReasonerState)
        h.put(h.keys.result, ArmResult(0, "observe", 0, None))
        _observe(h, 0, 1.0, (X0, D / 2))
        before = _after(states, 0)
        h.put(h.keys.result, ArmResult(1, "observe", 0, None))
        _observe(h, 1, 2.0, (X0, D / 2), (X0 + 0.3, 5.0))  # the false one far off the shelf
        after = _after(states, 1)
        stats = h.stats(h.keys.observation, 2)
    assert stats.rejected[h.keys.observation] == 1 and after.errors == 1
    assert after.state.objects == before.state.objects


def test_started_without_a_shelf_it_keeps_the_first_work_order_s_for_the_next() -> None:
    # the next work order of the same shelf need not name it again
    with in_process("reasoner", run, ReasonerConfig(None)) as h:
        states = h.collect(h.keys.reasoner_state, ReasonerState)
        first = h.ask(h.keys.reset("reasoner"), EpisodeReset(1, 7, shelf=REAL))
        again = h.ask(h.keys.reset("reasoner"), EpisodeReset(2, 8))
        h.put(h.keys.result, ArmResult(0, "observe", 0, None))
        _observe(h, 0, 1.0, (X0, D / 2))
        state = _after(states, 0)
    assert first.ok is not None and again.ok is not None, again.err and again.err.payload.to_bytes()
    assert [r.capacity for r in state.state.rows] == [3, 3] and len(state.state.objects) == 1
