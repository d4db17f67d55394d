"""One episode, driven: the loop of thesis Fig. 3.2 over the bus.

Take an image (``observe``), then until the reasoner says the shelf is done: the next action
(:mod:`.policy`) to the arm, wait until the reasoner has applied its result and the
observation after it, decide again. A required service whose liveliness token goes away is
waited for (the launcher restarts a crashed process): when it is back, the command under way
is sent again (the arm executes an id at most once, the reasoner applies a result once); one
that stays away longer than the recovery time ends the episode with an error, as does a bound
on actions or on the time of a step. With a journal, a restarted planner resumes its episode.
"""

from __future__ import annotations

import contextlib
import logging
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import zenoh

from syrepoe.services.planner.journal import Heard, PlannerJournal, Resume, Sent
from syrepoe.services.planner.judge import check_model
from syrepoe.services.planner.liveness import EpisodeFailed, Liveness
from syrepoe.services.planner.policy import (
    Attempt,
    attempt_of,
    front_object,
    look_first,
    model_signature,
    next_command,
    probe_command,
    step_in_words,
)
from syrepoe.shared.bus import query_one, query_stats, timed_out, wait_alive
from syrepoe.shared.config import DEFAULTS
from syrepoe.shared.keys import Keys
from syrepoe.shared.messages import (
    ArmCommand,
    ArmResult,
    EpisodeReset,
    GroundTruth,
    ReasonerState,
    Reconciled,
    ServiceConfig,
    ShelfSpec,
    WorldModelState,
)
from syrepoe.shared.node import Inbox, Node, Publisher
from syrepoe.shared.recording import Recording, Rerun, at
from syrepoe.shared.stack import REQUIRED, STACK, WORK_ORDER_TAKERS
from syrepoe.shared.wire import WireError, decode

log = logging.getLogger("syrepoe.planner")
STATE_POLL = 1.0  # s without the state a command waits for before the planner asks the reasoner for it


@dataclass(frozen=True)
class PlannerConfig:
    """The shelf, the bounds of an episode, and the episodes to run.

    ``resets``: one per episode on the running stack (the arm's new world, the reasoner's
    empty model); none: one episode in the world the arm started with. ``stay``: after the
    episodes, stay up until stopped (``syrepoe up``), running an episode whenever one is asked
    for (``planner/stock``) in a new world from ``seed`` + its number (or ``initial``).
    """

    shelf: ShelfSpec | None  # None: every episode's work order names its shelf (resets with a shelf)
    max_actions: int = DEFAULTS.planner.max_actions
    step_timeout: float = DEFAULTS.planner.step_timeout  # s for one action's result and observation
    resets: tuple[EpisodeReset, ...] = ()
    stay: bool = False
    recovery_timeout: float = DEFAULTS.planner.recovery_timeout  # s a required service may be away (restarting)
    journal: Path | None = None  # the planner's journal (syrepoe.services.planner.journal); None: keep none
    pose_margin: float = DEFAULTS.reasoner.pose_margin  # the reasoner's: a belief this near its object is right
    # done short of the capacity is checked (policy.probe_command) under the reasoner's pose filter;
    # the paper's rule (reasoner.pose_filter = "last") stops there, as the paper does
    probe_short_done: bool = DEFAULTS.reasoner.pose_filter == "kalman"
    # a fresh image before hiding or pushing a front object less certain than this (m; policy.look_first;
    # 0 under the paper's rule, whose variances are the margin's, not measured)
    look_again: float = DEFAULTS.planner.look_again / 1000.0 if DEFAULTS.reasoner.pose_filter == "kalman" else 0.0
    # the worlds of the episodes asked for while it stays (planner/stock): seed + episode, SPEC initial
    seed: int = 1
    initial: str | None = None
    # the services each work order goes to: the table's (a stack with more, say the ROS 2 bridge, says so)
    takers: tuple[str, ...] = WORK_ORDER_TAKERS


@dataclass
class EpisodeReport:
    """What ``syrepoe episode --json`` prints. ``success`` is the thesis' criterion: the reasoner
    reported the shelf done, the shelf is full (``full``) and the world model is exact
    (``model_exact``: every object present in the model within the pose margin, no belief without
    an object, every row's count right; :mod:`.judge`); a real world, with no ground truth, never
    reports a success."""

    success: bool = False
    done_reported: bool = False
    full: bool = False
    model_exact: bool = False
    max_pose_error_mm: float | None = None  # the farthest a belief is from its object (None: no truth)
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
    # the configuration each service ran with, as it says itself (<service>/config): section.key -> value
    settings: dict[str, dict[str, object]] = field(default_factory=dict)


class Episode:
    """One episode on the bus (see the module docstring): what it declares (undeclared when it
    ends), the results heard, the last command sent and the reasoner's last state."""

    def __init__(self, node: Node, config: PlannerConfig, journal: PlannerJournal | None = None,
                 resume: Resume | None = None, order: EpisodeReset | None = None,
                 settings: dict[str, dict[str, object]] | None = None) -> None:
        self.node, self.config, self.journal, self.order = node, config, journal, order
        self.report = report_of(order)
        self.settings = settings  # the services' configuration, if asked already this run
        self.shelf = order.shelf if order is not None and order.shelf is not None else config.shelf
        self.bus = node.child()  # what this episode declares, undeclared when it ends
        keys = node.keys
        self.states = self.bus.subscribe(keys.reasoner_state, ReasonerState)
        self.results = self.bus.subscribe(keys.result, ArmResult)
        self.commands = self.bus.publisher(keys.command)
        self.heard: set[int] = set()
        if resume is not None:
            for r in resume.heard:
                _add_result(self.report, r, self.heard)
        self.bus.ready()
        self.started: float | None = None
        self.state: ReasonerState | None = None  # the last one: the report keeps it, also when the episode fails
        self.liveness = Liveness(self.states, node.stop)
        self.bus.wake_on_stop(self.states)
        self.cmd = ArmCommand(0, "observe") if resume is None or resume.last_sent is None else resume.last_sent

    def run(self, alive_timeout: float | None = 30.0) -> EpisodeReport:
        """Runs the episode; the report says how it went (``error`` when it failed). It first waits
        up to ``alive_timeout`` s for the services it needs (None: they were seen up already)."""
        session, keys, rec = self.node.session, self.node.keys, self.node.rec
        try:
            if alive_timeout is not None:  # and for the work orders' takers (the recorder: nothing shown is lost)
                wait_alive(session, keys, tuple(dict.fromkeys((*REQUIRED, *self.config.takers))), alive_timeout,
                           give_up=self.node.stop)  # SIGTERM ends it
            self.drive()
        except (EpisodeFailed, TimeoutError) as e:
            self.report.error = str(e) + _where_it_stopped(session, keys)
            log.error("episode failed: %s", self.report.error)
            if rec is not None:
                rec.log("log", Rerun.TextLog(f"episode failed: {self.report.error}", level="ERROR"))
        finally:
            self.finish()
        return self.report

    def drive(self) -> None:
        """Observe, then decide and act until the reasoner reports the shelf done; EpisodeFailed
        (or TimeoutError) saying why not."""
        session, keys, rec, config, order = self.node.session, self.node.keys, self.node.rec, self.config, self.order
        shelf = self.shelf
        if shelf is None:
            raise EpisodeFailed("the planner has no shelf: give it --rows/--depth (the services' shelf) or work "
                                "orders (--store)")
        if order is None and (why := _no_shelf(session, keys)):
            raise EpisodeFailed(f"{why}; start the services with the shelf (--rows/--depth), or give the planner "
                                "work orders (--episodes, --fresh-world or --store)")
        self.bus.on_liveliness(self.liveness.on_change)
        self.started = time.monotonic()
        self.send(self.cmd)
        state = self.await_state()
        failed: dict[Attempt, tuple[object, ...]] = {}  # attempt -> the model it failed on
        observed_on: tuple[object, ...] | None = None  # the model a fresh image was asked for on
        probed: set[Attempt] = set()  # what was tried to check a "done" short of the capacity
        looks: dict[str, int] = {}  # fresh images taken of an uncertain front object before acting on it
        placed: set[str] = set()  # the objects the arm placed: where it put them, no image needed
        previous = state.state
        while True:
            probe = None  # done, but short of the capacity: information to gather first
            if state.state.done:
                if config.probe_short_done:
                    probe = probe_command(state.state, shelf, self.cmd.action_id + 1, probed)
                if probe is None:
                    break
            if self.node.stop.is_set():
                raise EpisodeFailed("stopped")
            if self.cmd.action_id >= config.max_actions:
                raise EpisodeFailed(f"the shelf is not done after {config.max_actions} actions")
            _all_back(self.states, self.liveness, config.recovery_timeout)
            _result_of(self.cmd, self.results, self.commands, self.report, self.heard, self.journal)
            signature = model_signature(state.state)
            if self.cmd.action == "place" and self.report.actions and self.report.actions[-1]["result"] == "success" \
                    and (new := front_object(state.state, shelf, self.cmd.row)) is not None:
                placed.add(new.id)  # what a place put in a row is the row's front object
            if self.report.actions and self.cmd.action != "observe" and self.report.actions[-1]["result"] == "failed":
                failed[attempt_of(self.cmd, previous)] = signature  # not again until the model changes
            elif self.cmd.action == "observe" and self.cmd.action_id > 0 and signature == observed_on \
                    and not state.state.done:
                raise EpisodeFailed(f"stuck: {', '.join(f'{a} {r}' for a, r in sorted(failed, key=str))} failed, and "
                                    "a fresh image changed nothing in the world model")
            avoid = frozenset(a for a, on in failed.items() if on == signature)
            plan: list[str] = []
            if probe is not None:
                nxt: ArmCommand | None = probe
                known = sum(r.count for r in state.state.rows)
                tested = front_object(state.state, shelf, probe.row)
                why = (f"the reasoner says done with {known} of {shelf.capacity} objects: "
                       + ("a fresh image to check" if probe.action == "observe" else
                          f"a push of row {probe.row} (its front object {tested and tested.id}) tests whether it "
                          "takes more"))
                log.info("%s", why)
            else:
                nxt = next_command(state.state, shelf, self.cmd.action_id + 1, plan, avoid)
                why = _why(nxt, plan, state.state, shelf)
            if nxt is None:
                raise EpisodeFailed("no action can change the shelf, yet the reasoner does not report it done")
            if nxt.action == "observe":
                observed_on = signature
                why = "every action left failed on this world model: a fresh image"
                log.info("%s", why)
            elif (look := look_first(state.state, shelf, nxt, looks, config.look_again, placed)) is not None:
                log.info("the front object of row %d is not yet known well enough to %s: a fresh image first",
                         nxt.row, nxt.action)
                front = front_object(state.state, shelf, nxt.row)
                assert front is not None  # look_first looked at it
                why = (f"a fresh image first: row {nxt.row}'s front object {front.id} is known across to "
                       f"{1000 * (front.sigma or (0.0, 0.0))[0]:.1f} mm, more than planner.look_again "
                       f"({1000 * config.look_again:.1f} mm), before it is "
                       + ("pushed" if nxt.action == "push" else "hidden by a place"))
                nxt, observed_on = look, None  # not a fresh image after failures: no sign of being stuck
            previous = state.state
            self.cmd = nxt
            log.info("action %d: %s row %d", nxt.action_id, nxt.action, nxt.row)
            self.send(nxt)
            if rec is not None:
                show_decision(rec, nxt, plan, state.t, why)
            state = self.await_state()
        self.report.done_reported = True
        if rec is not None:
            at(rec, self.cmd.action_id, state.t)
            rec.log("log", Rerun.TextLog("the reasoner reports the shelf done", level="INFO"))

    def send(self, cmd: ArmCommand) -> None:
        """A command to the arm (journaled first: a restarted planner knows it was sent)."""
        if self.journal is not None:
            self.journal.write(Sent(cmd))
        self.commands.put(cmd)

    def await_state(self) -> ReasonerState:
        """The reasoner's state after the command under way; the command again when a service comes back."""
        while True:
            try:
                self.state = _await_state(self.states, self.liveness, self.cmd.action_id, self.config.step_timeout,
                                          self.config.recovery_timeout, self.ask_state)
                return self.state
            except _Returned as e:  # a service is back: what it may have missed comes again
                log.info("%s back: action %d sent again", ", ".join(e.services), self.cmd.action_id)
                self.commands.put(self.cmd)
            finally:
                _take_results(self.results, self.report, self.heard, self.journal)

    def ask_state(self) -> ReasonerState | None:
        """The reasoner's state as its queryable answers now (None: no answer, or none yet)."""
        try:
            return query_one(self.node.session, self.node.keys.reasoner_state, ReasonerState, STATE_POLL)
        except WireError as e:
            log.error("the reasoner's state, asked for: %s", e)
            return None

    def finish(self) -> None:
        """The report's world model, results and ground truth; what the episode declared undeclared."""
        report, state = self.report, self.state
        if state is not None:
            report.world_model = {"rows": [{"count": r.count} for r in state.state.rows],
                                  "objects": [{"id": o.id, "x": round(o.x, 5), "y": round(o.y, 5),
                                               "detection": o.detection} for o in state.state.objects]}
            report.objects_known = len(state.state.objects)
            if state.reconciled:
                report.reconciled = Reconciled.tally(state.reconciled)
        if self.started is not None:
            _take_results(self.results, report, self.heard, self.journal, wait_for=self.cmd.action_id)
        truth = _ground_truth(self.node.session, self.node.keys)
        if truth is not None:
            report.ground_truth = {"rows": [{"count": c} for c in truth.row_counts],
                                   "objects": [{"x": round(x, 5), "y": round(y, 5)} for x, y in truth.objects]}
            report.objects_present = len(truth.objects)
            report.full = truth.full
            wrong = "no world model to check against the shelf"
            if state is not None and self.shelf is not None:
                checked = check_model(self.shelf, [(o.x, o.y) for o in state.state.objects],
                                      [r.count for r in state.state.rows], truth.objects, truth.row_counts,
                                      self.config.pose_margin)
                report.model_exact, report.max_pose_error_mm = checked.exact, checked.max_pose_error_mm
                wrong = checked.why()
            report.success = report.done_reported and report.full and report.model_exact and not report.error
            if not report.success and not report.error:  # a report that is no success says why
                report.error = ("the shelf was not reported done" if not report.done_reported else
                                "the reasoner reported the shelf done, but it is not full" if not report.full else
                                wrong)
            report.simulation = {"sim_time": truth.sim_time, "pushes": [p.to_dict() for p in truth.pushes]}
            report.customers = [c.to_dict() for c in truth.customers]
        if self.started is not None:
            report.episode_seconds = round(time.monotonic() - self.started, 3)
        report.settings = self.settings or _settings(self.node.session, self.node.keys)
        self.bus.close()


def run_episode(node: Node, config: PlannerConfig, alive_timeout: float | None = 30.0,
                journal: PlannerJournal | None = None, resume: Resume | None = None,
                order: EpisodeReset | None = None, settings: dict[str, dict[str, object]] | None = None
                ) -> EpisodeReport:
    """Runs one episode; the report says how it went (``error`` when it failed). It first waits
    up to ``alive_timeout`` s for the services it needs (None: they were seen up already).
    ``resume``: the episode was under way when this planner (re)started: it goes on from its
    last command, with the results heard before; ``journal`` records the episode as it goes.
    ``order``: the work order the services were reset with (its shelf is the episode's);
    ``settings``: the services' configuration, if it was asked already (else it is asked at the end)."""
    return Episode(node, config, journal, resume, order, settings).run(alive_timeout)


def _why(cmd: ArmCommand | None, plan: list[str], state: WorldModelState, shelf: ShelfSpec) -> str:
    """Why the policy chose ``cmd``, in words: the reasoner's suggestion, or the plan's first step."""
    if cmd is None or cmd.action == "observe":
        return ""
    if cmd.action == "push_sideways":
        return (f"the reasoner suggests it (thesis Eq. 3.2): the object at ({cmd.x:.3f}, {cmd.y:.3f}) is off its "
                f"row's centre by {-cmd.dx * 1000:+.0f} mm")
    step = step_in_words(plan[0]) if plan else f"{cmd.action} row {cmd.row}"
    front = front_object(state, shelf, cmd.row) if cmd.action == "push" else None
    return (step + (f", its front object {front.id}" if front else "")
            + f": the first of {len(plan)} steps of an optimal plan")


def show_decision(rec: Recording, cmd: ArmCommand, plan: list[str], t: float, why: str = "") -> None:
    """A decision in the log with why it was taken (in words), and its whole plan as a document,
    each step in words beside its PDDL (the log's line is one step)."""
    at(rec, cmd.action_id, t)
    where = f"row {cmd.row}" if cmd.action != "push_sideways" else f"at ({cmd.x:.3f}, {cmd.y:.3f}) by {cmd.dx:+.3f} m"
    rec.log("log", Rerun.TextLog(f"decision {cmd.action_id}: {cmd.action} {where}" + (f": {why}" if why else ""),
                              level="INFO"))
    steps = "\n".join(f"{i}. {step_in_words(step)} (`{step}`)" for i, step in enumerate(plan, start=1)) or (
        "(no plan: " + (why or "a suggested push") + ")")
    rec.log("plan", Rerun.TextDocument(f"**Decision {cmd.action_id}**: {cmd.action} {where}\n\n{steps}",
                                    media_type="text/markdown"))


def report_of(order: EpisodeReset | None) -> EpisodeReport:
    """An episode's report before it runs: at a store visit, with the shelf, the visit and memory."""
    report = EpisodeReport()
    if order is not None and order.store_shelf is not None:
        report.shelf, report.visit, report.memory = order.store_shelf, order.visit, order.memory
    return report


class _Returned(Exception):
    """Services came back while a state was awaited (their names)."""

    def __init__(self, services: list[str]) -> None:
        super().__init__(", ".join(services))
        self.services = services


def _await_state(states: Inbox[ReasonerState], liveness: Liveness, action_id: int, timeout: float,
                 recovery_timeout: float, ask: Callable[[], ReasonerState | None] | None = None) -> ReasonerState:
    """The reasoner's state once it has applied action ``action_id`` and the observation after it.
    _Returned when a service that was away comes back (it may have missed the action's messages);
    EpisodeFailed if one stays away over ``recovery_timeout`` s; TimeoutError after ``timeout`` s
    without the state while every service is up.

    A state not published within :data:`STATE_POLL` s is asked for (``ask``: the reasoner's
    queryable). A publication can miss its subscriber: the episode's subscription is new at each
    store visit, and Zenoh delivers a sample only to the subscriptions the publisher's session
    knows already; a visit's first command (an observe, answered at once) let the reasoner publish
    its state before the declaration reached it, now and then, and the planner waited out the
    step's 30 s. A query's answer comes back on the query's own route."""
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
        received = states.get(timeout=min(left, 1.0 if liveness.away else STATE_POLL))
        if received is None:  # woken by a liveliness change, or time to look again
            if ask is not None and not liveness.away and (asked := ask()) is not None and \
                    asked.applied_action >= action_id and asked.observed_after >= action_id:
                log.warning("the reasoner's state after action %d came by a query: its publication did not "
                            "arrive", action_id)
                return asked
            continue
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
    for service in REQUIRED:
        try:
            s = query_stats(session, keys, service, timeout=1.0)
        except TimeoutError:
            parts.append(f"{service}: no answer")
            continue
        accepted = ", ".join(f"{k.rsplit('/', 2)[-2]}/{k.rsplit('/', 1)[-1]} {n}" for k, n in s.accepted.items())
        rejected = sum(s.rejected.values())
        dropped = sum(s.dropped.values())
        parts.append(f"{service}: accepted {accepted or 'nothing'}; rejected {rejected}"
                     + (f" (the last: {s.last_error})" if rejected and s.last_error else "")
                     + (f"; dropped {dropped} (its inbox was full)" if dropped else ""))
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
        if reply.err is not None and not timed_out(reply):  # silent: the episode's first wait says so
            return reply.err.payload.to_bytes().decode("utf-8", "replace")
        return None
    return None


SETTINGS_TIMEOUT = 10.0  # s a service may take to say its configuration


def _settings(session: zenoh.Session, keys: Keys) -> dict[str, dict[str, object]]:
    """The configuration of every service, as it answers on ``<service>/config``: those of the
    table, and any other whose liveliness token is up (a service added to the stack), asked of
    each at once (a secure router passes a query on a service's own key, not one on a wildcard)."""
    names = set(STACK.where(router=False))
    names |= {str(r.ok.key_expr).rsplit("/", 1)[-1] for r in session.liveliness().get(keys.alive_all, timeout=2.0)
              if r.ok is not None}
    # a query ends when every queryable has answered: the long bound costs only while one is slow (the
    # recorder runs at nice 10: on two busy cores its answer once took over 2 s, and the report lacked it)
    asked = [session.get(keys.config(name), timeout=SETTINGS_TIMEOUT)
             for name in sorted(names - set(STACK.where(router=True)))]
    out: dict[str, dict[str, object]] = {}
    for replies in asked:
        for reply in replies:
            if reply.ok is not None:
                with contextlib.suppress(WireError):
                    config = decode(reply.ok.payload.to_bytes(), ServiceConfig, str(reply.ok.key_expr))
                    out[config.service] = dict(config.settings)
    return out


def _ground_truth(session: zenoh.Session, keys: Keys) -> GroundTruth | None:
    try:
        return query_one(session, keys.ground_truth, GroundTruth, 2.0)
    except WireError:
        return None


