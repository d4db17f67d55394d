"""Message types exchanged between the services and read from event logs.

Each message is a frozen dataclass, defined once here. ``to_dict``/``from_dict`` give
the plain-JSON (and later msgpack) shape; ``from_dict`` validates everything and
raises :class:`MessageError` naming the offending field. Units are metres and
seconds; the shelf frame has its origin at the shelf's front-left corner, x to the
right, y from the open front towards the back; an object's pose is its centre.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import asdict, dataclass
from typing import Literal, TypeAlias

SCHEMA_VERSION = 1
"""Version of the message shapes; a message that carries another version is rejected."""

DetectionMethod: TypeAlias = Literal["sight", "inference", "action"]
DETECTION_METHODS: tuple[DetectionMethod, ...] = ("sight", "inference", "action")


class MessageError(ValueError):
    """A message is malformed: the text says which field and what is wrong."""


# --- validation helpers ------------------------------------------------------------

def _field(d: Mapping[str, object], key: str, where: str) -> object:
    if key not in d:
        raise MessageError(f"{where}: missing field '{key}'")
    return d[key]


def _number(value: object, where: str, *, positive: bool = False, nonnegative: bool = False) -> float:
    # bool is an int in Python; a JSON true is no number.
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise MessageError(f"{where}: expected a number, got {value!r}")
    v = float(value)
    if not math.isfinite(v):
        raise MessageError(f"{where}: expected a finite number, got {v!r}")
    if positive and v <= 0:
        raise MessageError(f"{where}: must be > 0, got {v!r}")
    if nonnegative and v < 0:
        raise MessageError(f"{where}: must be >= 0, got {v!r}")
    return v


def _integer(value: object, where: str, *, minimum: int = 0) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise MessageError(f"{where}: expected an integer, got {value!r}")
    if value < minimum:
        raise MessageError(f"{where}: must be >= {minimum}, got {value}")
    return value


def _boolean(value: object, where: str) -> bool:
    if not isinstance(value, bool):
        raise MessageError(f"{where}: expected true or false, got {value!r}")
    return value


def _string(value: object, where: str) -> str:
    if not isinstance(value, str) or not value:
        raise MessageError(f"{where}: expected a non-empty string, got {value!r}")
    return value


def _mapping(value: object, where: str) -> Mapping[str, object]:
    if not isinstance(value, Mapping):
        raise MessageError(f"{where}: expected an object, got {type(value).__name__}")
    return value


def _check_version(d: Mapping[str, object], where: str) -> None:
    # Event logs written by hand may leave the version out; a present one must match.
    if "schema_version" in d:
        v = d["schema_version"]
        if v != SCHEMA_VERSION:
            raise MessageError(f"{where}: schema_version {v!r} is not supported (this is version {SCHEMA_VERSION})")


def _check_keys(d: Mapping[str, object], allowed: set[str], where: str) -> None:
    unknown = sorted(set(d) - allowed - {"schema_version", "type"})
    if unknown:
        raise MessageError(f"{where}: unknown field(s) {', '.join(repr(k) for k in unknown)}")


# --- the shelf and its object type ------------------------------------------------------

@dataclass(frozen=True)
class ObjectType:
    """An ontology ObjectType: the dimensions every object on a shelf shares."""

    name: str
    width: float   # along x
    depth: float   # along y
    height: float  # along z

    @staticmethod
    def from_dict(d: object, where: str = "object_type") -> ObjectType:
        m = _mapping(d, where)
        _check_keys(m, {"name", "width", "depth", "height"}, where)
        return ObjectType(
            name=_string(_field(m, "name", where), f"{where}.name"),
            width=_number(_field(m, "width", where), f"{where}.width", positive=True),
            depth=_number(_field(m, "depth", where), f"{where}.depth", positive=True),
            height=_number(_field(m, "height", where), f"{where}.height", positive=True),
        )

    def to_dict(self) -> dict[str, object]:
        return {"name": self.name, "width": self.width, "depth": self.depth, "height": self.height}


@dataclass(frozen=True)
class ShelfSpec:
    """An ontology Shelf: its size, capacity, inter-row distance and object type.

    Rows are lanes of width ``object_type.width + inter_row_distance`` side by side;
    row N is centred at x = (N + 0.5)(w + G) (thesis Eq. 3.2).
    """

    width: float
    depth: float
    capacity: int
    inter_row_distance: float
    object_type: ObjectType
    name: str = "shelf"
    # Where the shelf is in the store / robot frame: (x, y, z, theta), thesis Sec. 3.2.2.
    location: tuple[float, float, float, float] | None = None

    @property
    def row_pitch(self) -> float:
        return self.object_type.width + self.inter_row_distance

    @property
    def rows(self) -> int:
        return max(1, math.floor(self.width / self.row_pitch + 1e-9))

    @property
    def row_capacity(self) -> int:
        return math.floor(self.depth / self.object_type.depth + 1e-9)

    def row_centre(self, row: int) -> float:
        return (row + 0.5) * self.row_pitch

    def __post_init__(self) -> None:
        if self.row_capacity < 1:
            raise MessageError(
                f"shelf {self.name!r}: depth {self.depth} holds no object of depth {self.object_type.depth}")
        if self.width + 1e-9 < self.row_pitch:
            raise MessageError(
                f"shelf {self.name!r}: width {self.width} is less than one row "
                f"(object width {self.object_type.width} + inter-row distance {self.inter_row_distance})")
        fits = self.rows * self.row_capacity
        if self.capacity != fits:
            raise MessageError(
                f"shelf {self.name!r}: capacity {self.capacity} disagrees with its geometry, which holds "
                f"{self.rows} rows x {self.row_capacity} objects = {fits}")

    @staticmethod
    def from_dict(d: object, where: str = "shelf") -> ShelfSpec:
        m = _mapping(d, where)
        _check_version(m, where)
        _check_keys(m, {"name", "width", "depth", "capacity", "inter_row_distance", "object_type", "location"}, where)
        name = _string(m["name"], f"{where}.name") if "name" in m else "shelf"
        location = None
        if "location" in m:
            raw = m["location"]
            if not isinstance(raw, list) or len(raw) != 4:
                raise MessageError(f"{where}.location: expected [x, y, z, theta], got {raw!r}")
            x, y, z, theta = (_number(v, f"{where}.location[{i}]") for i, v in enumerate(raw))
            location = (x, y, z, theta)
        return ShelfSpec(
            width=_number(_field(m, "width", where), f"{where}.width", positive=True),
            depth=_number(_field(m, "depth", where), f"{where}.depth", positive=True),
            capacity=_integer(_field(m, "capacity", where), f"{where}.capacity", minimum=1),
            inter_row_distance=_number(_field(m, "inter_row_distance", where), f"{where}.inter_row_distance",
                                       nonnegative=True),
            object_type=ObjectType.from_dict(_field(m, "object_type", where), f"{where}.object_type"),
            name=name,
            location=location,
        )

    def to_dict(self) -> dict[str, object]:
        d: dict[str, object] = {
            "type": "shelf", "schema_version": SCHEMA_VERSION, "name": self.name, "width": self.width,
            "depth": self.depth, "capacity": self.capacity, "inter_row_distance": self.inter_row_distance,
            "object_type": self.object_type.to_dict()}
        if self.location is not None:
            d["location"] = list(self.location)
        return d


# --- what the reasoner is told ------------------------------------------------------------

@dataclass(frozen=True)
class Observation:
    """Object poses seen at time t, without identities (markers do not identify objects).

    ``action_id``: in the running system, the action after which the image was taken.
    """

    t: float
    poses: tuple[tuple[float, float], ...]
    action_id: int | None = None

    @staticmethod
    def from_dict(d: object, where: str = "observation") -> Observation:
        m = _mapping(d, where)
        _check_version(m, where)
        _check_keys(m, {"t", "poses", "action_id"}, where)
        raw = _field(m, "poses", where)
        if not isinstance(raw, list):
            raise MessageError(f"{where}.poses: expected a list of [x, y], got {type(raw).__name__}")
        poses = []
        for i, p in enumerate(raw):
            if not isinstance(p, list) or len(p) != 2:
                raise MessageError(f"{where}.poses[{i}]: expected [x, y], got {p!r}")
            poses.append((_number(p[0], f"{where}.poses[{i}][0]"), _number(p[1], f"{where}.poses[{i}][1]")))
        action_id = _integer(m["action_id"], f"{where}.action_id") if m.get("action_id") is not None else None
        return Observation(t=_number(_field(m, "t", where), f"{where}.t"), poses=tuple(poses), action_id=action_id)

    def to_dict(self) -> dict[str, object]:
        d: dict[str, object] = {"type": "observation", "schema_version": SCHEMA_VERSION, "t": self.t,
                                "poses": [[x, y] for x, y in self.poses]}
        if self.action_id is not None:
            d["action_id"] = self.action_id
        return d


@dataclass(frozen=True)
class PushResult:
    """A backward push (+y) of the object at (x, y) by ``distance``; ``success`` from haptics.

    ``travel``: for a blocked push, how far the pusher had moved when haptics stopped it
    (the pushed chain went that far before it met the block). None: not measured, and
    the pose stays, as in the paper's Eq. (2), which has the pusher start in contact.
    """

    t: float
    x: float
    y: float
    distance: float
    success: bool
    travel: float | None = None

    def to_dict(self) -> dict[str, object]:
        d: dict[str, object] = {"type": "action", "schema_version": SCHEMA_VERSION, "action": "push", "t": self.t,
                                "x": self.x, "y": self.y, "distance": self.distance, "success": self.success}
        if self.travel is not None:
            d["travel"] = self.travel
        return d


@dataclass(frozen=True)
class PlaceResult:
    """A new object from the supply placed at (x, y)."""

    t: float
    x: float
    y: float
    success: bool = True

    def to_dict(self) -> dict[str, object]:
        return {"type": "action", "schema_version": SCHEMA_VERSION, "action": "place", "t": self.t,
                "x": self.x, "y": self.y, "success": self.success}


@dataclass(frozen=True)
class SidewaysPushResult:
    """The object at (x, y) pushed along x by ``dx``."""

    t: float
    x: float
    y: float
    dx: float
    success: bool = True

    def to_dict(self) -> dict[str, object]:
        return {"type": "action", "schema_version": SCHEMA_VERSION, "action": "push_sideways", "t": self.t,
                "x": self.x, "y": self.y, "dx": self.dx, "success": self.success}


ActionResult: TypeAlias = PushResult | PlaceResult | SidewaysPushResult


def action_from_dict(d: object, where: str = "action") -> ActionResult:
    """Parses an action result: ``action`` is push, place or push_sideways."""
    m = _mapping(d, where)
    _check_version(m, where)
    kind = _field(m, "action", where)
    t = _number(_field(m, "t", where), f"{where}.t")
    x = _number(_field(m, "x", where), f"{where}.x")
    y = _number(_field(m, "y", where), f"{where}.y")
    success = _boolean(m["success"], f"{where}.success") if "success" in m else True
    if kind == "push":
        _check_keys(m, {"action", "t", "x", "y", "distance", "success", "travel"}, where)
        if "success" not in m:
            raise MessageError(f"{where}: missing field 'success' (the haptic result of the push)")
        distance = _number(_field(m, "distance", where), f"{where}.distance", positive=True)
        travel = None if m.get("travel") is None else _number(m["travel"], f"{where}.travel", nonnegative=True)
        if travel is not None and travel > distance:
            raise MessageError(f"{where}.travel: {travel:g} is more than the push's distance {distance:g}")
        return PushResult(t=t, x=x, y=y, distance=distance, success=success, travel=travel)
    if kind == "place":
        _check_keys(m, {"action", "t", "x", "y", "success"}, where)
        return PlaceResult(t=t, x=x, y=y, success=success)
    if kind == "push_sideways":
        _check_keys(m, {"action", "t", "x", "y", "dx", "success"}, where)
        return SidewaysPushResult(t=t, x=x, y=y, dx=_number(_field(m, "dx", where), f"{where}.dx"), success=success)
    raise MessageError(f"{where}.action: expected 'push', 'place' or 'push_sideways', got {kind!r}")


Event: TypeAlias = ShelfSpec | Observation | ActionResult


def event_from_dict(d: object, where: str | None = None) -> Event:
    """Parses one event of an event log by its ``type``: shelf, observation or action.

    Errors name the field from ``where`` (default: the event's type), e.g.
    ``observation.poses[2][0]: expected a finite number, got nan``.
    """
    m = _mapping(d, where or "event")
    kind = _field(m, "type", where or "event")
    if kind == "shelf":
        return ShelfSpec.from_dict(m, where or "shelf")
    if kind == "observation":
        return Observation.from_dict(m, where or "observation")
    if kind == "action":
        return action_from_dict(m, where or "action")
    raise MessageError(f"{where or 'event'}.type: expected 'shelf', 'observation' or 'action', got {kind!r}")


# --- what the reasoner concludes ----------------------------------------------------------------

@dataclass(frozen=True)
class Detection:
    """How (method) and when (t) an object was detected."""

    method: DetectionMethod
    t: float


@dataclass(frozen=True)
class ObjectState:
    """An object of the world model. ``manipulable`` is None when unknown."""

    id: str
    x: float
    y: float
    manipulable: bool | None
    detection: DetectionMethod  # method of the latest detection
    t: float                    # time of the latest detection

    def to_dict(self) -> dict[str, object]:
        return asdict(self)

    @staticmethod
    def from_dict(d: object, where: str = "object") -> ObjectState:
        m = _mapping(d, where)
        _check_keys(m, {"id", "x", "y", "manipulable", "detection", "t"}, where)
        manip = _field(m, "manipulable", where)
        if manip is not None:
            manip = _boolean(manip, f"{where}.manipulable")
        method = _field(m, "detection", where)
        if method not in DETECTION_METHODS:
            raise MessageError(f"{where}.detection: expected sight, inference or action, got {method!r}")
        return ObjectState(id=_string(_field(m, "id", where), f"{where}.id"),
                           x=_number(_field(m, "x", where), f"{where}.x"),
                           y=_number(_field(m, "y", where), f"{where}.y"), manipulable=manip,
                           detection=method, t=_number(_field(m, "t", where), f"{where}.t"))


@dataclass(frozen=True)
class RowState:
    """The row abstraction the planner works on (thesis Sec. 3.4)."""

    index: int
    x: float
    count: int
    capacity: int
    front_occupied: bool
    front_blocked: bool

    def to_dict(self) -> dict[str, object]:
        return asdict(self)

    @staticmethod
    def from_dict(d: object, where: str = "row") -> RowState:
        m = _mapping(d, where)
        _check_keys(m, {"index", "x", "count", "capacity", "front_occupied", "front_blocked"}, where)
        return RowState(index=_integer(_field(m, "index", where), f"{where}.index"),
                        x=_number(_field(m, "x", where), f"{where}.x"),
                        count=_integer(_field(m, "count", where), f"{where}.count"),
                        capacity=_integer(_field(m, "capacity", where), f"{where}.capacity", minimum=1),
                        front_occupied=_boolean(_field(m, "front_occupied", where), f"{where}.front_occupied"),
                        front_blocked=_boolean(_field(m, "front_blocked", where), f"{where}.front_blocked"))


@dataclass(frozen=True)
class SidewaysPushSuggestion:
    """Thesis Eq. (3.2): push the object at (x, y) by dx onto the nearest row centre."""

    object_id: str
    x: float
    y: float
    dx: float

    def to_dict(self) -> dict[str, object]:
        return {"action": "push_sideways", "object": self.object_id, "x": self.x, "y": self.y, "dx": self.dx}

    @staticmethod
    def from_dict(d: object, where: str = "suggestion") -> SidewaysPushSuggestion:
        m = _mapping(d, where)
        _check_keys(m, {"action", "object", "x", "y", "dx"}, where)
        return SidewaysPushSuggestion(object_id=_string(_field(m, "object", where), f"{where}.object"),
                                      x=_number(_field(m, "x", where), f"{where}.x"),
                                      y=_number(_field(m, "y", where), f"{where}.y"),
                                      dx=_number(_field(m, "dx", where), f"{where}.dx"))


@dataclass(frozen=True)
class WorldModelState:
    """Everything the reasoner concludes about the shelf, as one message."""

    objects: tuple[ObjectState, ...]
    rows: tuple[RowState, ...]
    done: bool
    suggestions: tuple[SidewaysPushSuggestion, ...]

    def to_dict(self) -> dict[str, object]:
        return {"objects": [o.to_dict() for o in self.objects], "rows": [r.to_dict() for r in self.rows],
                "done": self.done, "suggestions": [s.to_dict() for s in self.suggestions]}

    @staticmethod
    def from_dict(d: object, where: str = "world_model") -> WorldModelState:
        m = _mapping(d, where)
        _check_keys(m, {"objects", "rows", "done", "suggestions"}, where)

        def items(key: str) -> list[object]:
            v = _field(m, key, where)
            if not isinstance(v, list):
                raise MessageError(f"{where}.{key}: expected a list, got {type(v).__name__}")
            return v

        return WorldModelState(
            objects=tuple(ObjectState.from_dict(o, f"{where}.objects[{i}]") for i, o in enumerate(items("objects"))),
            rows=tuple(RowState.from_dict(r, f"{where}.rows[{i}]") for i, r in enumerate(items("rows"))),
            done=_boolean(_field(m, "done", where), f"{where}.done"),
            suggestions=tuple(SidewaysPushSuggestion.from_dict(x, f"{where}.suggestions[{i}]")
                              for i, x in enumerate(items("suggestions"))))


# --- the running system ----------------------------------------------------------------------------

@dataclass(frozen=True)
class JointEfforts:
    """One sample of the arm's joint efforts (Nm) while action ``action_id`` runs."""

    action_id: int
    seq: int
    t: float
    efforts: tuple[float, ...]

    @staticmethod
    def from_dict(d: object, where: str = "joint_efforts") -> JointEfforts:
        m = _mapping(d, where)
        _check_version(m, where)
        _check_keys(m, {"action_id", "seq", "t", "efforts"}, where)
        raw = _field(m, "efforts", where)
        if not isinstance(raw, list) or not raw:
            raise MessageError(f"{where}.efforts: expected a non-empty list of numbers, got {raw!r}")
        return JointEfforts(action_id=_integer(_field(m, "action_id", where), f"{where}.action_id"),
                            seq=_integer(_field(m, "seq", where), f"{where}.seq"),
                            t=_number(_field(m, "t", where), f"{where}.t"),
                            efforts=tuple(_number(v, f"{where}.efforts[{i}]") for i, v in enumerate(raw)))

    def to_dict(self) -> dict[str, object]:
        return {"type": "joint_efforts", "schema_version": SCHEMA_VERSION, "action_id": self.action_id,
                "seq": self.seq, "t": self.t, "efforts": list(self.efforts)}


@dataclass(frozen=True)
class BlockedEvent:
    """Haptics: action ``action_id`` met a block at sample ``seq`` (thesis Sec. 4.3.2)."""

    action_id: int
    seq: int
    t: float
    filtered: float
    threshold: float

    @staticmethod
    def from_dict(d: object, where: str = "blocked") -> BlockedEvent:
        m = _mapping(d, where)
        _check_version(m, where)
        _check_keys(m, {"action_id", "seq", "t", "filtered", "threshold"}, where)
        return BlockedEvent(action_id=_integer(_field(m, "action_id", where), f"{where}.action_id"),
                            seq=_integer(_field(m, "seq", where), f"{where}.seq"),
                            t=_number(_field(m, "t", where), f"{where}.t"),
                            filtered=_number(_field(m, "filtered", where), f"{where}.filtered"),
                            threshold=_number(_field(m, "threshold", where), f"{where}.threshold"))

    def to_dict(self) -> dict[str, object]:
        return {"type": "blocked", "schema_version": SCHEMA_VERSION, "action_id": self.action_id, "seq": self.seq,
                "t": self.t, "filtered": self.filtered, "threshold": self.threshold}


@dataclass(frozen=True)
class ServiceStats:
    """What a service has handled: messages accepted and rejected, per key."""

    service: str
    accepted: dict[str, int]
    rejected: dict[str, int]
    last_error: str = ""

    @staticmethod
    def from_dict(d: object, where: str = "service_stats") -> ServiceStats:
        m = _mapping(d, where)
        _check_version(m, where)
        _check_keys(m, {"service", "accepted", "rejected", "last_error"}, where)

        def counts(key: str) -> dict[str, int]:
            raw = _mapping(_field(m, key, where), f"{where}.{key}")
            return {str(k): _integer(v, f"{where}.{key}[{k!r}]") for k, v in raw.items()}

        last = m.get("last_error", "")
        if not isinstance(last, str):
            raise MessageError(f"{where}.last_error: expected a string, got {last!r}")
        return ServiceStats(service=_string(_field(m, "service", where), f"{where}.service"),
                            accepted=counts("accepted"), rejected=counts("rejected"), last_error=last)

    def to_dict(self) -> dict[str, object]:
        return {"type": "service_stats", "schema_version": SCHEMA_VERSION, "service": self.service,
                "accepted": dict(self.accepted), "rejected": dict(self.rejected), "last_error": self.last_error}


ArmAction: TypeAlias = Literal["observe", "place", "push", "push_sideways"]
ARM_ACTIONS: tuple[ArmAction, ...] = ("observe", "place", "push", "push_sideways")


@dataclass(frozen=True)
class ArmCommand:
    """What the planner asks the arm to do. ``observe`` only takes an image.

    ``row`` names the row of a place or push; (x, y) is where the action starts in the
    shelf frame (the front slot for a place, the pushed object's pose for a push).
    """

    action_id: int
    action: ArmAction
    row: int = 0
    x: float = 0.0
    y: float = 0.0
    distance: float = 0.0  # push
    dx: float = 0.0        # push_sideways

    @staticmethod
    def from_dict(d: object, where: str = "arm_command") -> ArmCommand:
        m = _mapping(d, where)
        _check_version(m, where)
        _check_keys(m, {"action_id", "action", "row", "x", "y", "distance", "dx"}, where)
        action = _field(m, "action", where)
        if action not in ARM_ACTIONS:
            raise MessageError(f"{where}.action: expected one of {', '.join(ARM_ACTIONS)}, got {action!r}")
        return ArmCommand(action_id=_integer(_field(m, "action_id", where), f"{where}.action_id"),
                          action=action,
                          row=_integer(m.get("row", 0), f"{where}.row"),
                          x=_number(m.get("x", 0.0), f"{where}.x"), y=_number(m.get("y", 0.0), f"{where}.y"),
                          distance=_number(m.get("distance", 0.0), f"{where}.distance", nonnegative=True),
                          dx=_number(m.get("dx", 0.0), f"{where}.dx"))

    def to_dict(self) -> dict[str, object]:
        return {"type": "arm_command", "schema_version": SCHEMA_VERSION, **asdict(self)}


@dataclass(frozen=True)
class ArmResult:
    """What the arm did: the action result the reasoner takes (None for ``observe``).

    ``decision_ms``: the time from the arm's previous result to this command reaching
    the arm (one process's clock: CLOCK_MONOTONIC is shared by the processes of a host).
    """

    action_id: int
    action: ArmAction
    row: int
    result: ActionResult | None
    decision_ms: float | None = None

    @property
    def blocked(self) -> bool:
        return isinstance(self.result, PushResult) and not self.result.success

    @staticmethod
    def from_dict(d: object, where: str = "arm_result") -> ArmResult:
        m = _mapping(d, where)
        _check_version(m, where)
        _check_keys(m, {"action_id", "action", "row", "result", "decision_ms"}, where)
        action = _field(m, "action", where)
        if action not in ARM_ACTIONS:
            raise MessageError(f"{where}.action: expected one of {', '.join(ARM_ACTIONS)}, got {action!r}")
        raw = m.get("result")
        decision = m.get("decision_ms")
        return ArmResult(action_id=_integer(_field(m, "action_id", where), f"{where}.action_id"),
                         action=action,
                         row=_integer(_field(m, "row", where), f"{where}.row"),
                         result=None if raw is None else action_from_dict(raw, f"{where}.result"),
                         decision_ms=None if decision is None else _number(decision, f"{where}.decision_ms",
                                                                            nonnegative=True))

    def to_dict(self) -> dict[str, object]:
        return {"type": "arm_result", "schema_version": SCHEMA_VERSION, "action_id": self.action_id,
                "action": self.action, "row": self.row,
                "result": None if self.result is None else self.result.to_dict(), "decision_ms": self.decision_ms}


@dataclass(frozen=True)
class CameraFrame:
    """A grey camera image (row-major uint8 bytes) with its pinhole intrinsics."""

    action_id: int
    t: float
    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float
    pixels: bytes

    @staticmethod
    def from_dict(d: object, where: str = "camera_frame") -> CameraFrame:
        m = _mapping(d, where)
        _check_version(m, where)
        _check_keys(m, {"action_id", "t", "width", "height", "fx", "fy", "cx", "cy", "pixels"}, where)
        w = _integer(_field(m, "width", where), f"{where}.width", minimum=1)
        h = _integer(_field(m, "height", where), f"{where}.height", minimum=1)
        pixels = _field(m, "pixels", where)
        if not isinstance(pixels, bytes) or len(pixels) != w * h:
            raise MessageError(f"{where}.pixels: expected {w * h} bytes of a {w}x{h} grey image, got "
                               f"{len(pixels) if isinstance(pixels, bytes) else type(pixels).__name__}")
        return CameraFrame(action_id=_integer(_field(m, "action_id", where), f"{where}.action_id"),
                           t=_number(_field(m, "t", where), f"{where}.t"), width=w, height=h,
                           fx=_number(_field(m, "fx", where), f"{where}.fx", positive=True),
                           fy=_number(_field(m, "fy", where), f"{where}.fy", positive=True),
                           cx=_number(_field(m, "cx", where), f"{where}.cx"),
                           cy=_number(_field(m, "cy", where), f"{where}.cy"), pixels=pixels)

    def to_dict(self) -> dict[str, object]:
        return {"type": "camera_frame", "schema_version": SCHEMA_VERSION, **asdict(self)}


@dataclass(frozen=True)
class HapticVerdict:
    """Haptics' answer to one effort sample: the filtered signal, its threshold, blocked or not."""

    action_id: int
    seq: int
    effort: float
    filtered: float
    threshold: float | None
    blocked: bool

    @staticmethod
    def from_dict(d: object, where: str = "haptic_verdict") -> HapticVerdict:
        m = _mapping(d, where)
        _check_version(m, where)
        _check_keys(m, {"action_id", "seq", "effort", "filtered", "threshold", "blocked"}, where)
        thr = m.get("threshold")
        return HapticVerdict(action_id=_integer(_field(m, "action_id", where), f"{where}.action_id"),
                             seq=_integer(_field(m, "seq", where), f"{where}.seq"),
                             effort=_number(_field(m, "effort", where), f"{where}.effort"),
                             filtered=_number(_field(m, "filtered", where), f"{where}.filtered"),
                             threshold=None if thr is None else _number(thr, f"{where}.threshold"),
                             blocked=_boolean(_field(m, "blocked", where), f"{where}.blocked"))

    def to_dict(self) -> dict[str, object]:
        return {"type": "haptic_verdict", "schema_version": SCHEMA_VERSION, **asdict(self)}


@dataclass(frozen=True)
class ReasonerState:
    """The reasoner's world model, and how far it has got: the last action result and the
    last observation it applied (by action id; -1 for none)."""

    applied_action: int
    observed_after: int
    state: WorldModelState
    errors: int = 0

    @staticmethod
    def from_dict(d: object, where: str = "reasoner_state") -> ReasonerState:
        m = _mapping(d, where)
        _check_version(m, where)
        _check_keys(m, {"applied_action", "observed_after", "state", "errors"}, where)
        def action_id(key: str) -> int:
            return _integer(_field(m, key, where), f"{where}.{key}", minimum=-1)

        return ReasonerState(applied_action=action_id("applied_action"), observed_after=action_id("observed_after"),
                             state=WorldModelState.from_dict(_field(m, "state", where), f"{where}.state"),
                             errors=_integer(m.get("errors", 0), f"{where}.errors"))

    def to_dict(self) -> dict[str, object]:
        return {"type": "reasoner_state", "schema_version": SCHEMA_VERSION, "applied_action": self.applied_action,
                "observed_after": self.observed_after, "state": self.state.to_dict(), "errors": self.errors}


@dataclass(frozen=True)
class PushTruth:
    """What the simulation knows of one push: whether the world blocked it (None: only just,
    at the very end of the push, so that either verdict is right), whether the arm stopped it
    as blocked, and the time from the block's contact to the stop (ms; None when the world
    did not block it)."""

    should_block: bool | None
    blocked: bool
    contact_to_stop_ms: float | None

    @staticmethod
    def from_dict(d: object, where: str = "push_truth") -> PushTruth:
        m = _mapping(d, where)
        _check_keys(m, {"should_block", "blocked", "contact_to_stop_ms"}, where)
        c = m.get("contact_to_stop_ms")
        sb = _field(m, "should_block", where)
        return PushTruth(should_block=None if sb is None else _boolean(sb, f"{where}.should_block"),
                         blocked=_boolean(_field(m, "blocked", where), f"{where}.blocked"),
                         contact_to_stop_ms=None if c is None else _number(c, f"{where}.contact_to_stop_ms"))

    def to_dict(self) -> dict[str, object]:
        return asdict(self)


@dataclass(frozen=True)
class GroundTruth:
    """The world as it is (simulation only): object centres and objects per row; the
    simulated time and the pushes so far (where the world records them)."""

    objects: tuple[tuple[float, float], ...]
    row_counts: tuple[int, ...]
    full: bool
    sim_time: float = 0.0
    pushes: tuple[PushTruth, ...] = ()

    @staticmethod
    def from_dict(d: object, where: str = "ground_truth") -> GroundTruth:
        m = _mapping(d, where)
        _check_version(m, where)
        _check_keys(m, {"objects", "row_counts", "full", "sim_time", "pushes"}, where)
        objs = _field(m, "objects", where)
        counts = _field(m, "row_counts", where)
        pushes = m.get("pushes", [])
        if not isinstance(objs, list) or not isinstance(counts, list) or not isinstance(pushes, list):
            raise MessageError(f"{where}: objects, row_counts and pushes must be lists")
        return GroundTruth(objects=tuple((_number(o[0], f"{where}.objects[{i}][0]"),
                                          _number(o[1], f"{where}.objects[{i}][1]")) for i, o in enumerate(objs)),
                           row_counts=tuple(_integer(c, f"{where}.row_counts[{i}]") for i, c in enumerate(counts)),
                           full=_boolean(_field(m, "full", where), f"{where}.full"),
                           sim_time=_number(m.get("sim_time", 0.0), f"{where}.sim_time", nonnegative=True),
                           pushes=tuple(PushTruth.from_dict(p, f"{where}.pushes[{i}]") for i, p in enumerate(pushes)))

    def to_dict(self) -> dict[str, object]:
        return {"type": "ground_truth", "schema_version": SCHEMA_VERSION, "objects": [list(o) for o in self.objects],
                "row_counts": list(self.row_counts), "full": self.full, "sim_time": self.sim_time,
                "pushes": [p.to_dict() for p in self.pushes]}


@dataclass(frozen=True)
class EpisodeReset:
    """Starts a new episode on a running stack: the arm builds a new world (the thesis
    generator with ``seed``, or the SPEC ``initial``), the reasoner an empty world model."""

    episode: int
    seed: int
    initial: str | None = None

    @staticmethod
    def from_dict(d: object, where: str = "episode_reset") -> EpisodeReset:
        m = _mapping(d, where)
        _check_version(m, where)
        _check_keys(m, {"episode", "seed", "initial"}, where)
        initial = m.get("initial")
        return EpisodeReset(episode=_integer(_field(m, "episode", where), f"{where}.episode"),
                            seed=_integer(_field(m, "seed", where), f"{where}.seed"),
                            initial=None if initial is None else _string(initial, f"{where}.initial"))

    def to_dict(self) -> dict[str, object]:
        return {"type": "episode_reset", "schema_version": SCHEMA_VERSION, **asdict(self)}
