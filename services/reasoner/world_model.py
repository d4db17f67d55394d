"""The world model of the shelf currently worked on, reasoned over by the Prolog rules.

:class:`WorldModel` is a thin typed facade over ``rules/*.pl``: it validates input,
passes events to Prolog through janus, and turns the answers into message types.
It holds no copy of the logic. janus embeds one SWI-Prolog per process, so one
world model is live per process at a time (the thesis keeps only the shelf it
currently works on); a superseded instance refuses to be used.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal, cast

from syrepoe.services.reasoner import DEFAULT_POSE_MARGIN
from syrepoe.shared.config import DEFAULTS, POSE_MARGIN_MAX, ReasonerSettings, StackConfig
from syrepoe.shared.messages import (
    DETECTION_METHODS,
    ActionResult,
    Detection,
    DetectionMethod,
    Event,
    ObjectState,
    Observation,
    PlaceResult,
    PushResult,
    Reconciled,
    RowState,
    ShelfSpec,
    SidewaysPushResult,
    SidewaysPushSuggestion,
    WorldModelState,
)
from syrepoe.shared.prolog import janus

RULES = Path(__file__).with_name("rules") / "reasoner.pl"

Relation = Literal["right_of", "behind", "in_contact"]


class ReasonerError(ValueError):
    """An event the reasoner cannot apply; the world model is unchanged."""


@dataclass(frozen=True)
class InputLimits:
    """What one event may hold; beyond it the event is refused whole (the model unchanged).
    The rules' cost grows with the poses of an observation, and an absurd time would make
    every later event "earlier than the previous one"."""

    max_poses: int | None = DEFAULTS.reasoner.max_poses  # per observation; None: 4 x the shelf's capacity, >= 64
    max_time: float = DEFAULTS.reasoner.max_time  # s: an event's t is in [0, max_time]
    max_line: int = DEFAULTS.reasoner.max_line    # bytes per line of an event log (replay reads line by line)

    @classmethod
    def of(cls, settings: ReasonerSettings) -> InputLimits:
        """The limits of the reasoner's settings."""
        return cls(settings.max_poses, settings.max_time, settings.max_line)

    def poses_for(self, shelf: ShelfSpec) -> int:
        """The most poses an observation of ``shelf`` may hold."""
        return self.max_poses if self.max_poses is not None else max(64, 4 * shelf.capacity)


DEFAULT_LIMITS = InputLimits()


@dataclass(frozen=True)
class PoseFilter:
    """How seen poses update the beliefs (``rules/observation.pl``): ``mode`` kalman (a Gaussian per
    object) or last (the paper's rule); ``sight_noise``: a seen pose's standard deviation per axis
    at 1 m from the camera across the shelf (m; an observation's ``distances`` scale it, 1 m
    without them), ``sight_depth_noise`` the same into it (the line of sight: a marker's range
    is less certain);
    ``push_noise``: the standard deviation a push adds, a share of its distance; ``place_noise``:
    a placed object's (and a closed chain's objects') standard deviation per axis (m); ``threshold``: the
    least probability of existence a belief keeps; ``miss_rate``, ``spurious_rate``: the detector's."""

    mode: Literal["kalman", "last"] = DEFAULTS.reasoner.pose_filter
    sight_noise: float = DEFAULTS.reasoner.sight_noise / 1000.0
    sight_depth_noise: float = DEFAULTS.reasoner.depth_noise / 1000.0
    push_noise: float = DEFAULTS.reasoner.push_noise
    place_noise: float = DEFAULTS.reasoner.place_noise / 1000.0
    threshold: float = DEFAULTS.reasoner.existence_threshold
    miss_rate: float = DEFAULTS.arm.miss_rate
    spurious_rate: float = DEFAULTS.arm.spurious_rate

    @classmethod
    def of(cls, settings: StackConfig) -> PoseFilter:
        """The filter of the stack's settings: perception's own noise and the simulated sensing
        model's (``[arm]``, 0 on a real robot) together."""
        r, a = settings.reasoner, settings.arm
        return cls(r.pose_filter, math.hypot(r.sight_noise, a.pose_noise) / 1000.0,
                   math.hypot(r.depth_noise, a.pose_noise) / 1000.0, r.push_noise,
                   r.place_noise / 1000.0, r.existence_threshold, a.miss_rate, a.spurious_rate)


DEFAULT_FILTER = PoseFilter()
_filter = DEFAULT_FILTER


def use_pose_filter(pose_filter: PoseFilter) -> None:
    """The filter every world model of this process uses from now on (janus embeds one
    SWI-Prolog per process: the filter is the process's, as the model is)."""
    global _filter
    _filter = pose_filter


@dataclass(frozen=True)
class StoredObject:
    """An object with everything the model keeps about it (for snapshots)."""

    state: ObjectState
    asserted_manipulability: bool | None  # the evidence of the last push, if any
    detections: tuple[Detection, ...]


_generation = 0


def _bool_or_none(atom: str) -> bool | None:
    return {"true": True, "false": False, "unknown": None}[atom]


class WorldModel:
    """The reasoner's world model for one shelf."""

    def __init__(self, shelf: ShelfSpec, pose_margin: float = DEFAULT_POSE_MARGIN,
                 limits: InputLimits = DEFAULT_LIMITS) -> None:
        if not (isinstance(pose_margin, (int, float)) and math.isfinite(pose_margin)
                and 0 < pose_margin < POSE_MARGIN_MAX):
            raise ValueError(f"pose_margin must be a fraction in (0, {POSE_MARGIN_MAX}), got {pose_margin!r}")
        global _generation
        self._janus = janus()
        if not self._janus.query_once("current_predicate(reasoner:apply_push/5)")["truth"]:
            self._janus.consult(str(RULES))
        _generation += 1
        self._generation = _generation
        self.shelf = shelf
        self.pose_margin = float(pose_margin)
        self.limits = limits
        self.last_t: float | None = None
        ot = shelf.object_type
        self._call("reasoner:configure_shelf(W, D, C, G, Type, OW-OD-OH, M)",
                   W=shelf.width, D=shelf.depth, C=shelf.capacity, G=shelf.inter_row_distance,
                   Type=ot.name, OW=ot.width, OD=ot.depth, OH=ot.height, M=self.pose_margin)
        self.pose_filter = f = _filter
        self._call("reasoner:set_pose_filter(F, S, P, L, T, M, X)", F=f.mode, S=f.sight_noise, P=f.push_noise,
                   L=f.place_noise, T=f.threshold, M=f.miss_rate, X=f.spurious_rate)

    # --- Prolog calls -------------------------------------------------------------------

    def _call(self, goal: str, **inputs: Any) -> dict[str, Any]:
        if self._generation != _generation:
            raise RuntimeError("this WorldModel was superseded by a newer one: janus embeds one SWI-Prolog "
                               "per process, which holds one world model")
        try:
            answer: dict[str, Any] = self._janus.query_once(goal, inputs)
        except self._janus.PrologError as e:
            raise ReasonerError(str(e)) from None
        if not answer["truth"]:
            raise ReasonerError(f"the rules found no answer to {goal.split('(')[0]}")
        return answer

    # --- input checks ---------------------------------------------------------------------

    def _check_time(self, t: float, what: str) -> None:
        if not 0.0 <= t <= self.limits.max_time:
            raise ReasonerError(f"{what}: t={t} is outside 0..{self.limits.max_time:g} s")
        if self.last_t is not None and t < self.last_t:
            raise ReasonerError(f"{what}: t={t} is earlier than the previous event's t={self.last_t}")

    def _check_pose(self, x: float, y: float, what: str, slack: tuple[float, float] = (0.0, 0.0)) -> None:
        s, (sx, sy) = self.shelf, slack
        if not (-sx <= x <= s.width + sx and -sy <= y <= s.depth + sy):
            beyond = f", or up to {sx:g} x {sy:g} m beyond its edges" if slack != (0.0, 0.0) else ""
            raise ReasonerError(f"{what}: pose ({x}, {y}) is outside the shelf (0..{s.width} x 0..{s.depth} m"
                                f"{beyond})")

    # --- updates ----------------------------------------------------------------------------

    def apply(self, event: Event) -> None:
        """Applies an observation or an action result (a shelf starts a new model instead)."""
        if isinstance(event, Observation):
            self.observe(event)
        elif isinstance(event, (PushResult, PlaceResult, SidewaysPushResult)):
            self.apply_action(event)
        else:
            raise ReasonerError("a shelf event starts a new world model; it cannot be applied to one")

    def apply_action(self, a: ActionResult) -> None:
        """Paper Eq. (2)-(5) for pushes; a place adds an object; a sideways push moves one along x."""
        kind = type(a).__name__
        self._check_time(a.t, kind)
        self._check_pose(a.x, a.y, kind)
        if isinstance(a, PushResult):
            self._call("reasoner:apply_push(X, Y, D, S, M, T)", X=a.x, Y=a.y, D=a.distance,
                       S="true" if a.success else "false", M=0.0 if a.travel is None else a.travel, T=a.t)
        elif isinstance(a, PlaceResult):
            self._call("reasoner:apply_place(X, Y, S, T)", X=a.x, Y=a.y, S="true" if a.success else "false", T=a.t)
        else:
            self._check_pose(a.x + a.dx, a.y, f"{kind} target")
            self._call("reasoner:apply_sideways_push(X, Y, DX, S, T)", X=a.x, Y=a.y, DX=a.dx,
                       S="true" if a.success else "false", T=a.t)
        self.last_t = a.t

    def check_observation(self, o: Observation) -> None:
        """Raises ReasonerError if ``o`` has too many poses or one off the shelf by more than half an
        object (without applying it); :meth:`observe` takes a pose beyond an edge by less as on it."""
        most = self.limits.poses_for(self.shelf)
        if len(o.poses) > most:
            raise ReasonerError(f"observation: {len(o.poses)} poses, more than the {most} an observation of this "
                                "shelf may hold (InputLimits.max_poses)")
        # a seen pose is a measurement: a marker at the back seen from ~1 m may come out a few
        # millimetres beyond the shelf; up to half an object beyond an edge it is on that edge
        ot = self.shelf.object_type
        for i, (x, y) in enumerate(o.poses):
            self._check_pose(x, y, f"observation pose {i}", (ot.width / 2, ot.depth / 2))

    def observe(self, o: Observation) -> None:
        """Associates the seen poses with known objects, adds new ones, rejects unseen ones."""
        self._check_time(o.t, "observation")
        self.check_observation(o)
        f, w, d = self.pose_filter, self.shelf.width, self.shelf.depth
        sight, depth = f.sight_noise, f.sight_depth_noise
        distances = o.distances or (1.0,) * len(o.poses)  # without them: as if at 1 m
        self._call("reasoner:apply_observation(P, T)",
                   P=[[min(max(x, 0.0), w), min(max(y, 0.0), d), sight * r, depth * r]
                      for (x, y), r in zip(o.poses, distances, strict=True)], T=o.t)
        self.last_t = o.t

    # --- queries -------------------------------------------------------------------------------

    def stored_objects(self) -> list[StoredObject]:
        """Every object with its evidence and all its kept detections, by id."""
        rows = self._call("reasoner:world_state(L)")["L"]
        out = []
        for oid, x, y, m, method, t, asserted, dets, sx, sy, p in rows:
            state = ObjectState(id=oid, x=float(x), y=float(y), manipulable=_bool_or_none(m),
                                detection=_method(method), t=float(t), sigma=(float(sx), float(sy)),
                                existence=float(p))
            out.append(StoredObject(state=state, asserted_manipulability=_bool_or_none(asserted),
                                    detections=tuple(sorted((Detection(_method(dm), float(dt)) for dm, dt in dets),
                                                            key=lambda d: (d.t, d.method)))))
        return out

    def objects(self) -> list[ObjectState]:
        """The objects, ordered by row (x) and then from front to back."""
        return self._in_rows([s.state for s in self.stored_objects()])

    def _in_rows(self, objs: list[ObjectState]) -> list[ObjectState]:
        pitch = self.shelf.row_pitch
        return sorted(objs, key=lambda o: (min(self.shelf.rows - 1, max(0, math.floor(o.x / pitch))), o.y, o.id))

    def rows(self) -> list[RowState]:
        """The row abstraction for the planner, left to right."""
        return _rows(self._call("reasoner:rows(R)")["R"])

    def done(self) -> bool:
        """Thesis Eq. (3.1): full, or no action can change the shelf any more."""
        return bool(self._call("reasoner:done(B)")["B"] == "true")

    def suggestions(self) -> list[SidewaysPushSuggestion]:
        """Thesis Eq. (3.2): sideways pushes that bring objects onto a row."""
        return _suggestions(self._call("reasoner:suggestions(S)")["S"])

    def related(self, relation: Relation, object_id: str) -> list[str]:
        """Spatial queries: the objects right of / behind / in contact with ``object_id``."""
        if relation not in ("right_of", "behind", "in_contact"):
            raise ValueError(f"unknown relation {relation!r}: expected right_of, behind or in_contact")
        return cast(list[str], self._call("reasoner:relation(R, A, Bs)", R=relation, A=object_id)["Bs"])

    def state(self) -> WorldModelState:
        """The whole conclusion as one message (one Prolog call: it is on every decision's path)."""
        a = self._call("reasoner:state(O, R, B, S)")
        objs = [ObjectState(id=oid, x=float(x), y=float(y), manipulable=_bool_or_none(m), detection=_method(method),
                            t=float(t), sigma=(float(sx), float(sy)), existence=float(p))
                for oid, x, y, m, method, t, sx, sy, p in a["O"]]
        return WorldModelState(objects=tuple(self._in_rows(objs)), rows=tuple(_rows(a["R"])), done=a["B"] == "true",
                               suggestions=tuple(_suggestions(a["S"])))

    # --- store visits ----------------------------------------------------------------------------

    def begin_visit(self) -> None:
        """A store visit starts from this (loaded) model: every object is a remembered belief,
        which the visit's first observation confirms, revises, keeps or drops
        (``rules/interference.pl``; see :meth:`reconciliation`)."""
        self._call("reasoner:begin_visit")

    def reconciliation(self) -> list[Reconciled]:
        """What the visit's first observation did with each remembered belief, by object id
        (empty before it, or without :meth:`begin_visit`)."""
        return [Reconciled(object_id=o, verdict=v, reason=_REASONS[r].format(other=f))
                for o, v, r, f in self._call("reasoner:verdicts(L)")["L"]]

    # --- snapshots ------------------------------------------------------------------------------

    def facts(self) -> str:
        """The whole world model as Prolog text (the journal's snapshot): :meth:`restore` of it
        gives the same model exactly, object numbering included."""
        return str(self._call("reasoner:model_facts(T)")["T"])

    def restore(self, facts: str, last_t: float | None) -> None:
        """Replaces the world model with ``facts`` (from :meth:`facts`), whole or not at all;
        ``last_t``: the time of the latest event they include."""
        self._call("reasoner:restore_facts(T)", T=facts)
        self.last_t = last_t


    def load_objects(self, objects: list[StoredObject]) -> None:
        """Replaces the objects with ``objects`` (a snapshot's), keeping the shelf."""
        for s in objects:
            self._check_pose(s.state.x, s.state.y, f"snapshot object {s.state.id}")
        ot = self.shelf.object_type
        self._call("reasoner:configure_shelf(W, D, C, G, Type, OW-OD-OH, M)",
                   W=self.shelf.width, D=self.shelf.depth, C=self.shelf.capacity, G=self.shelf.inter_row_distance,
                   Type=ot.name, OW=ot.width, OD=ot.depth, OH=ot.height, M=self.pose_margin)
        for s in objects:
            asserted = {True: "true", False: "false", None: "unknown"}[s.asserted_manipulability]
            sx, sy = s.state.sigma if s.state.sigma is not None else (-1.0, -1.0)
            self._call("reasoner:load_object(I, X, Y, A, Ds, SX, SY, P)", I=s.state.id, X=s.state.x, Y=s.state.y,
                       A=asserted, Ds=[[d.method, d.t] for d in s.detections], SX=sx, SY=sy, P=s.state.existence)
        self._call("reasoner:finish_load")
        times = [d.t for s in objects for d in s.detections]
        self.last_t = max(times) if times else None


_REASONS = {  # the rules of interference.pl, in words
    "unseen": "the view shows its place and it is not there: taken",
    "reached_into": "hidden behind {other}, which was put there since the last visit: a customer reached into "
                    "the lane",
    "conflict": "it intersects an object seen now",
    "seen": "seen where it was",
    "seen_elsewhere": "seen more than half the pose margin from where it was: the seen pose replaces it",
    "behind_remembered": "hidden behind {other}, which is still where it was: out of a customer's reach",
    "hidden": "hidden, and nothing contradicts it",
}


def _method(atom: str) -> DetectionMethod:
    if atom not in DETECTION_METHODS:
        raise ReasonerError(f"unknown detection method {atom!r} from the rules")
    return atom


def _rows(rows: list[list[Any]]) -> list[RowState]:
    return [RowState(index=i, x=float(x), count=n, capacity=c, front_occupied=occ == "true",
                     front_blocked=blk == "true") for i, x, n, c, occ, blk in rows]


def _suggestions(suggestions: list[list[Any]]) -> list[SidewaysPushSuggestion]:
    return [SidewaysPushSuggestion(object_id=o, x=float(x), y=float(y), dx=float(dx)) for o, x, y, dx in suggestions]
