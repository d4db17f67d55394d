"""``syrepoe reasoner replay``: feeds an event log through the reasoner.

One JSON object per line (see README): a shelf first, then observations and action
results. A bad line is reported with its number and what is wrong; the rest of the
log is still processed.
"""

from __future__ import annotations

import json
from collections.abc import Iterable
from dataclasses import dataclass, field

from services.reasoner import DEFAULT_POSE_MARGIN
from services.reasoner.world_model import ReasonerError, WorldModel
from shared.messages import MessageError, ShelfSpec, WorldModelState, event_from_dict
from shared.shelves import KnowledgeBaseError, knowledge_base_shelf


@dataclass
class ReplayResult:
    """The world model after the log (None when no shelf was given) and the bad lines."""

    model: WorldModel | None
    errors: list[str] = field(default_factory=list)


def _shelf_by_name(d: dict[str, object], where: str) -> ShelfSpec:
    # {"type": "shelf", "name": N} alone names a knowledge-base shelf.
    name = d.get("name")
    if not isinstance(name, str):
        raise MessageError(f"{where}: a shelf given by name alone needs a string 'name'")
    return knowledge_base_shelf(name)


def replay(lines: Iterable[str], pose_margin: float = DEFAULT_POSE_MARGIN, source: str = "events") -> ReplayResult:
    """Applies each event line in order; returns the final model and the errors."""
    result = ReplayResult(model=None)
    for number, line in enumerate(lines, start=1):
        where = f"{source}:{number}"
        if not line.strip():
            continue
        try:
            raw = json.loads(line)
            if isinstance(raw, dict) and raw.get("type") == "shelf" and set(raw) <= {"type", "name", "schema_version"}:
                event: object = _shelf_by_name(raw, "shelf")
            else:
                event = event_from_dict(raw)
            if isinstance(event, ShelfSpec):
                result.model = WorldModel(event, pose_margin)
            elif result.model is None:
                raise MessageError("no shelf yet: the log must start with a shelf event")
            else:
                result.model.apply(event)  # type: ignore[arg-type]
        except json.JSONDecodeError as e:
            result.errors.append(f"{where}: not JSON: {e.msg} at column {e.colno}")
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
