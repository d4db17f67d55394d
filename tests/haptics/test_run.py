"""The haptics service's ``run`` in this process (no router): a verdict per sample, one
blocked event per push, malformed samples counted and harmless."""

from __future__ import annotations

import math

import msgpack

from syrepoe.services.haptics.detector import BlockDetector, DetectorConfig
from syrepoe.services.haptics.service import run
from syrepoe.shared.messages import BlockedEvent, HapticVerdict, HapticVerdicts, JointEfforts, JointEffortsBatch
from tests.haptics.test_detector import _push
from tests.nodes import Harness, in_process


def _stream(h: Harness, action_id: int, samples: list[list[float]]) -> list[HapticVerdict]:
    verdicts = h.collect(h.keys.verdict, HapticVerdict)
    for seq, efforts in enumerate(samples):
        h.put(h.keys.efforts, JointEfforts(action_id, seq, seq / 240.0, tuple(efforts)))
    return [verdicts.get(timeout=10) for _ in samples]


def test_every_sample_gets_the_filters_verdict_and_a_block_one_event() -> None:
    with in_process("haptics", run, DetectorConfig()) as h:
        events = h.collect(h.keys.blocked, BlockedEvent)
        free = _stream(h, 1, _push(slope=3.3, contact_at=0.5, saturation=0.33))
        pushed = _push(slope=250.0, contact_at=0.8, saturation=15.0)
        blocked = _stream(h, 2, pushed)
        assert not any(v.blocked for v in free)
        # the same verdicts as the filter on its own gives, sample by sample
        detector = BlockDetector(DetectorConfig())
        expected = [detector.update(s) for s in pushed]
        assert [(v.seq, v.blocked, v.filtered) for v in blocked] == [
            (i, o.blocked, o.filtered) for i, o in enumerate(expected)]
        first = next(v.seq for v in blocked if v.blocked)
        event = events.get(timeout=10)
        assert (event.action_id, event.seq) == (2, first) and events.empty()
        assert h.stats(h.keys.efforts, len(free) + len(blocked)).accepted[h.keys.efforts] == len(free) + len(blocked)


def test_malformed_samples_are_counted_and_change_nothing() -> None:
    pushed = _push(slope=250.0, contact_at=0.8, saturation=15.0)
    with in_process("haptics", run, DetectorConfig()) as h:
        clean = _stream(h, 2, pushed)
    with in_process("haptics", run, DetectorConfig()) as h:
        h.put(h.keys.efforts, b"\xc1 not msgpack")
        h.put(h.keys.efforts, msgpack.packb({"type": "joint_efforts", "schema_version": 1, "action_id": 2, "seq": 0,
                                             "t": 0.0, "efforts": [1.0, math.nan]}))
        h.put(h.keys.efforts, msgpack.packb({"type": "joint_efforts", "schema_version": 1, "action_id": -2, "seq": 0,
                                             "t": 0.0, "efforts": [1.0]}))
        h.put(h.keys.efforts, BlockedEvent(1, 0, 0.0, 1.0, 2.0))    # a valid message of another type
        # the inbox is in order: once the push's verdicts are back, the bad messages were handled
        noisy = _stream(h, 2, pushed)
        s = h.stats(h.keys.efforts, 4 + len(pushed))  # the four bad ones and every sample
    assert [(v.seq, v.blocked, v.filtered) for v in noisy] == [(v.seq, v.blocked, v.filtered) for v in clean]
    assert s.rejected[h.keys.efforts] == 4 and s.accepted[h.keys.efforts] == len(pushed)
    assert "expected a JointEfforts, got a BlockedEvent" in s.last_error


def test_a_batch_gets_the_same_verdicts_up_to_the_first_blocked_one() -> None:
    pushed = _push(slope=250.0, contact_at=0.8, saturation=15.0)
    with in_process("haptics", run, DetectorConfig()) as h:
        one_by_one = _stream(h, 2, pushed)
    with in_process("haptics", run, DetectorConfig()) as h:
        answers = h.collect(h.keys.verdicts, HapticVerdicts)
        events = h.collect(h.keys.blocked, BlockedEvent)
        h.put(h.keys.efforts_batch, JointEffortsBatch(2, 0, tuple(i / 240.0 for i in range(len(pushed))),
                                                      tuple(tuple(e) for e in pushed)))
        batch = answers.get(timeout=10)
        event = events.get(timeout=10)
    first = next(v.seq for v in one_by_one if v.blocked)
    assert batch.blocked and len(batch.verdicts) == first + 1 and (event.action_id, event.seq) == (2, first)
    assert [(v.effort, v.filtered, v.threshold, v.blocked) for v in batch.verdicts] == [
        (v.effort, v.filtered, v.threshold, v.blocked) for v in one_by_one[:first + 1]]
