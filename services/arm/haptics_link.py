"""A push in lock-step with haptics: every effort sample judged before the push goes on, the
push stopped at the first blocked verdict. Haptics is the live service over Zenoh
(:class:`HapticsLink`) or a journal's record of it (a restarted arm's rebuild)."""

from __future__ import annotations

import logging
import threading
import time
from typing import Protocol, TypeVar

import msgspec

from syrepoe.services.arm.journal import HapticsHeard
from syrepoe.services.arm.worlds import ArmBackend
from syrepoe.services.arm.worlds.base import ForeseeablePush
from syrepoe.shared.messages import (
    ArmCommand,
    HapticVerdict,
    HapticVerdicts,
    JointEfforts,
    JointEffortsBatch,
    PushResult,
)
from syrepoe.shared.node import Inbox, Node, Publisher

log = logging.getLogger("syrepoe.arm")


class Judge(Protocol):
    """Haptics as a push sees it: the live service (:class:`HapticsLink`) or a journal's record of
    it (:class:`~syrepoe.services.arm.journal.ScriptedHaptics`)."""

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
