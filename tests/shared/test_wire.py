"""The wire format and the key expressions."""

from __future__ import annotations

import msgpack
import pytest

from shared.keys import Keys
from shared.messages import BlockedEvent, EpisodeReset, JointEfforts, Observation, PushResult, ServiceStats
from shared.wire import WireError, decode, encode


@pytest.mark.parametrize("message", [
    JointEfforts(3, 17, 0.07, (1.0, -2.5, 3.25)),
    BlockedEvent(3, 17, 0.07, 9.5, 7.0),
    ServiceStats("haptics", {"k": 2}, {"k": 1}, "bad"),
    Observation(1.0, ((0.1, 0.2),)),
    PushResult(2.0, 0.1, 0.2, 0.07, False),
    EpisodeReset(2, 7, ".x,x."),
    EpisodeReset(0, 1),
])
def test_round_trip(message: object) -> None:
    assert decode(encode(message), type(message)) == message  # type: ignore[arg-type]


@pytest.mark.parametrize(("payload", "message"), [
    (b"\xc1", "not msgpack"),
    (msgpack.packb("text"), "expected a map"),
    (msgpack.packb({"type": "joint_efforts"}), "no schema_version"),
    (msgpack.packb({"type": "joint_efforts", "schema_version": 2}), "schema_version 2 is not supported"),
    (msgpack.packb({"type": "nope", "schema_version": 1}), "unknown message type 'nope'"),
    (msgpack.packb({"type": "joint_efforts", "schema_version": 1, "action_id": -1, "seq": 0, "t": 0.0,
                    "efforts": [1.0]}), "action_id: must be >= 0"),
    (msgpack.packb({"type": "joint_efforts", "schema_version": 1, "action_id": 1, "seq": 0, "t": 0.0,
                    "efforts": []}), "non-empty list"),
    (encode(BlockedEvent(1, 0, 0.0, 1.0, 2.0)), "expected a JointEfforts, got a BlockedEvent"),
    (msgpack.packb({"type": "episode_reset", "schema_version": 1, "episode": 1, "seed": 2, "initial": 5}),
     "initial: expected a non-empty string"),
])
def test_bad_payloads(payload: bytes, message: str) -> None:
    with pytest.raises(WireError, match=message):
        decode(payload, JointEfforts, "k")


def test_keys_are_namespaced_and_checked() -> None:
    k = Keys("panda-2", "aisle3_shelf2")
    assert k.efforts == "syrepoe/panda-2/aisle3_shelf2/arm/efforts"
    assert k.alive("haptics") == "syrepoe/panda-2/aisle3_shelf2/alive/haptics"
    assert k.stats("reasoner") == "syrepoe/panda-2/aisle3_shelf2/reasoner/stats"
    with pytest.raises(ValueError, match="must be lower-case"):
        Keys("Robot/1")
    with pytest.raises(ValueError, match="unknown service 'camera'"):
        k.alive("camera")
