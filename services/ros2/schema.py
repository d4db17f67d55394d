"""ROS 2 interface types as Python dataclasses, and what ROS 2 derives from a type: its fields'
wire layout and its type hash.

A ROS 2 type here is a frozen dataclass with a ``ROS_TYPE`` class attribute (its name, e.g.
``sensor_msgs/msg/JointState``) whose fields, in the order of the ``.msg`` file, are annotated
with their ROS 2 field type: ``Annotated[int, UINT32]`` for a primitive, another ROS 2 type for
a nested one, ``Annotated[list[float], Seq(FLOAT64)]`` for an unbounded sequence,
``Annotated[tuple[float, ...], Arr(FLOAT64, 9)]`` for a fixed array, ``Annotated[tuple[T, ...],
Seq(T, bound=1)]`` for a bounded one, ``Annotated[bytes, Seq(UINT8)]`` for ``uint8[]``. The
dataclass is the one definition of the type: the CDR encoding (:mod:`.cdr`) and the type hash
(:func:`type_hash`) are read off it.

The type hash is ROS 2's RIHS01 (REP 2016, rosidl_generator_type_description): SHA-256 over the
type description (the type and every type it refers to, sorted by name; each field's name,
type id, capacity, string capacity and nested type name; no default values) written as JSON
with ``", "`` and ``": "`` separators, its hex digest after ``RIHS01_``. A message with no
field gets one ``uint8 structure_needs_at_least_one_member``, as rosidl adds it.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import json
import typing
from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class Primitive:
    """A ROS 2 primitive field type: its name, its size on the wire (bytes; 0: a string) and its
    type id in a type description."""

    name: str
    size: int
    type_id: int


BOOL = Primitive("boolean", 1, 15)
BYTE = Primitive("byte", 1, 16)
CHAR = Primitive("char", 1, 13)
INT8 = Primitive("int8", 1, 2)
UINT8 = Primitive("uint8", 1, 3)
INT16 = Primitive("int16", 2, 4)
UINT16 = Primitive("uint16", 2, 5)
INT32 = Primitive("int32", 4, 6)
UINT32 = Primitive("uint32", 4, 7)
INT64 = Primitive("int64", 8, 8)
UINT64 = Primitive("uint64", 8, 9)
FLOAT32 = Primitive("float", 4, 10)
FLOAT64 = Primitive("double", 8, 11)
STRING = Primitive("string", 0, 17)

NESTED_TYPE_ID = 1
ARRAY_OFFSET, BOUNDED_SEQUENCE_OFFSET, SEQUENCE_OFFSET = 48, 96, 144  # added to the element's type id


Element = Primitive | type  # a primitive or a ROS 2 type (a dataclass with ROS_TYPE)


@dataclass(frozen=True)
class Seq:
    """A sequence of ``element``: unbounded, or of at most ``bound`` elements."""

    element: Element
    bound: int | None = None


@dataclass(frozen=True)
class Arr:
    """A fixed array of ``length`` ``element``\\ s."""

    element: Element
    length: int


@dataclass(frozen=True)
class Field:
    """One field of a ROS 2 type: its name, its element type and whether it is a sequence (with
    its bound) or a fixed array (with its length)."""

    name: str
    element: Element
    kind: str  # "single", "sequence", "bounded", "array"
    capacity: int = 0

    @property
    def nested(self) -> type | None:
        """The ROS 2 type of a nested field (or its elements); None for a primitive."""
        return None if isinstance(self.element, Primitive) else self.element

    def type_id(self) -> int:
        base = NESTED_TYPE_ID if self.nested is not None else typing.cast(Primitive, self.element).type_id
        offset = {"single": 0, "array": ARRAY_OFFSET, "bounded": BOUNDED_SEQUENCE_OFFSET,
                  "sequence": SEQUENCE_OFFSET}[self.kind]
        return base + offset


def _field(name: str, hint: Any) -> Field:
    if typing.get_origin(hint) is typing.Annotated:
        _, *meta = typing.get_args(hint)
        marker = meta[0]
        if isinstance(marker, Primitive):
            return Field(name, marker, "single")
        if isinstance(marker, Seq):
            return Field(name, marker.element, "sequence" if marker.bound is None else "bounded", marker.bound or 0)
        if isinstance(marker, Arr):
            return Field(name, marker.element, "array", marker.length)
        raise TypeError(f"field {name}: unknown ROS 2 marker {marker!r}")
    if isinstance(hint, type) and hasattr(hint, "ROS_TYPE"):
        return Field(name, hint, "single")
    origin = typing.get_origin(hint)
    if origin is list:
        (element,) = typing.get_args(hint)
        if isinstance(element, type) and hasattr(element, "ROS_TYPE"):
            return Field(name, element, "sequence")
    raise TypeError(f"field {name}: {hint!r} is neither a ROS 2 type nor annotated with its ROS 2 field type")


@functools.cache
def fields(cls: type) -> tuple[Field, ...]:
    """The ROS 2 fields of ``cls``, in order."""
    if not hasattr(cls, "ROS_TYPE") or not dataclasses.is_dataclass(cls):
        raise TypeError(f"{cls!r} is not a ROS 2 type (a dataclass with ROS_TYPE)")
    hints = typing.get_type_hints(cls, include_extras=True)
    return tuple(_field(f.name, hints[f.name]) for f in dataclasses.fields(cls))


def ros_name(cls: type) -> str:
    """A ROS 2 type's name, e.g. ``sensor_msgs/msg/JointState``."""
    name = getattr(cls, "ROS_TYPE", None)
    if not isinstance(name, str):
        raise TypeError(f"{cls!r} is not a ROS 2 type (a dataclass with ROS_TYPE)")
    return name


def dds_type_name(ros_type: str) -> str:
    """The DDS name of a ROS 2 type, as rmw implementations put it in keys:
    ``std_msgs/msg/String`` -> ``std_msgs::msg::dds_::String_``."""
    package, kind, name = ros_type.split("/")
    return f"{package}::{kind}::dds_::{name}_"


def _description(cls: type) -> dict[str, Any]:
    described = [{"name": f.name, "type": {"type_id": f.type_id(), "capacity": f.capacity, "string_capacity": 0,
                                           "nested_type_name": "" if f.nested is None else ros_name(f.nested)}}
                 for f in fields(cls)]
    if not described:  # rosidl's placeholder member of an empty structure
        described = [{"name": "structure_needs_at_least_one_member",
                      "type": {"type_id": UINT8.type_id, "capacity": 0, "string_capacity": 0, "nested_type_name": ""}}]
    return {"type_name": ros_name(cls), "fields": described}


def referenced(cls: type) -> list[type]:
    """Every ROS 2 type ``cls`` refers to, directly or not (not itself), sorted by name."""
    seen: dict[str, type] = {}

    def walk(t: type) -> None:
        for f in fields(t):
            if f.nested is not None and ros_name(f.nested) not in seen:
                seen[ros_name(f.nested)] = f.nested
                walk(f.nested)

    walk(cls)
    seen.pop(ros_name(cls), None)
    return [seen[k] for k in sorted(seen)]


def type_description(cls: type) -> dict[str, Any]:
    """The type description ROS 2 hashes: the type's and every referenced type's, sorted."""
    return {"type_description": _description(cls),
            "referenced_type_descriptions": [_description(t) for t in referenced(cls)]}


@functools.cache
def type_hash(cls: type) -> str:
    """``RIHS01_`` and the SHA-256 (hex) of the type description, as ROS 2 computes it."""
    text = json.dumps(type_description(cls), ensure_ascii=True, allow_nan=False, separators=(", ", ": "))
    return "RIHS01_" + hashlib.sha256(text.encode("utf-8")).hexdigest()


_MSG_NAMES = {"boolean": "bool", "float": "float32", "double": "float64"}  # IDL's names -> a .msg file's


def _msg_type(f: Field) -> str:
    if f.nested is not None:
        package, _, name = ros_name(f.nested).split("/")
        base = f"{package}/{name}"
    else:
        base = _MSG_NAMES.get(typing.cast(Primitive, f.element).name, typing.cast(Primitive, f.element).name)
    return base + {"single": "", "sequence": "[]", "bounded": f"[<={f.capacity}]", "array": f"[{f.capacity}]"}[f.kind]


def msg_definition(cls: type) -> str:
    """The type's definition as ROS 2 tools write it into a bag (MCAP's ``ros2msg`` schema): its
    fields as a ``.msg`` file has them, then each type it refers to after a line of ``=`` and
    ``MSG: package/Name``."""
    def body(t: type) -> str:
        return "\n".join(f"{_msg_type(f)} {f.name}" for f in fields(t)) + "\n"

    parts = [body(cls)]
    for t in referenced(cls):
        package, _, name = ros_name(t).split("/")
        parts.append("=" * 80 + f"\nMSG: {package}/{name}\n" + body(t))
    return "".join(parts)
