"""The reasoner at a store: started without a shelf; at a store visit it loads the shelf's stored
world model and reconciles it with what it sees; models saved to the database survive a restart."""

from __future__ import annotations

import queue
from pathlib import Path

from syrepoe.services.reasoner.memory import WorldModelStore
from syrepoe.services.reasoner.service import ReasonerConfig, run
from syrepoe.shared.messages import ArmResult, EpisodeReset, Observation, PushResult, ReasonerState
from syrepoe.shared.shelves import knowledge_base_shelf
from syrepoe.shared.wire import decode
from tests.nodes import Harness, in_process
from tests.reasoner.test_run import _after

REAL = knowledge_base_shelf("real_shelf")
SIM = knowledge_base_shelf("simulated_shelf")
X0, X1, D = REAL.row_centre(0), REAL.row_centre(1), REAL.object_type.depth


def _state(h: Harness) -> ReasonerState:
    reply = h.ask(h.keys.reasoner_state)
    assert reply.ok is not None
    return decode(reply.ok.payload.to_bytes(), ReasonerState)


def _first_visit(h: Harness, states: queue.Queue[ReasonerState]) -> ReasonerState:
    """Visit 0 of the real shelf: row 0's front seen, a blocked push infers two behind it."""
    h.ask(h.keys.reset("reasoner"), EpisodeReset(0, 1, shelf=REAL, visit=0))
    h.put(h.keys.result, ArmResult(0, "observe", 0, None))
    h.put(h.keys.observation, Observation(1.0, ((X0, D / 2), (X1, D / 2)), 0))
    _after(states, 0)
    h.put(h.keys.result, ArmResult(1, "push", 0, PushResult(2.0, X0, D / 2, D, False, 0.0005)))
    h.put(h.keys.observation, Observation(3.0, ((X0, D / 2), (X1, D / 2)), 1))
    return _after(states, 1)


def test_a_reasoner_without_a_shelf_says_so_until_a_work_order_names_one() -> None:
    with in_process("reasoner", run, ReasonerConfig(None)) as h:
        none = h.ask(h.keys.reasoner_state)
        h.put(h.keys.result, ArmResult(0, "observe", 0, None))
        stats = h.stats(h.keys.result, 1)
        reply = h.ask(h.keys.reset("reasoner"), EpisodeReset(0, 1, shelf=SIM))
        state = _state(h)
    assert none.err is not None and b"no shelf yet" in none.err.payload.to_bytes()
    assert stats.rejected[h.keys.result] == 1 and "no shelf yet" in stats.last_error
    assert reply.ok is not None and len(state.state.rows) == SIM.rows


def test_stored_models_survive_a_restart_and_are_reconciled_at_the_next_visit(tmp_path: Path) -> None:
    db = tmp_path / "world_models"
    config = ReasonerConfig(None, world_models=db)
    with in_process("reasoner", run, config) as h:
        states = h.collect(h.keys.reasoner_state, ReasonerState)
        first = _first_visit(h, states)
        h.ask(h.keys.reset("reasoner"), EpisodeReset(1, 2, shelf=SIM, visit=0))  # leaving: saved
    assert [r.count for r in first.state.rows] == [3, 1]
    store = WorldModelStore(db)
    assert store.shelves() == ["real_shelf", "simulated_shelf"]
    store.close()
    with in_process("reasoner", run, config) as h:  # a new process's reasoner: only the database is left
        states = h.collect(h.keys.reasoner_state, ReasonerState)
        h.ask(h.keys.reset("reasoner"), EpisodeReset(2, 3, shelf=REAL, visit=1))
        loaded = _state(h)
        # customers took row 0's front and row 1's carton
        h.put(h.keys.result, ArmResult(0, "observe", 0, None))
        h.put(h.keys.observation, Observation(3600.0, ((X0, 1.5 * D),), 0))
        seen = _after(states, 0)
        h.ask(h.keys.reset("reasoner"), EpisodeReset(3, 4, shelf=REAL, visit=2, memory=False))
        empty = _state(h)
    assert sorted((round(o.x, 3), round(o.y, 3)) for o in loaded.state.objects) == sorted(
        (round(o.x, 3), round(o.y, 3)) for o in first.state.objects)
    verdicts = sorted(r.verdict for r in seen.reconciled)
    assert verdicts == ["confirmed", "dropped", "dropped", "kept"]
    assert [r.count for r in seen.state.rows] == [2, 0]
    assert empty.state.objects == () and empty.reconciled == ()


def test_a_reasoner_that_stops_saves_the_shelf_it_is_at(tmp_path: Path) -> None:
    db = tmp_path / "world_models"
    with in_process("reasoner", run, ReasonerConfig(None, world_models=db)) as h:
        states = h.collect(h.keys.reasoner_state, ReasonerState)
        h.ask(h.keys.reset("reasoner"), EpisodeReset(0, 1, shelf=REAL, visit=0))
        h.put(h.keys.result, ArmResult(0, "observe", 0, None))
        h.put(h.keys.observation, Observation(1.0, ((X0, D / 2), (X1, D / 2)), 0))
        _after(states, 0)
        for aid, (row, x) in enumerate(((0, X0), (1, X1)), start=1):  # both rows blocked: all six known
            h.put(h.keys.result, ArmResult(aid, "push", row, PushResult(1.0 + aid, x, D / 2, D, False, 0.0005)))
            h.put(h.keys.observation, Observation(1.5 + aid, ((X0, D / 2), (X1, D / 2)), aid))
            done = _after(states, aid)
    assert done.state.done
    store = WorldModelStore(db)  # Oxigraph lets one process hold a database: read once the reasoner is gone
    try:
        assert store.shelves() == ["real_shelf"] and store.query("not_full") == []
        assert [r.values["inferred"] for r in store.query("inferred_only")] == [4]
    finally:
        store.close()


def test_a_database_another_process_holds_is_a_usage_error(tmp_path: Path) -> None:
    import subprocess
    import sys

    held = WorldModelStore(tmp_path / "db")
    try:
        p = subprocess.run([sys.executable, "-m", "syrepoe.services.reasoner.service",
                            "--world-models", str(tmp_path / "db")],
                           capture_output=True, text=True, timeout=60, check=False)
    finally:
        held.close()
    assert p.returncode == 2 and "cannot open the world-model database" in p.stderr
    assert "LOCK" in p.stderr  # Oxigraph's own reason
