"""The reasoner's journal: every event it applied, so that a restarted reasoner has the same
world model (``--journal FILE``).

The journal is an event log in the replay format (``syrepoe reasoner replay FILE`` gives the
live model): the shelf first, then each action result (as the arm's ``arm_result``, which
carries the action id) and each observation (with the action id it follows), in the order
they were applied, each line flushed before the state it leads to is published. Every
``snapshot_every`` events the journal is compacted: it is rewritten as one ``world_model``
line (the model's Prolog facts, exact) that later events follow, so that the time to
rebuild stays bounded. A rewrite goes to a temporary file renamed over the journal: a
crash at any moment leaves the old journal or the new one, whole.
"""

from __future__ import annotations

import json
import logging
from dataclasses import dataclass
from pathlib import Path

from syrepoe.services.reasoner import DEFAULT_POSE_MARGIN
from syrepoe.services.reasoner.replay import WorldModelSnapshot, replay_stream
from syrepoe.services.reasoner.world_model import DEFAULT_LIMITS, InputLimits, WorldModel
from syrepoe.shared.config import DEFAULTS
from syrepoe.shared.journal import Appender, rewrite
from syrepoe.shared.messages import ArmResult, Observation, ShelfSpec

log = logging.getLogger("syrepoe.reasoner.journal")


@dataclass
class Recovered:
    """What a journal rebuilds: the model, the last action applied and observed after, the
    latest event time, the events in it, and the lines it could not apply (they are reported)."""

    model: WorldModel
    applied: int
    observed: int
    last_t: float
    events: int
    errors: list[str]


class Journal:
    """The append-only journal at ``path`` (see the module docstring)."""

    def __init__(self, path: Path, snapshot_every: int = DEFAULTS.reasoner.snapshot_every) -> None:
        if snapshot_every < 1:
            raise ValueError(f"snapshot_every must be at least 1, got {snapshot_every}")
        self.path, self.snapshot_every = path, snapshot_every
        self._file: Appender | None = None
        self._since_snapshot = 0

    def start(self, shelf: ShelfSpec) -> None:
        """A new model (a start or an episode reset): the journal is the shelf alone."""
        self._rewrite(_line(shelf.to_dict()))

    def append(self, event: ArmResult | Observation) -> None:
        """Journals an applied event (flushed: a crash after this keeps it)."""
        assert self._file is not None, "start() or recover() first"
        self._file.write(_line(event.to_dict()).encode("utf-8"))
        self._since_snapshot += 1

    def due(self) -> bool:
        """True when the journal should be compacted (:meth:`snapshot`)."""
        return self._since_snapshot >= self.snapshot_every

    def snapshot(self, model: WorldModel, applied: int, observed: int, last_t: float | None) -> None:
        """Rewrites the journal as one snapshot of ``model``."""
        s = WorldModelSnapshot(model.shelf, model.facts(), applied, observed, last_t)
        self._rewrite(_line(s.to_dict()))
        log.info("journal compacted to a snapshot at action %d", applied)

    def recover(self, pose_margin: float = DEFAULT_POSE_MARGIN, limits: InputLimits = DEFAULT_LIMITS,
                shelf: ShelfSpec | None = None) -> Recovered | None:
        """The model the journal holds (None if there is no journal yet), and the journal opened
        to go on. ValueError if it is of another shelf than ``shelf`` or holds no shelf."""
        if not self.path.exists():
            return None
        with self.path.open("rb") as f:
            result = replay_stream(f, pose_margin, source=str(self.path), limits=limits)
        if result.model is None:
            raise ValueError(f"journal {self.path}: no shelf in it ({'; '.join(result.errors) or 'empty'})")
        if shelf is not None and result.model.shelf != shelf:
            raise ValueError(f"journal {self.path}: it is of another shelf ({result.model.shelf.rows} rows x "
                             f"{result.model.shelf.row_capacity}); move it away to start afresh")
        self._open()
        self._since_snapshot = result.events
        return Recovered(result.model, result.applied, result.observed, result.model.last_t or 0.0,
                         result.events, result.errors)

    def close(self) -> None:
        if self._file is not None:
            self._file.close()
            self._file = None

    def _open(self) -> None:
        self.close()
        self._file = Appender(self.path)

    def _rewrite(self, first_line: str) -> None:
        self.close()
        rewrite(self.path, first_line.encode("utf-8"))
        self._since_snapshot = 0
        self._open()


def _line(d: dict[str, object]) -> str:
    # exact floats (repr's shortest round-trip form), not jsonout's rounded ones: a journal
    # must give back the very model
    return json.dumps(d, allow_nan=False)
