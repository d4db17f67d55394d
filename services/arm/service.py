"""The arm service: executes place and push actions in a world backend (``--world``: the
kinematic world, or PyBullet with a Franka Panda).

Commands come on ``arm/command``; each id is executed at most once per episode (a repeated
command is answered with its stored result; another command under a used id is refused).
A push moves in steps at the effort sample rate and streams the joint efforts to haptics
(``arm/efforts``), waiting for each sample's
verdict (``haptics/verdict``): it stops at once on the first blocked one. After every
action the arm publishes the result (``arm/result``) and a camera image
(``arm/camera``). The ground truth is served on ``arm/ground_truth`` (simulation only).
"""

from __future__ import annotations

import argparse
import logging
import random
import threading
import time
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING, Protocol, TypeVar

if TYPE_CHECKING:  # rerun costs ~0.4 s to import: only a recorded run loads it
    pass

import msgspec

from services.arm.journal import ArmJournal, Executed, HapticsHeard, ScriptedHaptics, ShelfLeft, WorldStart
from services.arm.worlds import ArmBackend, ArmConfig, make_backend
from services.arm.worlds.base import ForeseeablePush
from services.arm.worlds.customers import CustomerModel, visit_customers
from shared import argtypes
from shared.messages import (
    ActionResult,
    ArmCommand,
    ArmResult,
    CustomerAction,
    EpisodeReset,
    HapticVerdict,
    HapticVerdicts,
    JointEfforts,
    JointEffortsBatch,
    PlaceResult,
    PushResult,
    ShelfSpec,
    SidewaysPushResult,
)
from shared.node import Inbox, Node, Publisher, Received, Stats
from shared.recording import Recording, at
from shared.service import serve, service_parser
from shared.wire import decode, encode

log = logging.getLogger("syrepoe.arm")


def run(node: Node, config: ArmConfig, world: ArmBackend | None = None) -> Stats:
    """Serves commands until ``node.stop``; returns the counters. ``node.rec``: where the simulated
    scene goes; ``world``: the backend, if already built from ``config`` (else it is built here;
    none while ``config.shelf`` is None: the first work order names the shelf). With
    ``config.journal``, a log from before (a restart) gives back the world and the results."""
    keys, rec = node.keys, node.rec
    arm: ArmBackend | None = world or (make_backend(config) if config.shelf is not None else None)
    # at most once: this episode's commands by id with their results, and the last one's image
    executed: dict[int, tuple[ArmCommand, ArmResult]] = {}
    last_frame: list[bytes] = []
    current = WorldStart(0, config.seed, config.initial, config.shelf)  # the episode's world, as the journal has it
    journal = None if config.journal is None else ArmJournal(config.journal)
    if journal is not None:
        logged = journal.read()
        if logged is None:
            journal.start(current)
        else:
            current = logged[0]
            arm = rebuild(arm, config, *logged, executed, last_frame)
    # commands and resets, in the order they came
    commands = node.subscribe(keys.command, ArmCommand)
    node.requests(keys.reset("arm"), EpisodeReset, commands)
    verdicts = node.subscribe(keys.verdict, HapticVerdict)
    node.subscribe(keys.verdicts, HapticVerdicts, verdicts)
    def ground_truth(world: ArmBackend) -> bytes:
        return encode(msgspec.structs.replace(world.ground_truth(), customers=current.customers))

    no_world = "the arm has no world yet: it was started without a shelf, and no work order has named one"
    truth: list[bytes | str] = [no_world if arm is None else ground_truth(arm)]
    node.serve(keys.ground_truth, lambda: truth[0])
    efforts, batches, results, camera = (node.publisher(k) for k in (keys.efforts, keys.efforts_batch, keys.result,
                                                                      keys.camera))
    for i in range(8):  # the command's decoder and the result's encoder: Python specializes code that runs often
        decode(encode(ArmCommand(i, "place", 0, 0.1, 0.03)), ArmCommand)
        encode(ArmResult(i, "place", 0, PlaceResult(0.0, 0.1, 0.03), 1.0))
    haptics_away = threading.Event()  # a push waiting for a verdict stops at once when haptics goes

    def on_liveliness(service: str, up: bool) -> None:
        if service == "haptics":
            if up:
                haptics_away.clear()
            else:
                haptics_away.set()
                verdicts.interrupt()

    node.on_liveliness(on_liveliness)
    node.ready()
    last_result: float | None = None

    def handle(received: Received[ArmCommand | EpisodeReset]) -> None:
        nonlocal arm, last_result, current
        cmd = received.message
        if isinstance(cmd, ArmCommand) and cmd.action_id in executed:
            done, answer = executed[cmd.action_id]
            if cmd != done:
                raise ValueError(f"{received.key}: action {cmd.action_id} was already executed as a different "
                                 f"command ({done.action}); an id is executed at most once")
            log.warning("action %d again: answered with its stored result, not executed twice", cmd.action_id)
            if last_frame and max(executed) == cmd.action_id:
                camera.put(last_frame[0])  # the image after it, if it is the last action
            results.put(answer)
            return
        if isinstance(cmd, EpisodeReset):
            if cmd.visit is not None and not executed and (current.episode, current.seed, current.visit,
                                                           current.shelf) == (cmd.episode, cmd.seed, cmd.visit,
                                                                              cmd.shelf):
                # the same visit's order again (its asker restarted before it heard the answer): the
                # customers came once; the world stays as it is
                log.info("episode %d: the work order again, the visit's world kept", cmd.episode)
                return
            left = dict(current.left)
            if arm is not None and current.visit is not None:  # the shelf as the robot leaves it, for its next visit
                assert current.shelf is not None
                left[current.shelf.name] = ShelfLeft(arm.ground_truth().objects, arm.clock)
            start = work_order(config, cmd, left)  # ValueError: refused, the world as it was
            fresh = make_backend(world_config(config, start))
            if arm is not None:
                arm.close()
            arm, current = fresh, start
            if rec is not None:
                rec.at_order(cmd)
            if journal is not None:
                journal.start(current)
            where = "" if start.shelf is None else f" at {start.shelf.name}"
            if cmd.visit is not None:
                log.info("episode %d: visit %d%s (seed %d), %s", cmd.episode, cmd.visit, where, cmd.seed,
                         describe_customers(start.customers) if start.objects is not None else "the first visit")
            else:
                log.info("episode %d: a new world%s (seed %d%s)", cmd.episode, where, cmd.seed,
                         "" if cmd.initial is None else f", {cmd.initial}")
            truth[0] = ground_truth(arm)
            last_result = None  # no decision spans two episodes
            executed.clear()  # the ids start again
            last_frame.clear()
            return
        if arm is None:
            raise ValueError(f"{received.key}: {no_world}")
        shelf = current.shelf or config.world_shelf()
        check_command(cmd, shelf, received.key)  # ValueError: refused and counted, never executed
        decision_ms = None if last_result is None else (received.arrived - last_result) * 1000.0
        if rec is not None:
            at(rec, cmd.action_id, arm.clock)
        haptics = HapticsLink(efforts, batches, verdicts, config.verdict_timeout, node, haptics_away)
        result = carry_out(arm, cmd, haptics, shelf)
        log.info("action %d: %s row %d at (%.4f, %.4f) -> %s", cmd.action_id, cmd.action, cmd.row, cmd.x, cmd.y,
                 "image only" if result is None else ("success" if result.success else "blocked/failed"))
        if rec is not None and result is not None:
            show_result(rec, cmd, result, arm.clock)
        truth[0] = ground_truth(arm)  # one reference swap: the queryable reads it unlocked
        # The image is taken as part of the action (a real camera's capture is no decision
        # time): result and image go out together, and the decision time starts then.
        # The frame goes first: perception's detection is the longer branch of the decision path.
        frame = encode(arm.frame(cmd.action_id))
        answer = ArmResult(cmd.action_id, cmd.action, cmd.row, result, decision_ms)
        if journal is not None:  # before anything goes out: what others saw, a restart knows
            journal.record(cmd, answer, haptics.heard)
        if rec is not None:
            at(rec, cmd.action_id, arm.clock)
            arm.show(rec)
        camera.put(frame)
        # the decision time starts here, before the result goes out: the next command can
        # arrive (in Zenoh's thread) before this thread runs again after the put
        last_result = time.monotonic()
        executed[cmd.action_id] = (cmd, answer)
        last_frame[:] = [frame]
        results.put(answer)

    try:
        with node:
            node.run(commands, handle, verdicts.drain)  # verdicts while no push runs: count the malformed ones
    finally:
        if arm is not None:
            arm.close()
        if journal is not None:
            journal.close()
    return node.stats


def work_order(config: ArmConfig, order: EpisodeReset, left: dict[str, ShelfLeft]) -> WorldStart:
    """The world an episode starts in, for the work order ``order``: a new world (the generator
    with its seed, or its SPEC) at its shelf (or the arm's); at a store visit, the shelf as the
    robot left it (``left``) after the customers of one interval (seeded by the order's seed),
    or the generator's shelf at the first visit. ValueError if it names no shelf and the arm
    has none."""
    shelf = order.shelf or config.shelf
    if shelf is None:
        raise ValueError("the work order names no shelf, and the arm was started without one")
    if order.visit is None:
        return WorldStart(order.episode, order.seed, order.initial, shelf, left=left)
    before = left.get(shelf.name)
    if before is None:  # the robot's first visit to this shelf: the thesis generator's shelf
        return WorldStart(order.episode, order.seed, None, shelf, left=left, visit=order.visit)
    objects, customers = visit_customers(shelf, before.objects, random.Random(order.seed), config.customers)
    return WorldStart(order.episode, order.seed, None, shelf, objects, before.clock + config.customers.interval,
                      left, customers, order.visit)


def world_config(config: ArmConfig, start: WorldStart) -> ArmConfig:
    """``config`` for the world ``start`` describes."""
    return replace(config, shelf=start.shelf or config.shelf, seed=start.seed, initial=start.initial,
                   objects=start.objects, start_time=start.start_time)


def describe_customers(actions: tuple[CustomerAction, ...]) -> str:
    """What the customers did, in a few words."""
    took = sum(a.kind == "take" for a in actions)
    put = [a.row for a in actions if a.kind == "misplace"]
    return f"customers took {took} object(s)" + ("" if not put else f", put one back off centre in row(s) {put}")


def check_command(cmd: ArmCommand, shelf: ShelfSpec, where: str) -> None:
    """ValueError (saying what is wrong) unless the arm can do ``cmd`` on ``shelf``: a row of the
    shelf; a push that starts in its row's lane, inside the shelf, and goes back at most one
    object depth; a sideways push inside the shelf by at most half a row pitch. The message's
    types bound the numbers; this bounds the geometry (a command from anyone with the key, or a
    planner gone wrong, must not drive the arm through the shelf)."""
    d = shelf.object_type.depth
    if cmd.action == "observe":
        return
    if cmd.action in ("place", "push") and not 0 <= cmd.row < shelf.rows:
        raise ValueError(f"{where}: row {cmd.row} is not a row of the shelf (0..{shelf.rows - 1})")
    if cmd.action != "place" and not (0.0 <= cmd.x <= shelf.width and 0.0 <= cmd.y <= shelf.depth):
        raise ValueError(f"{where}: {cmd.action} at ({cmd.x}, {cmd.y}) is outside the shelf "
                         f"(0..{shelf.width} x 0..{shelf.depth} m)")
    if cmd.action == "push":
        if abs(cmd.x - shelf.row_centre(cmd.row)) > shelf.row_pitch / 2:
            raise ValueError(f"{where}: a push of row {cmd.row} at x = {cmd.x} is outside the row's lane "
                             f"({shelf.row_centre(cmd.row):.3f} +- {shelf.row_pitch / 2:.3f} m)")
        if not 0.0 < cmd.distance <= d * 1.001:
            raise ValueError(f"{where}: a push of {cmd.distance} m: a push goes back by more than 0 and at most one "
                             f"object depth ({d} m)")
    if cmd.action == "push_sideways":
        half = shelf.row_pitch / 2  # the most that brings an object of a lane onto its row's centre
        if not (0.0 < abs(cmd.dx) <= half * 1.001 and 0.0 <= cmd.x + cmd.dx <= shelf.width):
            raise ValueError(f"{where}: a sideways push by {cmd.dx} m from x = {cmd.x}: at most half a row pitch "
                             f"({half:.3f} m), and it must end inside the shelf")


def carry_out(arm: ArmBackend, cmd: ArmCommand, haptics: Judge, shelf: ShelfSpec) -> ActionResult | None:
    """The world's part of a command: the action (a push judged by ``haptics``), then the half
    second to the next; its result (None for ``observe``)."""
    result: ActionResult | None = None
    if cmd.action == "push":
        result = push_with_haptics(arm, cmd, haptics)
    elif cmd.action == "place":
        ok = arm.place(cmd.row)
        result = PlaceResult(arm.clock, shelf.row_centre(cmd.row), shelf.object_type.depth / 2, ok)
    elif cmd.action == "push_sideways":
        result = SidewaysPushResult(arm.clock, cmd.x, cmd.y, cmd.dx, arm.push_sideways(cmd.x, cmd.y, cmd.dx))
    arm.pass_time(0.5)
    return result


def rebuild(arm: ArmBackend | None, config: ArmConfig, start: WorldStart, logged: list[Executed],
            executed: dict[int, tuple[ArmCommand, ArmResult]], last_frame: list[bytes]) -> ArmBackend | None:
    """The world of a journal (a restart): its episode's world, with the logged commands carried
    out again as they were (the same verdicts); ``executed`` and ``last_frame`` filled as they
    were. ``arm``: the world built from ``config``, used if the journal's starts the same. None if
    the journal's world has no shelf (the arm was started without one and had no work order)."""
    wanted = world_config(config, start)
    if wanted != config or arm is None:
        if arm is not None:
            arm.close()
        arm = None if wanted.shelf is None else make_backend(wanted)
    if arm is None:
        return None
    shelf = wanted.world_shelf()
    began = time.monotonic()
    for entry in logged:
        scripted = ScriptedHaptics(HapticsHeard(list(entry.heard), entry.silent))
        carry_out(arm, entry.command, scripted, shelf)
        frame = arm.frame(entry.command.action_id)  # the camera's noise is part of the world's course
        executed[entry.command.action_id] = (entry.command, entry.result)
        last_frame[:] = [encode(frame)]
    log.info("rebuilt the world of episode %d from %s: %d commands in %.2f s", start.episode, config.journal,
             len(logged), time.monotonic() - began)
    return arm


def show_result(rec: Recording, cmd: ArmCommand, result: ActionResult, t: float) -> None:
    """The result in the log when it happened: a warning when a push was blocked or an action failed."""
    import rerun as rr

    at(rec, cmd.action_id, t)
    if isinstance(result, PushResult) and not result.success:
        got = "" if result.travel is None else f" after {result.travel * 1000:.0f} mm"
        text, level = f"result {cmd.action_id}: push row {cmd.row} BLOCKED{got} (haptics)", rr.TextLogLevel.WARN
    elif not result.success:
        text, level = f"result {cmd.action_id}: {cmd.action} row {cmd.row} FAILED", rr.TextLogLevel.WARN
    else:
        text, level = f"result {cmd.action_id}: {cmd.action} row {cmd.row} done", rr.TextLogLevel.INFO
    rec.log("log", rr.TextLog(text, level=level))


class Judge(Protocol):
    """Haptics as a push sees it: the live service (:class:`HapticsLink`) or a journal's record of
    it (:class:`~services.arm.journal.ScriptedHaptics`)."""

    heard: HapticsHeard

    def judge(self, action_id: int, seq: int, samples: list[tuple[float, tuple[float, ...]]],
              batched: bool) -> tuple[int, bool]:
        """The verdicts on ``samples`` (from sample ``seq`` on; ``batched``: as one batch, else one
        sample): how many were judged (up to and including the first blocked one) and whether one
        was blocked; TimeoutError if haptics is silent."""


def push_with_haptics(arm: ArmBackend, cmd: ArmCommand, haptics: Judge) -> PushResult | None:
    """A push in lock-step with haptics: every effort sample is judged before the push goes on;
    the push stops at the first blocked one. A push the world can foresee goes to haptics in batches
    (the kinematic world's as one, PyBullet's a stretch at a time), each carried out up to its
    first blocked sample: the same push, in a round trip per batch instead of per sample.

    If haptics falls silent the push is stopped where it is, and the result says the truth: the
    pusher went this far (every sample of it judged free), so it is a push of that distance; no
    result (None) if it did not move."""
    motion = arm.start_push(cmd)
    seq, blocked = 0, False
    try:
        if isinstance(motion, ForeseeablePush):
            while not blocked and (samples := motion.preview()):
                judged, blocked = haptics.judge(cmd.action_id, seq, samples, batched=True)
                motion.advance(judged)
                seq += judged
        else:
            while not blocked and (sample := motion.step()) is not None:
                _, blocked = haptics.judge(cmd.action_id, seq, [sample], batched=False)
                seq += 1
    except TimeoutError as e:
        haptics.heard.silent = True
        stopped = motion.finish(True)  # stop the hand where it is, and take it out of the shelf
        travel = stopped.travel or 0.0
        log.error("action %d: %s; the push was stopped after %.1f mm", cmd.action_id, e, travel * 1000)
        return None if travel <= 0 else msgspec.structs.replace(stopped, distance=travel, success=True, travel=None)
    return motion.finish(blocked)


class HapticsLink:
    """The haptics service, over Zenoh: effort samples out, verdicts in (see :class:`Judge`)."""

    def __init__(self, efforts: Publisher, batches: Publisher, verdicts: Inbox[HapticVerdict | HapticVerdicts],
                 timeout: float, node: Node, away: threading.Event | None = None) -> None:
        self._efforts, self._batches, self._verdicts = efforts, batches, verdicts
        self.away = away  # set while haptics' liveliness token is gone
        self._timeout, self._node = timeout, node
        self.heard = HapticsHeard()
        self._drained = False

    def judge(self, action_id: int, seq: int, samples: list[tuple[float, tuple[float, ...]]],
              batched: bool) -> tuple[int, bool]:
        if not self._drained:
            self._verdicts.drain()  # left over from an earlier action (or malformed): not for this push
            self._drained = True
        keys = self._node.keys
        if batched:
            self._batches.put(JointEffortsBatch(action_id, seq, tuple(t for t, _ in samples),
                                                tuple(e for _, e in samples)))
            judged = _await_verdict(self._verdicts, action_id, seq, self._timeout, HapticVerdicts, self.away)
            self._node.accept(keys.verdicts)
            answer = (len(judged.verdicts), judged.blocked)
        else:
            t, joint_efforts = samples[0]
            self._efforts.put(JointEfforts(action_id, seq, t, joint_efforts))
            verdict = _await_verdict(self._verdicts, action_id, seq, self._timeout, HapticVerdict, self.away)
            self._node.accept(keys.verdict)
            answer = (1, verdict.blocked)
        self.heard.heard.append(answer)
        return answer


V = TypeVar("V", HapticVerdict, HapticVerdicts)


def _await_verdict(verdicts: Inbox[HapticVerdict | HapticVerdicts], action_id: int, seq: int, timeout: float,
                   kind: type[V], haptics_away: threading.Event | None = None) -> V:
    """The verdict (or the batch of verdicts) for sample ``seq`` of action ``action_id``; others are
    left over from an earlier push and dropped. TimeoutError after ``timeout`` s, or at once when
    ``haptics_away`` is set (its liveliness token went: no verdict can come)."""
    deadline = time.monotonic() + timeout
    while True:
        left = deadline - time.monotonic()
        if haptics_away is not None and haptics_away.is_set():
            raise TimeoutError(f"haptics went away before its verdict on sample {seq} of action {action_id}")
        if left <= 0:
            raise TimeoutError(f"haptics gave no verdict for sample {seq} of action {action_id} within {timeout:g} s")
        received = verdicts.get(timeout=left)
        if received is None:
            continue
        m = received.message
        if isinstance(m, kind) and m.action_id == action_id and (
                m.seq if isinstance(m, HapticVerdict) else m.first_seq) == seq:
            return m


def parser() -> argparse.ArgumentParser:
    """The options of ``syrepoe-arm``."""
    ap = service_parser("arm", __doc__)
    ap.add_argument("--world", choices=["kinematic", "pybullet"], default="kinematic", help="the world backend")
    ap.add_argument("--initial", help="initial configuration SPEC (default: the thesis generator)")
    ap.add_argument("--seed", type=argtypes.seed, default=0,
                    help="the seed of the world (the generator, the camera's and the efforts' noise)")
    ap.add_argument("--customer-takes", type=float, default=CustomerModel.takes, metavar="FRACTION",
                    help="between two store visits, customers take at least one object and at most this share "
                         f"of the shelf's capacity (default {CustomerModel.takes})")
    ap.add_argument("--customer-misplace", type=float, default=CustomerModel.misplace, metavar="P",
                    help="the chance that a customer who took one puts one back off a row's centre "
                         f"(default {CustomerModel.misplace})")
    ap.add_argument("--customer-interval", type=argtypes.seconds, default=CustomerModel.interval,
                    help=f"simulated seconds between two visits to a shelf (default {CustomerModel.interval:g})")
    ap.add_argument("--journal", type=Path, metavar="FILE",
                    help="log what the arm executes to FILE and, at start, rebuild the world and the results from "
                         "it (a restart repeats nothing and loses nothing); default: no log")
    return ap


def main(argv: list[str] | None = None) -> int:
    """``syrepoe-arm``: the arm with its world, as a process."""
    ap = parser()

    built: list[ArmBackend | None] = []

    def configure(args: argparse.Namespace, shelf: ShelfSpec | None) -> ArmConfig:
        if args.journal is not None and not args.journal.parent.is_dir():
            raise ValueError(f"--journal {args.journal}: the folder {args.journal.parent} does not exist")
        if shelf is None and args.initial is not None:
            raise ValueError("--initial needs a shelf (--rows and --depth): without one the arm waits for a work order")
        customers = CustomerModel(args.customer_takes, args.customer_misplace, interval=args.customer_interval)
        config = ArmConfig(shelf, args.initial, args.seed, world=args.world, journal=args.journal,
                           customers=customers)
        # the world is built once, before connecting: a SPEC that does not fit or a shelf out of
        # the robot's reach is a usage error (ValueError)
        built.append(None if shelf is None else make_backend(config))
        return config

    return serve("arm", ap, argv, configure, lambda node, config: run(node, config, built[0]))


if __name__ == "__main__":
    raise SystemExit(main())
