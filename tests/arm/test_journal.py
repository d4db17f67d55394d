"""The arm's journal (the world's own log): a restarted arm rebuilds the very world it left, bit
for bit, in both worlds, and answers a command it executed before the restart with the stored
result instead of executing it again."""

from __future__ import annotations

import queue
import time
from pathlib import Path

import pytest

from syrepoe.services.arm.journal import ArmJournal
from syrepoe.services.arm.service import run
from syrepoe.services.arm.worlds import ArmConfig, WorldName
from syrepoe.shared.messages import ArmCommand, ArmResult, CameraFrame, GroundTruth
from syrepoe.shared.shelves import knowledge_base_shelf
from syrepoe.shared.wire import decode
from tests.arm.test_run import _answer_as_haptics
from tests.nodes import Harness, in_process

REAL = knowledge_base_shelf("real_shelf")
D = REAL.object_type.depth
X0, X1 = REAL.row_centre(0), REAL.row_centre(1)
COMMANDS = (ArmCommand(0, "observe"), ArmCommand(1, "push", 0, X0, D / 2, D), ArmCommand(2, "place", 1, X1, D / 2),
            ArmCommand(3, "push", 1, X1, D / 2, D), ArmCommand(4, "observe"))


def _send(h: Harness, commands: tuple[ArmCommand, ...]) -> list[tuple[ArmResult, bytes]]:
    """Each command's result (its timing left out) and the image after it."""
    results = h.collect(h.keys.result, ArmResult)
    frames = h.collect(h.keys.camera, CameraFrame)
    out = []
    for cmd in commands:
        h.put(h.keys.command, cmd)
        r = results.get(timeout=60)
        f = frames.get(timeout=60)
        assert r.action_id == f.action_id == cmd.action_id
        out.append((r, f.pixels))
    return out


def _truth(h: Harness) -> GroundTruth:
    reply = h.ask(h.keys.ground_truth)
    assert reply.ok is not None
    return decode(reply.ok.payload.to_bytes(), GroundTruth)


def _same(a: list[tuple[ArmResult, bytes]], b: list[tuple[ArmResult, bytes]]) -> bool:
    return [(r.action_id, r.result, px) for r, px in a] == [(r.action_id, r.result, px) for r, px in b]


@pytest.mark.parametrize("world", ["kinematic", "pybullet"])
def test_a_restarted_arm_has_the_world_it_left(world: WorldName, tmp_path: Path) -> None:
    config = ArmConfig(REAL, "x..,...", 5, world=world)
    with in_process("arm", run, config) as h:  # the run without a restart
        _answer_as_haptics(h, block_at={1: 30})
        whole = _send(h, COMMANDS)
        whole_truth = _truth(h)
    logged = ArmConfig(REAL, "x..,...", 5, world=world, journal=tmp_path / "arm.journal")
    with in_process("arm", run, logged) as h:
        _answer_as_haptics(h, block_at={1: 30})
        before = _send(h, COMMANDS[:3])
    with in_process("arm", run, logged) as h:  # the restart
        _answer_as_haptics(h, block_at={1: 30})
        again = _send(h, COMMANDS[2:3])  # sent again (its result was lost, say): answered, not executed
        after = _send(h, COMMANDS[3:])
        truth = _truth(h)
    assert whole[1][0].blocked  # the log holds a push stopped by haptics
    assert _same(before + after, whole) and _same(again, whole[2:3])
    assert truth.objects == whole_truth.objects and truth.pushes == whole_truth.pushes
    _, executed = ArmJournal(tmp_path / "arm.journal").read() or (None, [])
    assert [e.command.action_id for e in executed] == [0, 1, 2, 3, 4]  # each once


def test_a_push_that_haptics_does_not_judge_is_stopped_and_says_how_far_it_went(tmp_path: Path) -> None:
    # nobody answers as haptics: the push stops before it moves, and the result says so (none);
    # the log keeps it, so a restart gives the same world and the same answer
    config = ArmConfig(REAL, "x..,...", 5, verdict_timeout=0.3, journal=tmp_path / "arm.journal")
    with in_process("arm", run, config) as h:
        results: queue.Queue[ArmResult] = h.collect(h.keys.result, ArmResult)
        h.put(h.keys.command, COMMANDS[1])
        silent = results.get(timeout=20)
        truth = _truth(h)
    with in_process("arm", run, config) as h:
        results = h.collect(h.keys.result, ArmResult)
        h.put(h.keys.command, COMMANDS[1])
        again = results.get(timeout=20)
        rebuilt = _truth(h)
    assert silent.result is None and again == silent
    assert truth.objects == rebuilt.objects and truth.row_counts == (1, 0)


def test_a_last_line_cut_short_is_dropped(tmp_path: Path) -> None:
    config = ArmConfig(REAL, "x..,...", 5, journal=tmp_path / "arm.journal")
    with in_process("arm", run, config) as h:
        _send(h, COMMANDS[:1])
    with (tmp_path / "arm.journal").open("ab") as f:
        f.write(b'{"type": "executed", "comm')  # the arm died while writing this
    with in_process("arm", run, config) as h:
        _send(h, (ArmCommand(1, "place", 1, X1, D / 2),))
    _, executed = ArmJournal(tmp_path / "arm.journal").read() or (None, [])
    assert [e.command.action_id for e in executed] == [0, 1]


def test_a_damaged_line_is_where_the_rebuilt_world_ends(tmp_path: Path) -> None:
    # a garbage line used to crash-loop the arm at every restart: now the world is the one of the
    # commands before it, the file as it was is set aside, and the next command is executed
    config = ArmConfig(REAL, "x..,...", 5, journal=tmp_path / "arm.journal")
    with in_process("arm", run, config) as h:
        _answer_as_haptics(h, block_at={1: 30})
        before = _send(h, COMMANDS[:3])
    lines = (tmp_path / "arm.journal").read_bytes().splitlines(keepends=True)
    (tmp_path / "arm.journal").write_bytes(b"".join(lines[:3]) + b"garbage\n" + lines[3])
    with in_process("arm", run, config) as h:
        _answer_as_haptics(h, block_at={1: 30})
        again = _send(h, COMMANDS[2:3])  # not in the readable log: executed again, the same way
    assert _same(again, before[2:3])
    _, executed = ArmJournal(tmp_path / "arm.journal").read() or (None, [])
    assert [e.command.action_id for e in executed] == [0, 1, 2]
    assert (tmp_path / "arm.journal.damaged").read_bytes().count(b"garbage") == 1
    (tmp_path / "arm.journal").write_bytes(b"nonsense\n{}\n")
    assert ArmJournal(tmp_path / "arm.journal").read() is None  # no world in it: the arm starts afresh


def test_a_used_id_is_answered_with_what_it_did(tmp_path: Path) -> None:
    # a planner whose journal lost its last line plans that id anew, maybe as another action:
    # nothing is executed twice, and the answer says what the id did
    config = ArmConfig(REAL, "x..,...", 5, journal=tmp_path / "arm.journal")
    with in_process("arm", run, config) as h:
        _answer_as_haptics(h, block_at={1: 30})
        first = _send(h, COMMANDS[:3])
        other = _send(h, (ArmCommand(2, "push", 0, X0, D / 2, D),))
    assert other[0][0] == first[2][0] and other[0][0].action == "place"
    _, executed = ArmJournal(tmp_path / "arm.journal").read() or (None, [])
    assert [e.command.action_id for e in executed] == [0, 1, 2]


def test_a_command_that_comes_while_the_arm_is_busy_has_no_decision_time(tmp_path: Path) -> None:
    # its decision time came out negative: receivers refused the result, the arm had journaled
    # it, and every restart then failed on that line
    config = ArmConfig(REAL, "x..,...", 5, journal=tmp_path / "arm.journal")
    commands = (ArmCommand(0, "observe"), ArmCommand(1, "place", 1, X1, D / 2), ArmCommand(2, "place", 0, X0, D / 2))
    with in_process("arm", run, config) as h:
        results = h.collect(h.keys.result, ArmResult)
        sent = time.monotonic()
        for cmd in commands:  # all at once: the later ones arrive while the arm works on the first
            h.put(h.keys.command, cmd)
        got = [results.get(timeout=60) for _ in commands]
        received = time.monotonic()
    assert [r.action_id for r in got] == [0, 1, 2]
    # the first command has no result before it; one that came while the arm was busy has no
    # decision time either; one that came after a result lies inside the test's span
    assert got[0].decision_ms is None
    assert all(r.decision_ms is None or 0 <= r.decision_ms <= 1000.0 * (received - sent) for r in got[1:])
    with in_process("arm", run, config) as h:  # the journal reads back
        assert h.stats().rejected == {}
    _, executed = ArmJournal(tmp_path / "arm.journal").read() or (None, [])
    assert [e.result for e in executed] == got
