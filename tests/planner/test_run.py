"""The planner service in this process (no router): the next command from a world model, and
an episode driven against stand-ins for the reasoner and the arm."""

from __future__ import annotations

import logging
import queue
import threading
import time
from pathlib import Path

import pytest
import zenoh

from syrepoe.services.planner.episode import EpisodeReport
from syrepoe.services.planner.journal import PlannerJournal, Sent, Started
from syrepoe.services.planner.service import (
    PlannerConfig,
    give_work_order,
    next_command,
    parser,
    planner_config,
    run_episode,
)
from syrepoe.shared.config import from_args
from syrepoe.shared.keys import Keys
from syrepoe.shared.messages import (
    ArmCommand,
    ArmResult,
    EpisodeReset,
    GroundTruth,
    ObjectState,
    PlaceResult,
    ReasonerState,
    RowState,
    ServiceStats,
    SidewaysPushSuggestion,
    WorldModelState,
)
from syrepoe.shared.node import Node, local_session
from syrepoe.shared.shelves import knowledge_base_shelf
from syrepoe.shared.wire import decode, encode

REAL = knowledge_base_shelf("real_shelf")
X0, X1, D = REAL.row_centre(0), REAL.row_centre(1), REAL.object_type.depth


def _state(rows: list[tuple[int, bool, bool]], objects: list[tuple[float, float]] = (),  # type: ignore[assignment]
           suggestions: tuple[SidewaysPushSuggestion, ...] = ()) -> WorldModelState:
    done = all(c == 3 or (o and b) for c, o, b in rows)
    return WorldModelState(
        tuple(ObjectState(f"object_{i}", x, y, None, "sight", 1.0) for i, (x, y) in enumerate(objects)),
        tuple(RowState(i, REAL.row_centre(i), c, 3, o, b) for i, (c, o, b) in enumerate(rows)), done, suggestions)


def test_the_next_command_is_the_plans_first_step_on_the_rows() -> None:
    # row 0 empty: place there; its front slot is the row centre, one half depth in
    cmd = next_command(_state([(0, False, False), (3, True, True)]), REAL, 4)
    assert cmd == ArmCommand(4, "place", 0, X0, D / 2)
    # row 1 has a free-standing front object: push it back by one depth before the next place
    plan: list[str] = []
    cmd = next_command(_state([(3, True, True), (1, True, False)], [(X0, D / 2), (X1, D / 2)]), REAL, 5, plan)
    assert cmd == ArmCommand(5, "push", 1, X1, D / 2, D) and plan[0].startswith("(push row1")
    # a sideways-push suggestion of the reasoner goes first
    nudge = SidewaysPushSuggestion("object_0", X0 + 0.01, D / 2, -0.01)
    cmd = next_command(_state([(1, True, False), (0, False, False)], [(X0 + 0.01, D / 2)], (nudge,)), REAL, 6)
    assert cmd == ArmCommand(6, "push_sideways", x=X0 + 0.01, y=D / 2, dx=-0.01)
    assert next_command(_state([(3, True, True), (3, True, False)]), REAL, 7) is None  # nothing left to do


class StandIns:
    """The services the planner needs, played by the test: their liveliness tokens, an arm that
    answers each command with its result (in a thread of its own: no Zenoh calls in a callback),
    and a reasoner whose model is done after ``full_after`` places."""

    def __init__(self, session: zenoh.Session, keys: Keys, full_after: int, places_fail: bool = False) -> None:
        self.session, self.keys, self.full_after, self.places_fail = session, keys, full_after, places_fail
        self.commands: list[ArmCommand] = []
        self.drop_first: list[ArmCommand] | None = None  # set: the first command is lost and the arm restarts
        self.truth = GroundTruth(((X0, D / 2),), (1, 0), False)
        self._inbox: queue.Queue[ArmCommand | None] = queue.Queue()
        self._kept = [session.liveliness().declare_token(keys.alive(service))  # a dropped token is undeclared
                      for service in ("arm", "reasoner", "perception", "haptics")]
        self._worker = threading.Thread(target=self._serve, daemon=True)
        self._worker.start()
        session.declare_subscriber(keys.command, lambda s: self._inbox.put(decode(s.payload.to_bytes(), ArmCommand)))
        session.declare_queryable(keys.ground_truth, lambda q: q.reply(keys.ground_truth, encode(self.truth)))
        # the reasoner's counters, as a failure's report quotes them
        reasoner_stats = ServiceStats("reasoner", {keys.result: 2}, {keys.observation: 1}, "observation: bad pose")
        session.declare_queryable(keys.stats("reasoner"),
                                  lambda q: q.reply(keys.stats("reasoner"), encode(reasoner_stats)))

    def _serve(self) -> None:
        while (cmd := self._inbox.get()) is not None:
            if self.drop_first is not None and not self.drop_first:
                self.drop_first.append(cmd)
                self._kept[0].undeclare()  # the arm crashed with the command ...
                self._kept[0] = self.session.liveliness().declare_token(self.keys.alive("arm"))  # ... and is back
                continue
            self.commands.append(cmd)
            result = PlaceResult(float(cmd.action_id), cmd.x, cmd.y, success=not self.places_fail) \
                if cmd.action == "place" else None
            self.session.put(self.keys.result, encode(ArmResult(cmd.action_id, cmd.action, cmd.row, result, 1.5)))
            done = sum(c.action == "place" and not self.places_fail for c in self.commands) >= self.full_after
            rows = [(3, True, False), (3 if done else 0, done, False)]
            # the world as the model has it (the honest report compares them)
            objects = [(REAL.row_centre(r), (k + 0.5) * D) for r, (c, _, _) in enumerate(rows) for k in range(c)]
            self.truth = GroundTruth(tuple(objects), (3, 3 if done else 0), done)
            if cmd.action_id == 0:  # a malformed state first: the planner counts it and waits on
                self.session.put(self.keys.reasoner_state, b"\x81\xa4type\xa5state")
            self.session.put(self.keys.reasoner_state,
                             encode(ReasonerState(cmd.action_id, cmd.action_id, _state(rows, objects))))

    def close(self) -> None:
        self._inbox.put(None)
        self._worker.join(10)


def _against_stand_ins(places_fail: bool = False) -> tuple[StandIns, EpisodeReport, ServiceStats, float]:
    """An episode of the planner against :class:`StandIns` (done after one place): the stand-ins,
    the report, the planner's counters and the episode's wall time (s)."""
    session = local_session()
    try:
        services = StandIns(session, Keys(), full_after=1, places_fail=places_fail)
        node = Node("planner", session, Keys(), threading.Event())
        t0 = time.monotonic()
        report = run_episode(node, PlannerConfig(REAL), alive_timeout=10)
        wall = time.monotonic() - t0
        services.close()
        return services, report, node.stats.snapshot(), wall
    finally:
        session.close()


def test_an_episode_ends_when_the_reasoner_says_done_and_reports_what_happened() -> None:
    services, report, stats, wall = _against_stand_ins()
    keys = Keys()
    assert [c.action for c in services.commands] == ["observe", "place"] and services.commands[1].row == 1
    assert report.success and report.done_reported and not report.error
    assert report.actions == [{"action": "place", "row": 1, "result": "success"}]
    assert report.decision_ms == [1.5, 1.5] and report.ground_truth["rows"] == [{"count": 3}, {"count": 3}]
    assert report.full and report.model_exact and report.max_pose_error_mm == 0.0
    assert len(report.ground_truth["objects"]) == len(report.world_model["objects"]) == 6  # type: ignore[arg-type]
    assert stats.rejected == {keys.reasoner_state: 1} and "no schema_version" in stats.last_error
    assert 0 < report.episode_seconds <= wall + 0.001  # the episode's own time, not a clock reading


def test_an_action_that_keeps_failing_with_nothing_learned_ends_the_episode_at_once() -> None:
    # before: 197 identical failed "place row 1" until the 200-action bound (a livelock); now the
    # failed place is not tried again on the same model, a fresh image is, and when that changes
    # nothing the episode says it is stuck
    services, report, _, _ = _against_stand_ins(places_fail=True)
    assert [c.action for c in services.commands] == ["observe", "place", "observe"]
    assert not report.success and report.actions == [{"action": "place", "row": 1, "result": "failed"}]
    assert report.error.startswith("stuck: place")
    assert "a fresh image changed nothing in the world model" in report.error
    # where the chain of messages stopped, from each service's counters
    assert "arm: no answer" in report.error
    assert "reasoner: accepted arm/result 2; rejected 1 (the last: observation: bad pose)" in report.error


def test_an_episode_fails_with_the_name_of_a_service_that_went_away_for_good() -> None:
    session, keys = local_session(), Keys()
    try:
        others = [session.liveliness().declare_token(keys.alive(s)) for s in ("reasoner", "perception", "haptics")]
        arm = session.liveliness().declare_token(keys.alive("arm"))
        # the arm goes away when the first command reaches it
        session.declare_subscriber(keys.command, lambda s: arm.undeclare())
        report = run_episode(Node("planner", session, keys, threading.Event()),
                             PlannerConfig(REAL, step_timeout=20, recovery_timeout=1.0), alive_timeout=10)
        assert others  # held until here
    finally:
        session.close()
    assert not report.success and report.error.startswith(
        "the arm service went away during the episode and did not come back within 1 s")


def test_a_service_that_comes_back_gets_the_command_again_and_the_episode_goes_on(tmp_path: Path) -> None:
    # the first command is lost with the arm; the arm comes back (restarted): the command is sent
    # again and the episode ends as it would have; the journal has it all
    session, keys = local_session(), Keys()
    lost: list[ArmCommand] = []
    try:
        services = StandIns(session, keys, full_after=1)
        services.drop_first = lost
        journal = PlannerJournal(tmp_path / "planner.journal")
        journal.read()
        node = Node("planner", session, keys, threading.Event())
        report = run_episode(node, PlannerConfig(REAL, step_timeout=20), alive_timeout=10, journal=journal)
        journal.close()
        services.close()
    finally:
        session.close()
    assert [c.action_id for c in lost] == [0] and [c.action for c in services.commands] == ["observe", "place"]
    assert report.success and report.actions == [{"action": "place", "row": 1, "result": "success"}]
    resume = PlannerJournal(tmp_path / "planner.journal").read()
    assert resume.last_sent == services.commands[-1] and [r.action_id for r in resume.heard] == [0, 1]


def test_a_damaged_line_in_the_journal_is_where_the_planner_goes_on_from(tmp_path: Path) -> None:
    # one garbage line used to crash-loop the planner at every restart
    path = tmp_path / "planner.journal"
    journal = PlannerJournal(path)
    journal.read()
    journal.write(Started(0))
    journal.write(Sent(ArmCommand(0, "observe")))
    journal.write(Sent(ArmCommand(1, "place", 1, X1, D / 2)))
    journal.close()
    lines = path.read_bytes().splitlines(keepends=True)
    path.write_bytes(b"".join(lines[:2]) + b"{not json\n" + lines[2])
    resume = PlannerJournal(path).read()
    assert resume.episode == 0 and resume.last_sent == ArmCommand(0, "observe")  # it re-sends that one first
    assert (tmp_path / "planner.journal.damaged").exists()


def test_a_work_order_waits_for_a_service_that_is_away_at_the_boundary(caplog: pytest.LogCaptureFixture) -> None:
    # a service killed between two episodes used to fail the next episode at once ("did not
    # confirm the reset within 10 s", though nobody had waited) and every one after it
    session, keys = local_session(), Keys()
    waiting = threading.Event()
    order = EpisodeReset(1, 7, None, REAL)
    got: list[EpisodeReset] = []

    class Said(logging.Handler):
        def emit(self, record: logging.LogRecord) -> None:
            if "waiting up to" in record.getMessage():
                waiting.set()

    said = Said()
    logging.getLogger("syrepoe.planner").addHandler(said)
    try:
        node = Node("planner", session, keys, threading.Event())
        done: list[BaseException | None] = []
        t = threading.Thread(target=lambda: done.append(_give(node, order)))
        t.start()
        assert waiting.wait(20), "the planner did not wait for the missing service"

        def on_reset(query: zenoh.Query) -> None:
            assert query.payload is not None
            got.append(decode(query.payload.to_bytes(), EpisodeReset))
            query.reply(query.key_expr, b"")

        session.declare_queryable(keys.reset("arm"), on_reset)  # the arm is back
        token = session.liveliness().declare_token(keys.alive("arm"))
        t.join(30)
        assert done == [None] and got == [order]
        assert not node.stop.is_set()  # waiting for a service must not stop the planner (it once did)
        with pytest.raises(TimeoutError, match=r"reasoner did not confirm .* nor within the recovery time \(0.2 s\)"):
            give_work_order(node, order, 0.2, ("arm", "reasoner"))  # one that stays away: said, in time
        token.undeclare()
    finally:
        logging.getLogger("syrepoe.planner").removeHandler(said)
        session.close()


def _give(node: Node, order: EpisodeReset) -> BaseException | None:
    try:
        give_work_order(node, order, 30.0, ("arm",))
    except BaseException as e:  # handed to the test
        return e
    return None


def test_a_service_restarted_before_the_episode_watched_it_counts_as_back() -> None:
    # killed right after the work order, restarted before the episode's liveliness watch began:
    # the planner saw only its new token, never the old one go, and re-sent nothing (a 30 s stall)
    from syrepoe.services.planner.liveness import Liveness
    from syrepoe.shared.node import Inbox, Stats

    liveness = Liveness(Inbox(Stats("planner")), threading.Event())
    liveness.on_change("reasoner", True)
    assert liveness.returned() == ["reasoner"] and not liveness.away
    liveness.on_change("arm", False)
    liveness.on_change("arm", True)
    assert liveness.returned() == ["arm"] and liveness.returned() == []


def test_the_pose_filter_decides_the_looks_again_and_the_check_of_done() -> None:
    """``planner.look_again`` (mm) reaches the planner in metres under the kalman filter; under the
    paper's rule (variances that are the margin's, not measured) no fresh images and no check."""
    shelf = knowledge_base_shelf("real_shelf")
    args = parser().parse_args(["--set", "planner.look_again=6"])
    kalman = planner_config(args, shelf, from_args(args))
    assert kalman.look_again == pytest.approx(0.006) and kalman.probe_short_done
    args = parser().parse_args(["--set", "planner.look_again=6", "--set", "reasoner.pose_filter=last"])
    last = planner_config(args, shelf, from_args(args))
    assert (last.look_again, last.probe_short_done) == (0.0, False)
