"""The reasoner's journal: a restarted reasoner has the model it had, ``syrepoe reasoner replay``
of the journal gives the live model, snapshots bound it, events applied twice are not."""

from __future__ import annotations

import queue
from pathlib import Path

import pytest

from syrepoe.services.reasoner.journal import Journal
from syrepoe.services.reasoner.replay import replay
from syrepoe.services.reasoner.service import ReasonerConfig, run
from syrepoe.shared.messages import ArmResult, Observation, PlaceResult, PushResult, ReasonerState
from syrepoe.shared.shelves import knowledge_base_shelf
from syrepoe.shared.wire import decode
from tests.nodes import Harness, in_process

REAL = knowledge_base_shelf("real_shelf")
X0, X1, D = REAL.row_centre(0), REAL.row_centre(1), REAL.object_type.depth


def _after(states: queue.Queue[ReasonerState], action_id: int) -> ReasonerState:
    while True:
        s = states.get(timeout=20)
        if s.applied_action == s.observed_after == action_id:
            return s


def _episode_part(h: Harness, states: queue.Queue[ReasonerState]) -> ReasonerState:
    """An observation, a blocked push (hidden objects inferred), a place: ids, times, inferences."""
    h.put(h.keys.result, ArmResult(0, "observe", 0, None))
    h.put(h.keys.observation, Observation(1.0, ((X0, D / 2), (X1, D / 2)), 0))
    _after(states, 0)
    h.put(h.keys.result, ArmResult(1, "push", 0, PushResult(2.0, X0, D / 2, D, False, 0.0)))
    h.put(h.keys.observation, Observation(3.0, ((X0, D / 2), (X1, D / 2)), 1))
    _after(states, 1)
    h.put(h.keys.result, ArmResult(2, "push", 1, PushResult(4.0, X1, D / 2, D, True)))
    h.put(h.keys.observation, Observation(5.0, ((X0, D / 2), (X1, 1.5 * D)), 2))
    _after(states, 2)
    h.put(h.keys.result, ArmResult(3, "place", 1, PlaceResult(6.0, X1, D / 2)))
    h.put(h.keys.observation, Observation(7.0, ((X0, D / 2), (X1, D / 2), (X1, 1.5 * D)), 3))
    return _after(states, 3)


@pytest.mark.parametrize("snapshot_every", [1000, 3])
def test_a_restarted_reasoner_has_the_model_it_had(tmp_path: Path, snapshot_every: int) -> None:
    journal = tmp_path / "reasoner.journal"
    config = ReasonerConfig(REAL, journal=journal, snapshot_every=snapshot_every)
    with in_process("reasoner", run, config) as h:
        live = _episode_part(h, h.collect(h.keys.reasoner_state, ReasonerState))
    if snapshot_every == 3:
        assert journal.read_text().startswith('{"type": "world_model"')  # compacted: 8 events, every 3
    with in_process("reasoner", run, config) as h:  # the restart
        reply = h.ask(h.keys.reasoner_state)
        assert reply.ok is not None
        rebuilt = decode(reply.ok.payload.to_bytes(), ReasonerState)
        # the next event goes on from there, with the object numbering it would have had
        states = h.collect(h.keys.reasoner_state, ReasonerState)
        h.put(h.keys.result, ArmResult(4, "place", 0, PlaceResult(8.0, X0, D / 2, success=False)))
        h.put(h.keys.observation, Observation(9.0, ((X0, D / 2), (X1, D / 2), (X1, 1.5 * D)), 4))
        after = _after(states, 4)
    assert (rebuilt.applied_action, rebuilt.observed_after, rebuilt.t) == (3, 3, 7.0)
    assert rebuilt.state == live.state
    replayed = replay(journal.read_text().splitlines(), source=str(journal))
    assert replayed.errors == [] and replayed.model is not None
    assert replayed.model.state() == after.state and (replayed.applied, replayed.observed) == (4, 4)


def test_a_result_or_observation_sent_again_is_not_applied_twice(tmp_path: Path) -> None:
    config = ReasonerConfig(REAL, journal=tmp_path / "j")
    with in_process("reasoner", run, config) as h:
        states = h.collect(h.keys.reasoner_state, ReasonerState)
        before = _episode_part(h, states)
        # the arm answers a repeated command with its stored result, perception sees the image again
        h.put(h.keys.result, ArmResult(3, "place", 1, PlaceResult(6.0, X1, D / 2)))
        again = states.get(timeout=20)
        h.put(h.keys.observation, Observation(7.0, ((X0, D / 2), (X1, D / 2), (X1, 1.5 * D)), 3))
        again2 = states.get(timeout=20)
    assert again == again2 == before  # the state is sent again (the asker waits for it), unchanged
    assert sum(1 for line in (tmp_path / "j").read_text().splitlines() if '"arm_result"' in line) == 4


def test_a_journal_of_another_shelf_is_refused(tmp_path: Path) -> None:
    j = Journal(tmp_path / "j")
    j.start(knowledge_base_shelf("simulated_shelf"))
    j.close()
    with pytest.raises(ValueError, match="another shelf"):
        Journal(tmp_path / "j").recover(shelf=REAL)
