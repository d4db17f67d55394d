"""The wire format: each message a MessagePack map with its ``type`` and ``schema_version``.

``encode`` writes a message (:mod:`syrepoe.shared.messages`) as MessagePack; ``decode`` checks the
bytes, the type and the version, then validates every field while it decodes (msgspec,
one cached decoder per message type), and raises :class:`WireError` saying what is wrong,
so that a service can log it, count it and go on with its state untouched. The maps are
plain MessagePack: a client with any MessagePack library reads and writes them.
"""

from __future__ import annotations

import functools
from typing import Any, TypeVar

import msgspec

from syrepoe.shared.messages import (
    ACTION_RESULTS,
    SCHEMA_VERSION,
    ActionResult,
    Message,
    ShelfSpec,
    explain,
    type_name,
)
from syrepoe.shared.stack import STACK


class WireError(ValueError):
    """Bytes that are not a valid message of the expected type."""


M = TypeVar("M", bound=Message)

# every message type by the ``type`` it carries: those of the stack's topics (shared/stack.py), the
# shelf of an event log, and "action": the three action results (an event log's lines)
_KINDS: list[type[Message]] = [ShelfSpec, *STACK.message_types()]
MESSAGE_TYPES: dict[str, tuple[type[Message], ...]] = {type_name(kind): (kind,) for kind in _KINDS} | {
    "action": ACTION_RESULTS}


class _Header(msgspec.Struct):
    """The two fields read before a message is decoded as its type (the rest is skipped)."""

    type: Any = None
    schema_version: Any = msgspec.UNSET


_ENCODER = msgspec.msgpack.Encoder()
_HEADER = msgspec.msgpack.Decoder(_Header)


@functools.cache
def _decoder(kind: Any) -> msgspec.msgpack.Decoder[Any]:
    return msgspec.msgpack.Decoder(kind)


def encode(message: Message) -> bytes:
    """The message as MessagePack bytes."""
    return _ENCODER.encode(message)


def checked(message: M) -> M:
    """``message`` as a receiver will decode it: WireError (naming the field) if a value breaks
    its type's bounds. A constructor does not check them; what a service journals or sends must
    be readable back."""
    return decode(encode(message), type(message), type_name(type(message)))


def decode(payload: bytes, expected: type[M], where: str = "message") -> M:
    """The message of type ``expected`` in ``payload``; WireError otherwise."""
    try:
        header = _HEADER.decode(payload)
    except (msgspec.ValidationError, msgspec.DecodeError):
        # not a map: the error path only, decoded once more to tell bad bytes from another value
        try:
            value = msgspec.msgpack.decode(payload)
        except msgspec.DecodeError as e:
            raise WireError(f"{where}: not msgpack ({e})") from None
        raise WireError(f"{where}: expected a map, got {type(value).__name__}") from None
    kind = header.type
    if header.schema_version is msgspec.UNSET:
        raise WireError(f"{where}: no schema_version (this is version {SCHEMA_VERSION})")
    if header.schema_version != SCHEMA_VERSION:
        raise WireError(f"{where}: schema_version {header.schema_version!r} is not supported "
                        f"(this is version {SCHEMA_VERSION})")
    kinds = MESSAGE_TYPES.get(kind) if isinstance(kind, str) else None
    if kinds is None:
        raise WireError(f"{where}: unknown message type {kind!r}")
    # a message of another type is still validated first: its own errors say more than "not this type"
    message = _decode(payload, expected if expected in kinds else kinds[0] if len(kinds) == 1 else ActionResult,
                      kind, where)
    if not isinstance(message, expected):
        raise WireError(f"{where}: expected a {expected.__name__}, got a {type(message).__name__}")
    return message


def _decode(payload: bytes, kind: Any, type_field: str, where: str) -> Any:
    try:
        return _decoder(kind).decode(payload)
    except msgspec.ValidationError as e:
        # the error path only: decode once more without a type to show the offending value
        raise WireError(f"{where}: {explain(e, type_field, msgspec.msgpack.decode(payload))}") from None
    except msgspec.DecodeError as e:
        raise WireError(f"{where}: not msgpack ({e})") from None
