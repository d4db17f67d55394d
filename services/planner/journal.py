"""The planner's journal (``--journal FILE``): a restarted planner goes on with the episode it was
driving, and its report keeps what happened before the restart.

One JSON line per event, flushed as written: an episode ``started`` (after the arm and the
reasoner confirmed its reset), each command ``sent`` (before it goes out), each result
``heard`` (what the report lists), an episode ``reported`` (its report was printed). On a
restart the episodes reported are not run again; the one started and not reported is
resumed: its last command is sent again (the arm executes an id at most once and answers a
repeated one with the stored result).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import msgspec

from syrepoe.shared.journal import Appender, read_lines
from syrepoe.shared.messages import ArmCommand, ArmResult, Count


class Started(msgspec.Struct, frozen=True, tag_field="type", tag="started", forbid_unknown_fields=True):
    episode: Count


class Sent(msgspec.Struct, frozen=True, tag_field="type", tag="sent", forbid_unknown_fields=True):
    command: ArmCommand


class Heard(msgspec.Struct, frozen=True, tag_field="type", tag="heard", forbid_unknown_fields=True):
    result: ArmResult


class Reported(msgspec.Struct, frozen=True, tag_field="type", tag="reported", forbid_unknown_fields=True):
    episode: Count
    success: bool


Line = Started | Sent | Heard | Reported


@dataclass
class Resume:
    """Where a restarted planner goes on: the episodes reported (with their success), and the one
    under way with its last command and the results heard so far."""

    reported: dict[int, bool] = field(default_factory=dict)
    episode: int | None = None
    last_sent: ArmCommand | None = None
    heard: list[ArmResult] = field(default_factory=list)


class PlannerJournal:
    """The journal at ``path`` (see the module docstring)."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self._encoder = msgspec.json.Encoder()
        self._out: Appender | None = None

    def read(self) -> Resume:
        """What the journal says (nothing, if there is none yet); then it is open to go on.
        ValueError naming the line if it is damaged (a last line cut short is dropped)."""
        resume = Resume()
        if self.path.exists():
            for line in read_lines(self.path, msgspec.json.Decoder(Line), "a planner's journal"):
                if isinstance(line, Started):
                    resume.episode, resume.last_sent, resume.heard = line.episode, None, []
                elif isinstance(line, Sent):
                    resume.last_sent = line.command
                elif isinstance(line, Heard):
                    resume.heard.append(line.result)
                else:
                    resume.reported[line.episode] = line.success
                    resume.episode, resume.last_sent, resume.heard = None, None, []
        self._out = Appender(self.path)
        return resume

    def write(self, line: Line) -> None:
        """Appends ``line``, flushed."""
        assert self._out is not None, "read() first"
        self._out.write(self._encoder.encode(line))

    def close(self) -> None:
        if self._out is not None:
            self._out.close()
            self._out = None
