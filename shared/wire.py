"""The wire format: messages as msgpack maps with a type and a schema version.

``encode`` writes a message's ``to_dict()``; ``decode`` checks the bytes, the type,
the version and every field (through the message's ``from_dict``) and raises
:class:`WireError` saying what is wrong, so that a service can log it, count it and
go on with its state untouched.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Protocol, TypeVar

import msgpack

from shared.messages import (
    SCHEMA_VERSION,
    ArmCommand,
    ArmResult,
    BlockedEvent,
    CameraFrame,
    EpisodeReset,
    GroundTruth,
    HapticVerdict,
    JointEfforts,
    MessageError,
    Observation,
    ReasonerState,
    ServiceStats,
    ShelfSpec,
    action_from_dict,
)


class WireError(ValueError):
    """Bytes that are not a valid message of the expected type."""


class _Message(Protocol):
    def to_dict(self) -> dict[str, object]: ...


M = TypeVar("M")

# type field -> parser; "action" covers the three action results
_PARSERS: dict[str, Callable[[object, str], Any]] = {
    "shelf": ShelfSpec.from_dict,
    "observation": Observation.from_dict,
    "action": action_from_dict,
    "joint_efforts": JointEfforts.from_dict,
    "blocked": BlockedEvent.from_dict,
    "service_stats": ServiceStats.from_dict,
    "arm_command": ArmCommand.from_dict,
    "arm_result": ArmResult.from_dict,
    "camera_frame": CameraFrame.from_dict,
    "haptic_verdict": HapticVerdict.from_dict,
    "reasoner_state": ReasonerState.from_dict,
    "ground_truth": GroundTruth.from_dict,
    "episode_reset": EpisodeReset.from_dict,
}


def encode(message: _Message) -> bytes:
    """The message as msgpack bytes."""
    d = message.to_dict()
    d.setdefault("schema_version", SCHEMA_VERSION)
    return bytes(msgpack.packb(d, use_bin_type=True))


def decode(payload: bytes, expected: type[M], where: str = "message") -> M:
    """The message of type ``expected`` in ``payload``; WireError otherwise."""
    try:
        d = msgpack.unpackb(payload, raw=False, strict_map_key=True)
    except Exception as e:  # msgpack raises several types for bad bytes
        raise WireError(f"{where}: not msgpack ({type(e).__name__}: {e})") from None
    if not isinstance(d, dict):
        raise WireError(f"{where}: expected a map, got {type(d).__name__}")
    kind = d.get("type")
    if "schema_version" not in d:
        raise WireError(f"{where}: no schema_version (this is version {SCHEMA_VERSION})")
    if d["schema_version"] != SCHEMA_VERSION:
        raise WireError(f"{where}: schema_version {d['schema_version']!r} is not supported "
                        f"(this is version {SCHEMA_VERSION})")
    parser = _PARSERS.get(kind) if isinstance(kind, str) else None
    if parser is None:
        raise WireError(f"{where}: unknown message type {kind!r}")
    try:
        message = parser(d, str(kind))
    except MessageError as e:
        raise WireError(f"{where}: {e}") from None
    if not isinstance(message, expected):
        raise WireError(f"{where}: expected a {expected.__name__}, got a {type(message).__name__}")
    return message
