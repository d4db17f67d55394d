"""The arm service: executes place and push actions in a world backend (here: the kinematic world).

Commands come on ``arm/command``. A push moves in steps at the effort sample rate and
streams the joint efforts to haptics (``arm/efforts``), waiting for each sample's
verdict (``haptics/verdict``): it stops at once on the first blocked one. After every
action the arm publishes the result (``arm/result``) and a camera image
(``arm/camera``). The ground truth is served on ``arm/ground_truth`` (simulation only).
"""

from __future__ import annotations

import argparse
import logging
import math
import queue
import random
import threading
import time
from dataclasses import dataclass, replace

import zenoh

from services.arm.camera import CameraRenderer, PinholeCamera
from services.arm.kinematic import KinematicWorld, from_spec, generate
from shared.bus import Stats, answer, publisher
from shared.keys import Keys
from shared.messages import (
    ActionResult,
    ArmCommand,
    ArmResult,
    CameraFrame,
    EpisodeReset,
    GroundTruth,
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
BASE_EFFORTS = (4.0, -12.0, 2.0, 9.0, 0.5, 1.5, 0.2)  # a Panda-like posture's gravity load, Nm


@dataclass(frozen=True)
class ArmConfig:
    """How the arm and its kinematic world behave."""

    shelf: ShelfSpec
    initial: str | None = None      # a SPEC; None: the thesis generator
    seed: int = 0
    sample_rate_hz: float = 240.0
    push_speed: float = 0.04        # m/s (FIELD-NOTES: the Panda pushed at 4 cm/s)
    press_rate: float = 250.0       # Nm/s: how fast the load grows against a block
    press_limit: float = 15.0       # Nm above the free load: the force limit
    effort_noise: float = 0.05      # Nm
    verdict_timeout: float = 5.0    # s: haptics must answer every sample


class KinematicArm:
    """The kinematic world, its camera, and the effort model of a push."""

    def __init__(self, config: ArmConfig) -> None:
        self.config = config
        self.rng = random.Random(config.seed)
        self.world: KinematicWorld = (from_spec(config.shelf, config.initial) if config.initial is not None
                                      else generate(config.shelf, self.rng))
        self.camera = CameraRenderer(PinholeCamera.facing(config.shelf))
        self.clock = 0.0  # simulated seconds

    def efforts(self, pressing_for: float, moving: int) -> tuple[float, ...]:
        """Joint efforts: the posture's load, a little more per object moved, the press against a block."""
        c = self.config
        extra = 0.05 * moving + min(c.press_limit, c.press_rate * max(0.0, pressing_for))
        norm = math.sqrt(sum(b * b for b in BASE_EFFORTS))
        return tuple(b + extra * b / norm + self.rng.gauss(0.0, c.effort_noise) for b in BASE_EFFORTS)

    def frame(self, action_id: int) -> CameraFrame:
        img = self.camera.render(self.world, self.rng)
        k = self.camera.camera.matrix
        return CameraFrame(action_id, self.clock, img.shape[1], img.shape[0], float(k[0, 0]), float(k[1, 1]),
                           float(k[0, 2]), float(k[1, 2]), img.tobytes())

    def ground_truth(self) -> GroundTruth:
        return GroundTruth(tuple(self.world.objects), tuple(self.world.row_counts()), self.world.is_full())


def run(session: zenoh.Session, keys: Keys, config: ArmConfig, stop: threading.Event) -> Stats:
    """Serves commands until ``stop``; returns the counters."""
    stats = Stats("arm")
    arm = KinematicArm(config)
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
                    arm = KinematicArm(replace(config, seed=reset.seed, initial=reset.initial))
                except (WireError, ValueError) as e:
                    stats.reject(keys.reset("arm"), str(e))
                    answer(reset_query, str(e))
                    continue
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
            if cmd.action == "push":
                result = _push(arm, cmd, pubs[keys.efforts], verdicts, stats, keys)
            elif cmd.action == "place":
                arm.clock += 3.0
                ok = arm.world.place(cmd.row)
                result = PlaceResult(arm.clock, config.shelf.row_centre(cmd.row), d / 2, ok)
            elif cmd.action == "push_sideways":
                arm.clock += 3.0
                result = SidewaysPushResult(arm.clock, cmd.x, cmd.y, cmd.dx, arm.world.push_sideways(cmd.x, cmd.y,
                                                                                                      cmd.dx))
            else:
                result = None
            arm.clock += 0.5
            log.info("action %d: %s row %d -> %s", cmd.action_id, cmd.action, cmd.row,
                     "image only" if result is None else ("success" if result.success else "blocked/failed"))
            truth[0] = encode(arm.ground_truth())  # one reference swap: the queryable reads it unlocked
            # The image is taken as part of the action (a real camera's capture is no decision
            # time): result and image go out together, and the decision time starts then.
            # The frame goes first: perception's detection is the longer branch of the decision path.
            frame = encode(arm.frame(cmd.action_id))
            pubs[keys.camera].put(frame)
            pubs[keys.result].put(encode(ArmResult(cmd.action_id, cmd.action, cmd.row, result, decision_ms)))
            last_result = time.monotonic()
    finally:
        token.undeclare()
        stats_q.undeclare()
        reset_q.undeclare()
        gt.undeclare()
        for s in subs:
            s.undeclare()
        for p in pubs.values():
            p.undeclare()
    return stats


def _push(arm: KinematicArm, cmd: ArmCommand, efforts: zenoh.Publisher, verdicts: queue.Queue[bytes], stats: Stats,
          keys: Keys) -> PushResult:
    """A push in lock-step with haptics; stops at the first blocked verdict."""
    c = arm.config
    first = arm.world.front_object(cmd.row)
    limit = arm.world.free_travel(first, {}) if first is not None else math.inf
    step = c.push_speed / c.sample_rate_hz
    n = max(1, math.ceil(cmd.distance / step))
    travel, blocked = 0.0, False
    _drain(verdicts, stats, keys)  # left over from an earlier action (or malformed): not for this push
    for k in range(n):
        travel = min((k + 1) * step, cmd.distance)
        pressing = (travel - limit) / c.push_speed if travel > limit else -1.0
        sample = JointEfforts(cmd.action_id, k, arm.clock + (k + 1) / c.sample_rate_hz, arm.efforts(pressing, 1))
        efforts.put(encode(sample))
        verdict = _await_verdict(verdicts, cmd.action_id, k, c.verdict_timeout, stats, keys)
        if verdict.blocked:
            blocked = True
            break
    arm.clock += (k + 1) / c.sample_rate_hz
    if first is not None:
        arm.world.push(cmd.row, travel)  # the chain moves as far as it can, at most this far
    # A blocked push reports how far the pusher got (its own odometry, the filter's lag included).
    return PushResult(arm.clock, cmd.x, cmd.y, cmd.distance, success=not blocked, travel=travel if blocked else None)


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
    """``syrepoe-arm``: the arm with the kinematic world, as a process."""
    ap = service_parser("arm", __doc__)
    ap.add_argument("--initial", help="initial configuration SPEC (default: the thesis generator)")
    ap.add_argument("--seed", type=int, default=0)

    def configure(args: argparse.Namespace, shelf: ShelfSpec | None) -> ArmConfig:
        assert shelf is not None  # the parser has the shelf options
        config = ArmConfig(shelf, args.initial, args.seed)
        KinematicArm(config)  # checks the SPEC before connecting
        return config

    def body(ctx: ServiceContext, config: ArmConfig) -> int:
        run(ctx.session, ctx.keys, config, ctx.stop)
        return 0

    return serve("arm", ap, argv, configure, body)

if __name__ == "__main__":
    raise SystemExit(main())
