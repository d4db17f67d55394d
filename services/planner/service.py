"""The planner service: plans on the reasoner's row abstraction and drives an episode.

The loop of thesis Fig. 3.2: take an image (``observe``), then until the reasoner
says the shelf is done: plan on the rows (PDDL, the search planner), send the plan's
first action to the arm, wait until the reasoner has applied its result and the
observation after it, replan. Sideways-push suggestions of the reasoner (thesis
Eq. 3.2) go first. A required service whose liveliness token goes away is waited for
(the launcher restarts a crashed process): when it is back, the command under way is sent
again (the arm executes an id at most once, the reasoner applies a result once); one that
stays away longer than the recovery time ends the episode with an error, as does a bound
on actions or on the time of a step. With a journal, a restarted planner resumes its episode.
"""

from __future__ import annotations

import argparse
import functools
import logging
import queue
import sys
import threading
import time
import zlib
from collections.abc import Iterator
from dataclasses import asdict, dataclass, field
from pathlib import Path

import zenoh

from planning.grounding import ground
from planning.pddl import parse_domain, parse_problem
from planning.solver import ROWS_HEURISTIC, solve_task
from services.planner.journal import Heard, PlannerJournal, Reported, Resume, Sent, Started
from services.planner.rows import DOMAIN_FILES, Row, problem
from shared import argtypes, jsonout
from shared.bus import query_stats, reset_services, wait_alive
from shared.keys import Keys
from shared.messages import (
    ArmAction,
    ArmCommand,
    ArmResult,
    EpisodeReset,
    GroundTruth,
    ObjectState,
    ReasonerState,
    Reconciled,
    RowState,
    ShelfSpec,
    WorldModelState,
)
from shared.node import Inbox, Node, Publisher
from shared.recording import Recording, at
from shared.service import serve, service_parser
from shared.shelves import knowledge_base_shelves
from shared.wire import WireError, decode, encode

log = logging.getLogger("syrepoe.planner")
REQUIRED = ("arm", "reasoner", "perception", "haptics")
DOMAIN = parse_domain(DOMAIN_FILES["strips"].read_text(encoding="utf-8"), str(DOMAIN_FILES["strips"]))


class EpisodeFailed(RuntimeError):
    """The episode cannot go on; the message says why."""


@dataclass(frozen=True)
class PlannerConfig:
    """The shelf, the bounds of an episode, and the episodes to run.

    ``resets``: one per episode on the running stack (the arm's new world, the reasoner's
    empty model); none: one episode in the world the arm started with. ``stay``: after the
    episodes, stay up until stopped (``syrepoe up``).
    """

    shelf: ShelfSpec | None  # None: every episode's work order names its shelf (resets with a shelf)
    max_actions: int = 200
    step_timeout: float = 30.0  # s for one action's result and observation
    resets: tuple[EpisodeReset, ...] = ()
    stay: bool = False
    recovery_timeout: float = 60.0  # s a required service may be away (restarting) before the episode fails
    journal: Path | None = None  # the planner's journal (services.planner.journal); None: keep none


@dataclass
class EpisodeReport:
    """What ``syrepoe episode --json`` prints."""

    success: bool = False
    done_reported: bool = False
    actions: list[dict[str, object]] = field(default_factory=list)
    world_model: dict[str, object] = field(default_factory=dict)
    ground_truth: dict[str, object] = field(default_factory=dict)
    objects_present: int = 0
    objects_known: int = 0
    decision_ms: list[float] = field(default_factory=list)
    error: str = ""
    # simulation only: simulated seconds and the pushes as the world saw them
    simulation: dict[str, object] = field(default_factory=dict)
    episode_seconds: float = 0.0  # wall time of this episode, from the first command to the report
    # a store visit: the shelf, the visit (0: the first), whether the stored model was used, what the
    # customers did before it, and what the reasoner made of its stored beliefs
    shelf: str = ""
    visit: int | None = None
    memory: bool | None = None
    customers: list[dict[str, object]] = field(default_factory=list)
    reconciled: dict[str, int] = field(default_factory=dict)


def next_command(state: WorldModelState, shelf: ShelfSpec, action_id: int,
                 plan_out: list[str] | None = None) -> ArmCommand | None:
    """The next action: a suggested sideways push, else the first step of an optimal plan; None if none.
    ``plan_out`` receives the whole plan."""
    if state.suggestions:
        s = state.suggestions[0]
        return ArmCommand(action_id, "push_sideways", x=s.x, y=s.y, dx=s.dx)
    plan: list[str] = []
    for i, r in enumerate(state.rows):
        plan += _row_plan(Row.from_state(r), i)
        if plan and plan_out is None:
            break  # the first step is all that is needed
    if not plan:
        return None
    if plan_out is not None:
        plan_out.extend(plan)
    words = plan[0].strip("()").split()
    action: ArmAction = "place" if words[0] == "place" else "push"
    row = int(words[1].removeprefix("row"))
    d = shelf.object_type.depth
    if action == "place":
        return ArmCommand(action_id, "place", row=row, x=shelf.row_centre(row), y=d / 2)
    in_row = [o for o in state.objects if abs(o.x - shelf.row_centre(row)) < shelf.row_pitch / 2]
    front = min(in_row, key=lambda o: o.y)
    return ArmCommand(action_id, "push", row=row, x=front.x, y=front.y, distance=d)


@functools.lru_cache(maxsize=4096)
def _plan(problem_text: str) -> tuple[str, ...]:
    """The plan for a row problem. The search is deterministic, so a problem seen before
    (rows recur within an episode and across episodes) is answered from the cache."""
    task = ground(DOMAIN, parse_problem(problem_text, DOMAIN, "rows problem"))
    return tuple(solve_task(task, heuristic=ROWS_HEURISTIC).plan or ())


def _row_plan(row: Row, index: int) -> tuple[str, ...]:
    """Row ``index``'s part of the shelf's plan. The rows are independent: the shelf's problem
    decomposes into one sub-task per row, solved in row order, so its plan is the rows' plans
    one after the other (the same plans, checked on 3,000 random shelves). Planned alone, a
    row's state recurs far more often than a whole shelf's: the cache answers most decisions
    on a 5 x 10 shelf, where the shelf's state hardly ever recurs."""
    return tuple(a.replace("row0", f"row{index}") for a in _plan(problem([row])))


def warm_up(shelf: ShelfSpec, rounds: int = 8) -> None:
    """Before the first decision: every state a row of ``shelf`` can be in, planned (33 on a
    10-deep shelf, ~2 ms each: then no decision waits for a search), and the decision path a
    few times on a made-up state (Python specializes code that runs often: a fresh process's
    first decisions would otherwise be several times slower)."""
    cap = shelf.row_capacity
    for count in range(cap + 1):
        for occupied, blocked in ((False, False), (True, False), (True, True)):
            if count or not occupied:
                _row_plan(Row(count, occupied, blocked, cap), 0)
    d = shelf.object_type.depth
    objects = tuple(ObjectState(f"o{r}", shelf.row_centre(r), d / 2, None, "sight", 0.0) for r in range(shelf.rows))
    rows = tuple(RowState(r, shelf.row_centre(r), 1, shelf.row_capacity, True, False) for r in range(shelf.rows))
    state = encode(ReasonerState(0, 0, WorldModelState(objects, rows, False, ())))
    for i in range(rounds):
        next_command(decode(state, ReasonerState).state, shelf, i + 1)


class Liveness:
    """The required services during an episode, as their liveliness tokens tell: which are away
    and since when. A service that comes back (the launcher restarts what crashes) is reported
    once, so that the planner sends its command again."""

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


def run_episode(node: Node, config: PlannerConfig, alive_timeout: float | None = 30.0,
                journal: PlannerJournal | None = None, resume: Resume | None = None,
                order: EpisodeReset | None = None) -> EpisodeReport:
    """Runs one episode; the report says how it went (``error`` when it failed). It first waits
    up to ``alive_timeout`` s for the services it needs (None: they were seen up already).
    ``resume``: the episode was under way when this planner (re)started: it goes on from its
    last command, with the results heard before; ``journal`` records the episode as it goes.
    ``order``: the work order the services were reset with (its shelf is the episode's)."""
    session, keys, stop, rec = node.session, node.keys, node.stop, node.rec
    if rec is not None:
        import rerun as rr
    report = _report_of(order)
    shelf = order.shelf if order is not None and order.shelf is not None else config.shelf
    episode = node.child()  # what this episode declares, undeclared when it ends
    states = episode.subscribe(keys.reasoner_state, ReasonerState)
    results = episode.subscribe(keys.result, ArmResult)
    commands = episode.publisher(keys.command)
    heard: set[int] = set()
    if resume is not None:
        for r in resume.heard:
            _add_result(report, r, heard)
    episode.ready()
    started: float | None = None
    state: ReasonerState | None = None  # the last one: the report keeps it, also when the episode fails
    liveness = Liveness(states, stop)
    episode.wake_on_stop(states)

    def send(cmd: ArmCommand) -> None:
        if journal is not None:
            journal.write(Sent(cmd))
        commands.put(cmd)

    def await_state(cmd: ArmCommand) -> ReasonerState:
        while True:
            try:
                return _await_state(states, liveness, cmd.action_id, config.step_timeout, config.recovery_timeout)
            except _Returned as e:  # a service is back: what it may have missed comes again
                log.info("%s back: action %d sent again", ", ".join(e.services), cmd.action_id)
                commands.put(cmd)
            finally:
                _take_results(results, report, heard, journal)

    cmd = ArmCommand(0, "observe") if resume is None or resume.last_sent is None else resume.last_sent
    try:
        if alive_timeout is not None:
            wait_alive(session, keys, REQUIRED, alive_timeout)
        if shelf is None:
            raise EpisodeFailed("the planner has no shelf: give it --rows/--depth (the services' shelf) or work "
                                "orders (--store)")
        if order is None and (why := _no_shelf(session, keys)):
            raise EpisodeFailed(f"{why}; start the services with the shelf (--rows/--depth), or give the planner "
                                "work orders (--episodes, --fresh-world or --store)")
        episode.on_liveliness(liveness.on_change)
        started = time.monotonic()
        send(cmd)
        state = await_state(cmd)
        if rec is not None and order is not None:
            at(rec, cmd.action_id, state.t)
            rec.log("log", rr.TextLog(f"episode {order.episode}: " + describe_order(order)))
        while not state.state.done:
            if stop.is_set():
                raise EpisodeFailed("stopped")
            if cmd.action_id >= config.max_actions:
                raise EpisodeFailed(f"the shelf is not done after {config.max_actions} actions")
            _all_back(states, liveness, config.recovery_timeout)
            _result_of(cmd, results, commands, report, heard, journal)
            plan: list[str] = []
            nxt = next_command(state.state, shelf, cmd.action_id + 1, plan)
            if nxt is None:
                raise EpisodeFailed("no action can change the shelf, yet the reasoner does not report it done")
            cmd = nxt
            log.info("action %d: %s row %d", cmd.action_id, cmd.action, cmd.row)
            send(cmd)
            if rec is not None:
                show_decision(rec, cmd, plan, state.t)
            state = await_state(cmd)
        report.done_reported = True
        if rec is not None:
            at(rec, cmd.action_id, state.t)
            rec.log("log", rr.TextLog("the reasoner reports the shelf done", level=rr.TextLogLevel.INFO))
    except (EpisodeFailed, TimeoutError) as e:
        report.error = str(e) + _where_it_stopped(session, keys)
        log.error("episode failed: %s", report.error)
        if rec is not None:
            rec.log("log", rr.TextLog(f"episode failed: {report.error}", level="ERROR"))
    finally:
        if state is not None:
            report.world_model = {"rows": [{"count": r.count} for r in state.state.rows]}
            report.objects_known = len(state.state.objects)
            if state.reconciled:
                report.reconciled = Reconciled.tally(state.reconciled)
        if started is not None:
            _take_results(results, report, heard, journal, wait_for=cmd.action_id)
        truth = _ground_truth(session, keys)
        if truth is not None:
            report.ground_truth = {"rows": [{"count": c} for c in truth.row_counts]}
            report.objects_present = len(truth.objects)
            report.success = report.done_reported and truth.full and not report.error
            report.simulation = {"sim_time": truth.sim_time, "pushes": [p.to_dict() for p in truth.pushes]}
            report.customers = [c.to_dict() for c in truth.customers]
        if started is not None:
            report.episode_seconds = round(time.monotonic() - started, 3)
        episode.close()
    return report


def show_decision(rec: Recording, cmd: ArmCommand, plan: list[str], t: float) -> None:
    """A decision in the log, and its whole plan as a document (the log's line is one step)."""
    import rerun as rr

    at(rec, cmd.action_id, t)
    why = "the reasoner suggests it (thesis Eq. 3.2)" if cmd.action == "push_sideways" else (
        f"the first of {len(plan)} steps of an optimal plan")
    where = f"row {cmd.row}" if cmd.action != "push_sideways" else f"at ({cmd.x:.3f}, {cmd.y:.3f}) by {cmd.dx:+.3f} m"
    rec.log("log", rr.TextLog(f"decision {cmd.action_id}: {cmd.action} {where}: {why}", level=rr.TextLogLevel.INFO))
    steps = "\n".join(f"{i}. `{step}`" for i, step in enumerate(plan, start=1)) or "(no plan: a suggested push)"
    rec.log("plan", rr.TextDocument(f"**Decision {cmd.action_id}**: {cmd.action} {where}\n\n{steps}",
                                    media_type=rr.MediaType.MARKDOWN))


def episodes(node: Node, config: PlannerConfig, journal: PlannerJournal | None = None,
             resume: Resume | None = None) -> Iterator[EpisodeReport]:
    """The episodes of ``config``, one report each: without resets one episode in the world
    the arm has; else, per reset, the arm and the reasoner start afresh (a new world, an empty
    world model) and an episode runs (:func:`run_episode`); ``journal`` records them. ``resume``:
    what the journal held at a restart: the episodes reported already are left out and the one
    under way is resumed."""
    session, keys, rec = node.session, node.keys, node.rec
    resume = resume or Resume()
    first = True
    for n, reset in enumerate(config.resets or (None,)):
        if node.stop.is_set() or n in resume.reported:
            continue
        under_way = resume if resume.episode == n else None
        if reset is not None and under_way is None:
            try:
                if first:  # later, a service that went away fails the episode or its reset
                    wait_alive(session, keys, REQUIRED, 30.0)
                reset_services(session, keys, reset, ("arm", "reasoner", "perception", "haptics"))
            except (RuntimeError, TimeoutError) as e:  # this episode cannot run; the next work order may
                failed = _report_of(reset)
                failed.error = str(e)
                first = False
                yield failed
                if journal is not None:
                    journal.write(Started(n))
                    journal.write(Reported(n, False))
                continue
            if rec is not None:  # its line in the log comes with the first image (on the world's clock)
                rec.at_order(reset)
        if journal is not None and under_way is None:
            journal.write(Started(n))
        elif under_way is not None:
            log.info("episode %d resumed at action %d (%d results heard before the restart)", n,
                     -1 if under_way.last_sent is None else under_way.last_sent.action_id, len(under_way.heard))
        report = run_episode(node, config, alive_timeout=30.0 if first else None, journal=journal, resume=under_way,
                             order=reset)
        first = False
        yield report
        if journal is not None:
            journal.write(Reported(n, report.success))


def _report_of(order: EpisodeReset | None) -> EpisodeReport:
    """An episode's report before it runs: at a store visit, with the shelf, the visit and memory."""
    report = EpisodeReport()
    if order is not None and order.store_shelf is not None:
        report.shelf, report.visit, report.memory = order.store_shelf, order.visit, order.memory
    return report


def describe_order(order: EpisodeReset) -> str:
    """A work order in a few words."""
    where = "" if order.shelf is None else f"{order.shelf.name}, "
    if order.visit is not None:
        return f"{where}visit {order.visit}, seed {order.seed}" + ("" if order.memory else ", empty model")
    return f"{where}seed {order.seed}" + ("" if order.initial is None else f", {order.initial}")


def store_orders(shelves: list[ShelfSpec], visits: int, seed: int, memory: bool = True) -> tuple[EpisodeReset, ...]:
    """The work orders of a store run: every shelf in turn, ``visits`` times; each visit's seed
    (the shelf's first world, then its customers) comes from ``seed``, the shelf and the visit
    (:func:`visit_seed`), so that the same seed gives the same run, with and without memory."""
    orders: list[EpisodeReset] = []
    for visit in range(visits):
        for shelf in shelves:
            orders.append(EpisodeReset(len(orders), visit_seed(seed, shelf.name, visit), shelf=shelf, visit=visit,
                                       memory=memory))
    return tuple(orders)


def visit_seed(seed: int, shelf: str, visit: int) -> int:
    """The seed of one shelf's visit (see :func:`store_orders`): from the run's seed, the shelf's
    name (a stable hash: a run of some shelves gives them the worlds of a run of all) and the visit."""
    return (seed * 1_000_003 + zlib.crc32(shelf.encode("utf-8")) + visit * 104_729) % (1 << 31)


def run(node: Node, config: PlannerConfig) -> int:
    """Runs the episodes and prints each report as a JSON line; with ``config.stay``, then stays
    up until ``node.stop``. Exit status 0 if every episode succeeded, else 1 (with a journal, the
    episodes reported before a restart count too)."""
    for shelf in {s.name: s for s in (config.shelf, *(r.shelf for r in config.resets)) if s is not None}.values():
        warm_up(shelf)
    journal = None if config.journal is None else PlannerJournal(config.journal)
    resume = None if journal is None else journal.read()
    ok = resume is None or all(resume.reported.values())
    try:
        for report in episodes(node, config, journal, resume):
            print(jsonout.dumps(asdict(report)), file=sys.stdout, flush=True)
            ok &= report.success
    finally:
        if journal is not None:
            journal.close()
    if config.stay:
        node.ready()
        node.stop.wait()
    node.close()
    return 0 if ok else 1


class _Returned(Exception):
    """Services came back while a state was awaited (their names)."""

    def __init__(self, services: list[str]) -> None:
        super().__init__(", ".join(services))
        self.services = services


def _await_state(states: Inbox[ReasonerState], liveness: Liveness, action_id: int, timeout: float,
                 recovery_timeout: float) -> ReasonerState:
    """The reasoner's state once it has applied action ``action_id`` and the observation after it.
    _Returned when a service that was away comes back (it may have missed the action's messages);
    EpisodeFailed if one stays away over ``recovery_timeout`` s; TimeoutError after ``timeout`` s
    without the state while every service is up."""
    deadline = time.monotonic() + timeout
    while True:
        if back := liveness.returned():
            raise _Returned(back)
        liveness.check(recovery_timeout)
        if liveness.away:  # the step's time runs from when everything is up again
            deadline = time.monotonic() + timeout
        left = deadline - time.monotonic()
        if left <= 0:
            raise TimeoutError(f"the reasoner did not report action {action_id} and the observation after it "
                               f"within {timeout:g} s")
        received = states.get(timeout=min(left, 1.0) if liveness.away else left)
        if received is None:
            continue  # woken by a liveliness change, or time to look again
        s = received.message
        log.debug("reasoner state: applied %d, observed after %d", s.applied_action, s.observed_after)
        if s.applied_action >= action_id and s.observed_after >= action_id:
            return s


def _result_of(cmd: ArmCommand, results: Inbox[ArmResult], commands: Publisher, report: EpisodeReport,
               heard: set[int], journal: PlannerJournal | None) -> None:
    """Makes sure the report has ``cmd``'s result before the next command: a result can reach the
    reasoner and not the planner (an arm killed while it sent it to one peer and not yet to the
    other). Waits a moment for it (results and states come on different keys); if it still has
    not come, sends ``cmd`` again: the arm answers a repeated id with its stored result."""
    _take_results(results, report, heard, journal, wait_for=cmd.action_id, wait=0.2)
    if cmd.action_id not in heard:
        log.warning("no result of action %d heard: asking the arm again", cmd.action_id)
        commands.put(cmd)
        _take_results(results, report, heard, journal, wait_for=cmd.action_id, wait=5.0)


def _all_back(states: Inbox[ReasonerState], liveness: Liveness, recovery_timeout: float) -> None:
    """Before a new command: waits until every required service is up (EpisodeFailed if one stays
    away over ``recovery_timeout`` s); the states that come meanwhile are not needed."""
    liveness.returned()
    while liveness.away:
        liveness.check(recovery_timeout)
        states.get(timeout=1.0)
        liveness.returned()


def _where_it_stopped(session: zenoh.Session, keys: Keys) -> str:
    """The services' counters, to tell from a failure where the chain of messages stopped."""
    parts = []
    for service in ("arm", "haptics", "perception", "reasoner"):
        try:
            s = query_stats(session, keys, service, timeout=1.0)
        except TimeoutError:
            parts.append(f"{service}: no answer")
            continue
        accepted = ", ".join(f"{k.rsplit('/', 2)[-2]}/{k.rsplit('/', 1)[-1]} {n}" for k, n in s.accepted.items())
        rejected = sum(s.rejected.values())
        parts.append(f"{service}: accepted {accepted or 'nothing'}; rejected {rejected}"
                     + (f" (the last: {s.last_error})" if rejected and s.last_error else ""))
    return " [" + "; ".join(parts) + "]"


def _add_result(report: EpisodeReport, r: ArmResult, heard: set[int]) -> bool:
    """Adds an arm's result to the report unless it is there already (a result sent again)."""
    if r.action_id in heard:
        return False
    heard.add(r.action_id)
    if r.decision_ms is not None:
        report.decision_ms.append(round(r.decision_ms, 3))
    if r.action != "observe":
        ok = r.result is not None and r.result.success  # None: a push haptics stopped before it moved
        report.actions.append({"action": r.action, "row": r.row,
                               "result": "success" if ok else ("blocked" if r.blocked else "failed")})
    return True


def _take_results(results: Inbox[ArmResult], report: EpisodeReport, heard: set[int],
                  journal: PlannerJournal | None, wait_for: int | None = None, wait: float = 1.0) -> None:
    """The arm's results that came, into the report (and the journal); with ``wait_for``, waiting
    up to ``wait`` s for that action's (results and the reasoner's states come on different keys,
    and Zenoh keeps the order of one key only)."""
    deadline = time.monotonic() + wait
    while True:
        pending = wait_for is not None and wait_for not in heard
        received = results.get(timeout=max(0.0, deadline - time.monotonic()) if pending else 0)
        if received is None:
            return
        if _add_result(report, received.message, heard) and journal is not None:
            journal.write(Heard(received.message))


def _no_shelf(session: zenoh.Session, keys: Keys) -> str | None:
    """Why the reasoner cannot take part in an episode without a work order (it has no shelf), or None."""
    for reply in session.get(keys.reasoner_state, timeout=2.0):
        if reply.err is not None:
            return reply.err.payload.to_bytes().decode("utf-8", "replace")
        return None
    return None


def _ground_truth(session: zenoh.Session, keys: Keys) -> GroundTruth | None:
    for reply in session.get(keys.ground_truth, timeout=2.0):
        if reply.ok is not None:
            try:
                return decode(reply.ok.payload.to_bytes(), GroundTruth, keys.ground_truth)
            except WireError:
                return None
    return None


def parser() -> argparse.ArgumentParser:
    """The options of ``syrepoe-planner``."""
    ap = service_parser("planner", __doc__)
    ap.add_argument("--max-actions", type=int, default=200, help="an episode fails after this many actions")
    ap.add_argument("--step-timeout", type=argtypes.seconds, default=30.0,
                    help="seconds for the result of an action and the observation after it")
    ap.add_argument("--verbose", action="store_true", help="log every reasoner state")
    ap.add_argument("--stay", action="store_true", help="after the episode, stay up until stopped (syrepoe up)")
    ap.add_argument("--episodes", type=int, default=1,
                    help="run this many episodes on the running stack, seeds --seed, --seed + 1, ...; each "
                         "starts with a reset of the arm's world and the reasoner (default 1: the world the "
                         "arm started with, no reset); one JSON line per episode")
    ap.add_argument("--fresh-world", action="store_true",
                    help="start every episode, a single one too, with a reset: a new world from --seed (or "
                         "--initial) and an empty world model (compose's planner job: each run a new episode)")
    ap.add_argument("--seed", type=argtypes.seed, default=0,
                    help="the first episode's seed (with --episodes or --fresh-world)")
    ap.add_argument("--initial", help="SPEC of every episode's world (with --episodes or --fresh-world; default: "
                                      "the generator)")
    ap.add_argument("--store", type=Path, metavar="KB",
                    help="a store run: the knowledge base (Turtle, `syrepoe store import`) whose shelves the robot "
                         "visits in turn, --visits times, one work order (and one JSON line) per shelf visit; "
                         "the services may start without a shelf")
    ap.add_argument("--visits", type=int, default=1, help="with --store: how often every shelf is visited (default 1)")
    ap.add_argument("--shelves", metavar="NAMES", help="with --store: only these shelves, comma-separated, in this "
                                                       "order (default: every shelf of the knowledge base, by name)")
    ap.add_argument("--no-memory", action="store_true",
                    help="with --store: every visit starts from an empty world model (the baseline of the "
                         "stored one)")
    ap.add_argument("--recovery-timeout", type=argtypes.seconds, default=60.0,
                    help="seconds a required service may be away (restarting) before the episode fails")
    ap.add_argument("--journal", type=Path, metavar="FILE",
                    help="record the episodes in FILE and, at start, go on from it: a restarted planner resumes "
                         "the episode under way and its report keeps what came before; default: no journal")
    return ap


def store_shelves(kb: Path, names: str | None) -> list[ShelfSpec]:
    """The shelves of the knowledge base ``kb`` a store run visits: ``names`` (comma-separated, in
    that order) or all, by name; ValueError naming what is wrong."""
    shelves = knowledge_base_shelves(kb)
    if not shelves:
        raise ValueError(f"--store {kb}: the knowledge base has no shelf")
    if names is None:
        return list(shelves.values())
    wanted = [n.strip() for n in names.split(",") if n.strip()]
    unknown = [n for n in wanted if n not in shelves]
    if unknown or not wanted:
        raise ValueError(f"--shelves: {', '.join(unknown) or 'none given'} not in {kb}; its shelves: "
                         f"{', '.join(shelves)}")
    return [shelves[n] for n in wanted]


def main(argv: list[str] | None = None) -> int:
    """``syrepoe-planner``: runs one episode and prints its report as JSON; exit 1 if it failed."""
    ap = parser()

    def configure(args: argparse.Namespace, shelf: ShelfSpec | None) -> PlannerConfig:
        if args.episodes < 1:
            raise ValueError(f"--episodes must be at least 1, got {args.episodes}")
        fresh = args.episodes > 1 or args.fresh_world
        resets = tuple(EpisodeReset(i, args.seed + i, args.initial, shelf) for i in range(args.episodes)) if fresh \
            else ()
        if args.store is not None:
            if fresh or args.initial is not None:
                raise ValueError("--store makes its own work orders: leave out --episodes, --fresh-world and --initial")
            resets = store_orders(store_shelves(args.store, args.shelves), args.visits, args.seed, not args.no_memory)
        elif args.visits != 1 or args.shelves is not None or args.no_memory:
            raise ValueError("--visits, --shelves and --no-memory go with --store")
        if shelf is None and not resets:
            raise ValueError("the planner needs a shelf: --rows and --depth (the services' shelf), or --store")
        if args.journal is not None and not args.journal.parent.is_dir():
            raise ValueError(f"--journal {args.journal}: the folder {args.journal.parent} does not exist")
        return PlannerConfig(shelf, args.max_actions, args.step_timeout, resets, args.stay, args.recovery_timeout,
                             args.journal)

    return serve("planner", ap, argv, configure, run)


if __name__ == "__main__":
    raise SystemExit(main())
