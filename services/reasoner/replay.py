"""``syrepoe reasoner replay``: feeds an event log through the reasoner.

One JSON object per line (see README): a shelf first, then observations and action
results. A reasoner's journal (:mod:`syrepoe.services.reasoner.journal`) is such a log too: its
action results are ``arm_result`` lines (with their action id), and it may start with a
``world_model`` snapshot instead of a shelf. A bad line is reported with its number and
what is wrong, and changes nothing (an event is applied whole or not at all); the rest of
the log is still processed. The log is read a line at a time, within
:class:`~syrepoe.services.reasoner.world_model.InputLimits`.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field
from typing import BinaryIO

from syrepoe.services.reasoner import DEFAULT_POSE_MARGIN
from syrepoe.services.reasoner.world_model import DEFAULT_LIMITS, InputLimits, ReasonerError, WorldModel
from syrepoe.shared.messages import (
    ActionResult,
    ArmResult,
    Count,
    Finite,
    MessageError,
    Observation,
    ShelfSpec,
    Typed,
    WorldModelState,
    event_from_dict,
)
from syrepoe.shared.shelves import KnowledgeBaseError, knowledge_base_shelf


class WorldModelSnapshot(Typed, frozen=True, tag="world_model"):
    """A journal's compacted start: the shelf, the model's facts (Prolog text of
    ``reasoner:model_facts/1``), the last action applied and observed after, the latest time."""

    shelf: ShelfSpec
    facts: str
    applied: int
    observed: int
    t: Finite | None = None
    events: Count = 0  # events applied since the shelf's model was started


@dataclass
class ReplayResult:
    """The world model after the log (None when no shelf was given) and the bad lines."""

    model: WorldModel | None
    errors: list[str] = field(default_factory=list)
    applied: int = -1   # the last action id of an arm_result line (a journal's)
    observed: int = -1  # the last action id an observation followed
    events: int = 0     # events applied since the model was started (a snapshot counts its own)


Applied = Callable[[ReplayResult, ArmResult | Observation | ActionResult], None]
"""Told of each event a replay applied: the result so far (its model as it is then) and the event."""


def _shelf_by_name(d: dict[str, object], where: str) -> ShelfSpec:
    # {"type": "shelf", "name": N} alone names a knowledge-base shelf.
    name = d.get("name")
    if not isinstance(name, str):
        raise MessageError(f"{where}: a shelf given by name alone needs a string 'name'")
    return knowledge_base_shelf(name)


def replay(lines: Iterable[str], pose_margin: float = DEFAULT_POSE_MARGIN, source: str = "events",
           limits: InputLimits = DEFAULT_LIMITS) -> ReplayResult:
    """Applies each event line in order; returns the final model and the errors."""
    return _replay(((n, line, None) for n, line in enumerate(lines, start=1)), pose_margin, source, limits)


def replay_stream(stream: BinaryIO, pose_margin: float = DEFAULT_POSE_MARGIN, source: str = "events",
                  limits: InputLimits = DEFAULT_LIMITS,
                  each: Applied | None = None) -> ReplayResult:
    """:func:`replay` of a byte stream, read a line at a time (a log of any size in bounded memory):
    a line longer than ``limits.max_line`` or not UTF-8 is an error of its own. ``each(result,
    event)``: called after every observation and action result applied (the model as it is then)."""
    return _replay(_read_lines(stream, limits.max_line), pose_margin, source, limits, each)


def _read_lines(stream: BinaryIO, max_line: int) -> Iterator[tuple[int, str | None, str | None]]:
    """(line number, text, None) or (line number, None, what is wrong with it), as they come."""
    number = 0
    while line := stream.readline(max_line + 1):
        number += 1
        if len(line) > max_line and not line.endswith(b"\n"):
            while (rest := stream.readline(1 << 16)) and not rest.endswith(b"\n"):
                pass  # the rest of the line, skipped
            yield number, None, f"longer than {max_line} bytes (the limit of a line, --max-line)"
            continue
        try:
            yield number, line.decode("utf-8"), None
        except UnicodeDecodeError as e:
            yield number, None, f"not UTF-8 text (byte {e.start + 1} of the line)"


def _replay(lines: Iterable[tuple[int, str | None, str | None]], pose_margin: float, source: str,
            limits: InputLimits,
            each: Applied | None = None) -> ReplayResult:
    result = ReplayResult(model=None)
    for number, line, problem in lines:
        where = f"{source}:{number}"
        if line is None:
            result.errors.append(f"{where}: {problem}")
            continue
        if not line.strip():
            continue
        try:
            raw = json.loads(line)
            if isinstance(raw, dict) and raw.get("type") == "shelf" and set(raw) <= {"type", "name", "schema_version"}:
                event: object = _shelf_by_name(raw, "shelf")
            elif isinstance(raw, dict) and raw.get("type") == "arm_result":
                event = ArmResult.from_dict(raw)
            elif isinstance(raw, dict) and raw.get("type") == "world_model":
                event = WorldModelSnapshot.from_dict(raw)
            else:
                event = event_from_dict(raw)
            if isinstance(event, ShelfSpec):
                result.model = WorldModel(event, pose_margin, limits)
                result.applied, result.observed, result.events = -1, -1, 0
            elif isinstance(event, WorldModelSnapshot):
                result.model = WorldModel(event.shelf, pose_margin, limits)
                result.model.restore(event.facts, event.t)
                result.applied, result.observed, result.events = event.applied, event.observed, event.events
            elif result.model is None:
                raise MessageError("no shelf yet: the log must start with a shelf event")
            elif isinstance(event, ArmResult):  # a journal's: the result with its action id
                if event.result is not None:
                    result.model.apply_action(event.result)
                result.applied = max(result.applied, event.action_id)
                result.events += 1
                if each is not None:
                    each(result, event)
            else:
                result.model.apply(event)  # type: ignore[arg-type]  # a whole event or none of it
                if isinstance(event, Observation) and event.action_id is not None:
                    result.observed = max(result.observed, event.action_id)
                result.events += 1
                if each is not None:
                    each(result, event)  # type: ignore[arg-type]  # an observation or an action result
        except json.JSONDecodeError as e:
            result.errors.append(f"{where}: not JSON: {e.msg} at column {e.colno}")
        except RecursionError:
            result.errors.append(f"{where}: JSON nested too deeply")
        except (MessageError, KnowledgeBaseError, ReasonerError) as e:
            result.errors.append(f"{where}: {e}")
    return result


def format_table(shelf: ShelfSpec, state: WorldModelState) -> str:
    """The world model as a readable text table."""
    yes_no = {True: "yes", False: "no", None: "unknown"}
    out = [f"shelf {shelf.name}: {shelf.rows} rows x {shelf.row_capacity}, capacity {shelf.capacity}, "
           f"object type {shelf.object_type.name}; done: {yes_no[state.done]}",
           f"objects ({len(state.objects)}):",
           f"  {'id':<12}{'x':>8}{'y':>8}  {'manipulable':<12}{'detection':<10}{'t':>8}"]
    for o in state.objects:
        out.append(f"  {o.id:<12}{o.x:8.3f}{o.y:8.3f}  {yes_no[o.manipulable]:<12}{o.detection:<10}{o.t:8.2f}")
    out.append("rows:")
    out.append(f"  {'row':<5}{'x':>8}{'count':>8}  {'front occupied':<16}{'front blocked':<14}")
    for r in state.rows:
        out.append(f"  {r.index:<5}{r.x:8.3f}{f'{r.count}/{r.capacity}':>8}  {yes_no[r.front_occupied]:<16}"
                   f"{yes_no[r.front_blocked]:<14}")
    if state.suggestions:
        out.append("suggestions:")
        out.extend(f"  push_sideways {s.object_id} at ({s.x:.3f}, {s.y:.3f}) by dx={s.dx:+.3f}"
                   for s in state.suggestions)
    else:
        out.append("suggestions: none")
    return "\n".join(out)
