"""CDR, the wire format of ROS 2 messages (OMG XCDR1, little-endian, as rmw implementations
write it): a 4-byte encapsulation header (``00 01 00 00``: plain CDR, little-endian), then the
fields in order, each primitive aligned to its size (at most 8) from the end of the header; a
string is its length with the terminating NUL (uint32), its bytes and the NUL; a sequence its
element count (uint32) and its elements; a fixed array its elements only; a nested message its
fields, in place.

Values are :mod:`.interfaces` dataclasses; a value of the wrong kind, an out-of-range integer or
an array of the wrong length raises ValueError naming the field.
"""

from __future__ import annotations

import struct
from collections.abc import Callable, Sequence
from typing import Any

from syrepoe.services.ros2.schema import STRING, Field, Primitive, fields, ros_name

HEADER = b"\x00\x01\x00\x00"  # CDR_LE
_FORMATS = {"boolean": "?", "byte": "B", "char": "B", "int8": "b", "uint8": "B", "int16": "h", "uint16": "H",
            "int32": "i", "uint32": "I", "int64": "q", "uint64": "Q", "float": "f", "double": "d"}
_U32 = struct.Struct("<I")


class _Writer:
    def __init__(self) -> None:
        self.buf = bytearray(HEADER)

    def align(self, size: int) -> None:
        pad = -(len(self.buf) - len(HEADER)) % size
        if pad:
            self.buf += b"\x00" * pad

    def u32(self, n: int) -> None:
        self.align(4)
        self.buf += _U32.pack(n)


def _primitive(p: Primitive, where: str) -> Callable[[_Writer, Any], None]:
    if p is STRING:
        def string(w: _Writer, v: Any) -> None:
            if not isinstance(v, str):
                raise ValueError(f"{where}: expected a string, got {type(v).__name__}")
            data = v.encode("utf-8")
            w.u32(len(data) + 1)
            w.buf += data + b"\x00"
        return string
    fmt = struct.Struct("<" + _FORMATS[p.name])

    def number(w: _Writer, v: Any) -> None:
        w.align(p.size)
        try:
            w.buf += fmt.pack(v)
        except struct.error as e:
            raise ValueError(f"{where}: {v!r} is not a {p.name} ({e})") from None
    return number


def _element(f: Field, where: str) -> Callable[[_Writer, Any], None]:
    if f.nested is not None:
        nested = _encoder(f.nested)
        return lambda w, v: nested(w, v)
    return _primitive(f.element, where)  # type: ignore[arg-type]


def _field_encoder(f: Field, where: str) -> Callable[[_Writer, Any], None]:
    one = _element(f, where)
    if f.kind == "single":
        return one
    if f.element is not STRING and f.nested is None and f.element.size == 1 and f.kind == "sequence":  # type: ignore[union-attr]
        def octets(w: _Writer, v: Any) -> None:  # uint8[]: the bytes as they are
            data = bytes(v)
            w.u32(len(data))
            w.buf += data
        return octets

    def many(w: _Writer, v: Any) -> None:
        items: Sequence[Any] = v
        if f.kind == "array" and len(items) != f.capacity:
            raise ValueError(f"{where}: expected {f.capacity} elements, got {len(items)}")
        if f.kind == "bounded" and len(items) > f.capacity:
            raise ValueError(f"{where}: at most {f.capacity} elements, got {len(items)}")
        if f.kind != "array":
            w.u32(len(items))
        for item in items:
            one(w, item)
    return many


_ENCODERS: dict[type, Callable[[_Writer, Any], None]] = {}


def _encoder(cls: type) -> Callable[[_Writer, Any], None]:
    if cls in _ENCODERS:
        return _ENCODERS[cls]
    spec = fields(cls)
    if not spec:  # rosidl's placeholder member: one uint8
        def placeholder(w: _Writer, v: Any) -> None:
            w.buf += b"\x00"
        _ENCODERS[cls] = placeholder
        return placeholder
    parts: list[tuple[str, Callable[[_Writer, Any], None]]] = []

    def encode_fields(w: _Writer, v: Any) -> None:
        for name, part in parts:
            part(w, getattr(v, name))
    _ENCODERS[cls] = encode_fields  # before the fields: a type may be met again while they are built
    name = ros_name(cls)
    parts.extend((f.name, _field_encoder(f, f"{name}.{f.name}")) for f in spec)
    return encode_fields


def encode(message: Any) -> bytes:
    """``message`` (a ROS 2 type of :mod:`.interfaces`) in CDR, with its encapsulation header."""
    w = _Writer()
    _encoder(type(message))(w, message)
    return bytes(w.buf)
