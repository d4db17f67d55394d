"""The arm service: executes place and push actions in a world backend (``--world``: the
kinematic world, or PyBullet with a Franka Panda).

Commands come on ``arm/command``. A push moves in steps at the effort sample rate and
streams the joint efforts to haptics (``arm/efforts``), waiting for each sample's
verdict (``haptics/verdict``): it stops at once on the first blocked one. After every
action the arm publishes the result (``arm/result``) and a camera image
(``arm/camera``). The ground truth is served on ``arm/ground_truth`` (simulation only).
"""

from __future__ import annotations

import argparse
import logging
import queue
import threading
import time
from dataclasses import replace

import rerun as rr
import zenoh

from services.arm.worlds import ArmBackend, ArmConfig, check_world, make_backend
from shared.bus import Stats, answer, publisher
from shared.keys import Keys
from shared.messages import (
    ActionResult,
    ArmCommand,
    ArmResult,
    EpisodeReset,
    HapticVerdict,
    JointEfforts,
    PlaceResult,
    PushResult,
    ShelfSpec,
    SidewaysPushResult,
)
from shared.service import ServiceContext, serve, service_parser
from shared.wire import WireError, decode, encode

log = logging.getLogger("syrepoe.arm")


def run(session: zenoh.Session, keys: Keys, config: ArmConfig, stop: threading.Event,
        rec: rr.RecordingStream | None = None) -> Stats:
    """Serves commands until ``stop``; returns the counters. ``rec``: where the simulated scene goes."""
    stats = Stats("arm")
    arm = make_backend(config)
    # commands and resets, in the order they came: (payload, arrival time, the reset query or None)
    commands: queue.Queue[tuple[bytes, float, zenoh.Query | None]] = queue.Queue()
    verdicts: queue.Queue[bytes] = queue.Queue()
    subs = [session.declare_subscriber(keys.command,
                                       lambda s: commands.put((s.payload.to_bytes(), time.monotonic(), None))),
            session.declare_subscriber(keys.verdict, lambda s: verdicts.put(s.payload.to_bytes()))]
    reset_q = session.declare_queryable(keys.reset("arm"), lambda q: commands.put(
        (b"" if q.payload is None else q.payload.to_bytes(), time.monotonic(), q)))
    truth = [encode(arm.ground_truth())]
    gt = session.declare_queryable(keys.ground_truth, lambda q: q.reply(keys.ground_truth, truth[0]))
    pubs = {k: publisher(session, k) for k in (keys.efforts, keys.result, keys.camera)}
    stats_q = stats.serve(session, keys)
    token = session.liveliness().declare_token(keys.alive("arm"))
    last_result: float | None = None
    d = config.shelf.object_type.depth
    try:
        while not stop.is_set():
            try:
                payload, arrived, reset_query = commands.get(timeout=0.1)
            except queue.Empty:
                _drain(verdicts, stats, keys)  # verdicts while no push runs: count the malformed ones
                continue
            if reset_query is not None:
                try:
                    reset = decode(payload, EpisodeReset, keys.reset("arm"))
                    fresh = make_backend(replace(config, seed=reset.seed, initial=reset.initial))
                except (WireError, ValueError) as e:
                    stats.reject(keys.reset("arm"), str(e))
                    answer(reset_query, str(e))
                    continue
                arm.close()
                arm = fresh
                stats.accept(keys.reset("arm"))
                log.info("episode %d: a new world (seed %d%s)", reset.episode, reset.seed,
                         "" if reset.initial is None else f", {reset.initial}")
                truth[0] = encode(arm.ground_truth())
                last_result = None  # no decision spans two episodes
                answer(reset_query, payload)
                continue
            try:
                cmd = decode(payload, ArmCommand, keys.command)
                if cmd.action in ("place", "push") and not 0 <= cmd.row < config.shelf.rows:
                    raise WireError(f"{keys.command}: row {cmd.row} is not a row of the shelf "
                                    f"(0..{config.shelf.rows - 1})")
            except WireError as e:
                stats.reject(keys.command, str(e))
                continue
            stats.accept(keys.command)
            decision_ms = None if last_result is None else (arrived - last_result) * 1000.0
            result: ActionResult | None
            if rec is not None:
                rec.set_time("action", sequence=cmd.action_id)
            if cmd.action == "push":
                try:
                    result = _push(arm, cmd, pubs[keys.efforts], verdicts, config.verdict_timeout, stats, keys)
                except TimeoutError as e:
                    # the push was stopped; without haptics its result is unknown, so none is
                    # reported (the planner sees haptics gone, or times out on this action)
                    log.error("action %d: %s; the push was stopped", cmd.action_id, e)
                    continue
            elif cmd.action == "place":
                ok = arm.place(cmd.row)
                result = PlaceResult(arm.clock, config.shelf.row_centre(cmd.row), d / 2, ok)
            elif cmd.action == "push_sideways":
                result = SidewaysPushResult(arm.clock, cmd.x, cmd.y, cmd.dx, arm.push_sideways(cmd.x, cmd.y, cmd.dx))
            else:
                result = None
            arm.pass_time(0.5)
            log.info("action %d: %s row %d at (%.4f, %.4f) -> %s", cmd.action_id, cmd.action, cmd.row, cmd.x, cmd.y,
                     "image only" if result is None else ("success" if result.success else "blocked/failed"))
            truth[0] = encode(arm.ground_truth())  # one reference swap: the queryable reads it unlocked
            # The image is taken as part of the action (a real camera's capture is no decision
            # time): result and image go out together, and the decision time starts then.
            # The frame goes first: perception's detection is the longer branch of the decision path.
            frame = encode(arm.frame(cmd.action_id))
            if rec is not None:
                arm.show(rec)
            pubs[keys.camera].put(frame)
            # the decision time starts here, before the result goes out: the next command can
            # arrive (in Zenoh's thread) before this thread runs again after the put
            last_result = time.monotonic()
            pubs[keys.result].put(encode(ArmResult(cmd.action_id, cmd.action, cmd.row, result, decision_ms)))
    finally:
        token.undeclare()
        stats_q.undeclare()
        reset_q.undeclare()
        gt.undeclare()
        for s in subs:
            s.undeclare()
        for p in pubs.values():
            p.undeclare()
        arm.close()
    return stats


def _push(arm: ArmBackend, cmd: ArmCommand, efforts: zenoh.Publisher, verdicts: queue.Queue[bytes], timeout: float,
          stats: Stats, keys: Keys) -> PushResult:
    """A push in lock-step with haptics: every effort sample waits for its verdict; the
    push stops at the first blocked one."""
    motion = arm.start_push(cmd)
    seq, blocked = 0, False
    _drain(verdicts, stats, keys)  # left over from an earlier action (or malformed): not for this push
    while (sample := motion.step()) is not None:
        t, joint_efforts = sample
        efforts.put(encode(JointEfforts(cmd.action_id, seq, t, joint_efforts)))
        try:
            verdict = _await_verdict(verdicts, cmd.action_id, seq, timeout, stats, keys)
        except TimeoutError:
            motion.finish(True)  # stop the hand where it is, and take it out of the shelf
            raise
        seq += 1
        if verdict.blocked:
            blocked = True
            break
    return motion.finish(blocked)


def _drain(verdicts: queue.Queue[bytes], stats: Stats, keys: Keys) -> None:
    """Empties the verdict queue; the malformed ones are counted as rejected."""
    while not verdicts.empty():
        try:
            decode(verdicts.get_nowait(), HapticVerdict, keys.verdict)
        except WireError as e:
            stats.reject(keys.verdict, str(e))


def _await_verdict(verdicts: queue.Queue[bytes], action_id: int, seq: int, timeout: float, stats: Stats,
                   keys: Keys) -> HapticVerdict:
    deadline = time.monotonic() + timeout
    while True:
        left = deadline - time.monotonic()
        if left <= 0:
            raise TimeoutError(f"haptics gave no verdict for sample {seq} of action {action_id} within {timeout:g} s")
        try:
            payload = verdicts.get(timeout=left)
        except queue.Empty:
            continue
        try:
            v = decode(payload, HapticVerdict, keys.verdict)
        except WireError as e:
            stats.reject(keys.verdict, str(e))
            continue
        if v.action_id == action_id and v.seq == seq:
            stats.accept(keys.verdict)
            return v


def main(argv: list[str] | None = None) -> int:
    """``syrepoe-arm``: the arm with its world, as a process."""
    ap = service_parser("arm", __doc__)
    ap.add_argument("--world", choices=["kinematic", "pybullet"], default="kinematic",
                    help="the world backend (default kinematic)")
    ap.add_argument("--initial", help="initial configuration SPEC (default: the thesis generator)")
    ap.add_argument("--seed", type=int, default=0)

    def configure(args: argparse.Namespace, shelf: ShelfSpec | None) -> ArmConfig:
        assert shelf is not None  # the parser has the shelf options
        check_world(shelf, args.initial, args.world)  # a usage error, before connecting
        return ArmConfig(shelf, args.initial, args.seed, world=args.world)

    def body(ctx: ServiceContext, config: ArmConfig) -> int:
        run(ctx.session, ctx.keys, config, ctx.stop, ctx.rec)
        return 0

    return serve("arm", ap, argv, configure, body)


if __name__ == "__main__":
    raise SystemExit(main())
