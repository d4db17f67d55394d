"""The arm service's ``run`` in this process (no router), in the kinematic world: the effort
model of a push, a push in lock-step with the test standing in for haptics, a place with its
image and result, and commands it must refuse."""

from __future__ import annotations

import math
import queue
import time

import numpy as np
import pytest

import syrepoe.services.arm.service as arm_service
from syrepoe.services.arm.service import check_command, describe_customers, run
from syrepoe.services.arm.worlds import ArmConfig, PushMotion
from syrepoe.services.arm.worlds.kinematic import BASE_EFFORTS, KinematicArm, KinematicPush
from syrepoe.shared.messages import (
    ArmCommand,
    ArmResult,
    CameraFrame,
    CustomerAction,
    GroundTruth,
    HapticVerdict,
    HapticVerdicts,
    JointEfforts,
    JointEffortsBatch,
    PlaceResult,
    PushResult,
    Verdict,
)
from syrepoe.shared.shelves import knowledge_base_shelf
from syrepoe.shared.wire import decode
from tests.nodes import Harness, in_process

REAL = knowledge_base_shelf("real_shelf")
D = REAL.object_type.depth


def _norm(efforts: tuple[float, ...]) -> float:
    return math.sqrt(sum(e * e for e in efforts))


def _load(arm: KinematicArm, pressing_for: float, moving: int) -> tuple[float, ...]:
    """The effort model at one moment (it has no noise of its own)."""
    return tuple(float(v) for v in arm.load(np.array([pressing_for]), moving)[0])


def test_the_effort_model_rises_against_a_block_up_to_the_force_limit() -> None:
    arm = KinematicArm(ArmConfig(REAL, "x..,...", 0, effort_noise=0.0))
    free = _norm(_load(arm, -1.0, 1))
    assert free == _norm(_load(arm, 0.0, 1)) and free > _norm(BASE_EFFORTS)  # moving an object costs a little
    pressing = [_norm(_load(arm, t, 1)) - free for t in (0.01, 0.02, 0.04)]
    assert pressing[0] > 0 and math.isclose(pressing[1], 2 * pressing[0]) and math.isclose(pressing[2],
                                                                                            4 * pressing[0])
    assert math.isclose(_norm(_load(arm, 10.0, 1)) - free, arm.config.press_limit)


def _answer_as_haptics(h: Harness, block_at: dict[int, int]) -> queue.Queue[JointEfforts]:
    """Stands in for haptics: a verdict for every effort sample, blocked from sample
    ``block_at[action]`` on; a batch gets the verdicts up to and including the first blocked
    one. What it was sent, sample by sample."""
    seen: queue.Queue[JointEfforts] = queue.Queue()

    def is_blocked(action_id: int, seq: int) -> bool:
        return action_id in block_at and seq >= block_at[action_id]

    def on_sample(sample: JointEfforts) -> None:
        seen.put(sample)
        h.put(h.keys.verdict, HapticVerdict(sample.action_id, sample.seq, 1.0, 1.0, 2.0,
                                            is_blocked(sample.action_id, sample.seq)))

    def on_batch(batch: JointEffortsBatch) -> None:
        verdicts = []
        for i, (t, e) in enumerate(zip(batch.times, batch.efforts, strict=True)):
            seen.put(JointEfforts(batch.action_id, batch.first_seq + i, t, e))
            verdicts.append(Verdict(1.0, 1.0, 2.0, is_blocked(batch.action_id, batch.first_seq + i)))
            if verdicts[-1].blocked:
                break
        h.put(h.keys.verdicts, HapticVerdicts(batch.action_id, batch.first_seq, tuple(verdicts)))

    h.session.declare_subscriber(h.keys.efforts, lambda s: on_sample(decode(s.payload.to_bytes(), JointEfforts)))
    h.session.declare_subscriber(h.keys.efforts_batch,
                                 lambda s: on_batch(decode(s.payload.to_bytes(), JointEffortsBatch)))
    return seen


def _samples(q: queue.Queue[JointEfforts]) -> list[JointEfforts]:
    out = []
    while not q.empty():
        out.append(q.get_nowait())
    return out


class _StepByStep:
    """A push that only steps (as a PyBullet push): the arm runs it in lock-step with haptics."""

    def __init__(self, motion: PushMotion) -> None:
        self.motion = motion

    def step(self) -> tuple[float, tuple[float, ...]] | None:
        return self.motion.step()

    def finish(self, blocked: bool) -> PushResult:
        return self.motion.finish(blocked)


@pytest.mark.parametrize("foreseeable", [True, False], ids=["batch", "lock-step"])
def test_a_push_stops_at_the_first_blocked_verdict(foreseeable: bool, monkeypatch: pytest.MonkeyPatch) -> None:
    if not foreseeable:  # the kinematic world, its pushes hidden behind a step-only motion
        def make(config: ArmConfig) -> KinematicArm:
            arm = KinematicArm(config)
            start = arm.start_push
            monkeypatch.setattr(arm, "start_push", lambda cmd: _StepByStep(start(cmd)))
            return arm

        monkeypatch.setattr(arm_service, "make_backend", make)
    with in_process("arm", run, ArmConfig(REAL, "x..,x..", 1)) as h:
        results = h.collect(h.keys.result, ArmResult)
        frames = h.collect(h.keys.camera, CameraFrame)
        samples = _answer_as_haptics(h, block_at={1: 40})
        sent_first = time.monotonic()
        h.put(h.keys.command, ArmCommand(1, "push", 0, REAL.row_centre(0), D / 2, D))
        blocked = results.get(timeout=20)
        pushed = _samples(samples)
        h.put(h.keys.command, ArmCommand(2, "push", 1, REAL.row_centre(1), D / 2, D / 2))
        free = results.get(timeout=20)
        got_free = time.monotonic()
        frame = frames.get(timeout=5)
        reply = h.ask(h.keys.ground_truth)
    assert blocked.blocked and isinstance(blocked.result, PushResult) and not blocked.result.success
    # haptics judged samples 0..40 and no more; in lock-step the arm sent none after the blocked one
    assert [s.seq for s in pushed] == list(range(41)) and {s.action_id for s in pushed} == {1}
    step = 0.04 / 240.0
    assert math.isclose(blocked.result.travel or 0.0, 41 * step)
    # the decision: from the arm's result of push 1 to push 2 reaching it, inside the span from the
    # test's sending push 1 to its receiving push 2's result (one clock: CLOCK_MONOTONIC)
    assert not free.blocked and free.decision_ms is not None
    assert 0 < free.decision_ms <= 1000.0 * (got_free - sent_first)
    assert frame.action_id == 1 and len(frame.pixels) == frame.width * frame.height
    assert reply.ok is not None
    truth = decode(reply.ok.payload.to_bytes(), GroundTruth)
    ys = sorted(y for x, y in truth.objects if abs(x - REAL.row_centre(0)) < 0.01)
    assert math.isclose(ys[0], D / 2 + 41 * step, abs_tol=1e-9)  # row 0 moved as far as the hand got


def test_a_batch_is_the_same_push_as_lock_step() -> None:
    # the same samples, whether the push is foreseen or stepped (the generator is put back)
    a, b = KinematicArm(ArmConfig(REAL, "x..,...", 3)), KinematicArm(ArmConfig(REAL, "x..,...", 3))
    cmd = ArmCommand(1, "push", 0, REAL.row_centre(0), D / 2, D)
    stepped = a.start_push(cmd)
    by_step = [stepped.step() for _ in range(50)]
    foreseen = b.start_push(cmd)
    assert isinstance(foreseen, KinematicPush)
    preview = foreseen.preview()
    foreseen.advance(50)
    assert preview[:50] == by_step and a.rng.getstate() == b.rng.getstate()
    assert stepped.finish(True) == foreseen.finish(True)


def test_a_place_sends_its_image_and_its_result() -> None:
    # (the arm puts the image first, but Zenoh keeps the order of one key only: not checked here)
    with in_process("arm", run, ArmConfig(REAL, "...,x..", 1)) as h:
        frames = h.collect(h.keys.camera, CameraFrame)
        results = h.collect(h.keys.result, ArmResult)
        h.put(h.keys.command, ArmCommand(1, "place", 0, REAL.row_centre(0), D / 2))
        r = results.get(timeout=20)
        frame = frames.get(timeout=20)
        reply = h.ask(h.keys.ground_truth)
    assert isinstance(r.result, PlaceResult) and r.result.success and r.decision_ms is None  # the first action
    assert frame.action_id == 1 and frame.t >= r.result.t  # the image shows the shelf after the place
    assert reply.ok is not None and decode(reply.ok.payload.to_bytes(), GroundTruth).row_counts == (1, 1)


def test_a_command_is_executed_at_most_once() -> None:
    # a command sent again (say, by a planner that never saw the result) gets the stored result;
    # another command under a used id too (the result says what the id did); the world changed once
    with in_process("arm", run, ArmConfig(REAL, "...,x..", 1)) as h:
        results = h.collect(h.keys.result, ArmResult)
        place = ArmCommand(1, "place", 0, REAL.row_centre(0), D / 2)
        h.put(h.keys.command, place)
        first = results.get(timeout=20)
        h.put(h.keys.command, place)
        again = results.get(timeout=20)
        h.put(h.keys.command, ArmCommand(1, "place", 1, REAL.row_centre(1), D / 2))  # id 1 is taken
        other = results.get(timeout=20)
        h.put(h.keys.command, ArmCommand(2, "observe"))
        after = results.get(timeout=20)
        s = h.stats(h.keys.command, 4)
        reply = h.ask(h.keys.ground_truth)
    assert again == first == other and other.row == 0 and after.action_id == 2
    assert s.accepted[h.keys.command] == 4
    assert reply.ok is not None and decode(reply.ok.payload.to_bytes(), GroundTruth).row_counts == (1, 1)


def test_commands_it_cannot_carry_out_are_refused_and_counted() -> None:
    with in_process("arm", run, ArmConfig(REAL, "x..,...", 1)) as h:
        results = h.collect(h.keys.result, ArmResult)
        h.put(h.keys.command, ArmCommand(1, "place", 5))  # no such row
        h.put(h.keys.command, b"\x93\x01\x02\x03")       # not a map
        h.put(h.keys.command, ArmCommand(2, "observe"))
        r = results.get(timeout=20)  # in order: the two before it were handled first
        s = h.stats(h.keys.command, 3)
        refused = h.ask(h.keys.reset("arm"), ArmCommand(3, "observe"))
    assert r.action_id == 2 and results.empty()
    assert s.rejected[h.keys.command] == 2 and s.accepted[h.keys.command] == 1
    assert refused.err is not None and s.last_error.startswith(h.keys.command)


def test_what_the_customers_did_in_words() -> None:
    took, put = CustomerAction("take", 0, 0.075, 0.035), CustomerAction("misplace", 1, 0.2, 0.035)
    assert describe_customers((took, took, put)) == "customers took 2 object(s), put one back off centre in row(s) [1]"
    assert describe_customers((took,)) == "customers took 1 object(s)"


def test_a_push_anywhere_in_its_row_s_lane_is_one_the_arm_does() -> None:
    half = REAL.row_pitch / 2  # a sideways-off object is pushed where it stands, up to the lane's edge
    for dx in (-0.99 * half, 0.0, 0.99 * half):
        check_command(ArmCommand(1, "push", 0, REAL.row_centre(0) + dx, D / 2, D), REAL, "test")
    with pytest.raises(ValueError, match="outside the row's lane"):
        check_command(ArmCommand(1, "push", 0, REAL.row_centre(0) + 1.01 * half, D / 2, D), REAL, "test")


@pytest.mark.parametrize(("command", "says"), [
    (ArmCommand(1, "place", 5), "row 5 is not a row"),
    (ArmCommand(1, "push", 0, 5.0, D / 2, D), "outside the shelf"),
    (ArmCommand(1, "push", 0, REAL.row_centre(1), D / 2, D), "outside the row's lane"),
    (ArmCommand(1, "push", 0, REAL.row_centre(0), D / 2, 10.0), "at most one object depth"),
    (ArmCommand(1, "push", 0, REAL.row_centre(0), D / 2, 0.0), "at most one object depth"),
    (ArmCommand(1, "push_sideways", 0, REAL.row_centre(0), D / 2, dx=3.0), "at most half a row pitch"),
    (ArmCommand(1, "push_sideways", 0, 0.01, D / 2, dx=-0.05), "end inside the shelf"),
])
def test_a_command_outside_what_the_arm_can_do_is_refused_and_never_executed(command: ArmCommand,
                                                                             says: str) -> None:
    with in_process("arm", run, ArmConfig(REAL, "x..,...", 1)) as h:
        before = h.ask(h.keys.ground_truth)
        results = h.collect(h.keys.result, ArmResult)
        h.put(h.keys.command, command)
        h.put(h.keys.command, ArmCommand(2, "observe"))
        after_result = results.get(timeout=20)
        s = h.stats(h.keys.command, 2)
        after = h.ask(h.keys.ground_truth)
    assert after_result.action_id == 2 and results.empty()  # the refused one has no result
    assert s.rejected[h.keys.command] == 1 and says in s.last_error
    assert before.ok is not None and after.ok is not None
    assert decode(after.ok.payload.to_bytes(), GroundTruth).objects == decode(
        before.ok.payload.to_bytes(), GroundTruth).objects
