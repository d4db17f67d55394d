"""The world's own log of what the arm executed (``--journal FILE``): a restarted arm rebuilds
the very world it left, and answers a command it executed with the stored result.

One JSON line per event: ``world`` (the world an episode starts in: seed and SPEC, or a store
visit's shelf with the objects its customers left, and every store shelf as the robot left it), then
``executed`` per command, with its result and what haptics said during it (how many samples
each verdict call judged, whether it was blocked, whether haptics fell silent), written and
flushed before the result is published. The simulated worlds are deterministic: the same
start and the same calls with the same verdicts give the same world, bit for bit, so the
rebuild replays the log's commands with its verdicts (:class:`ScriptedHaptics`). A command
the arm was executing when it died is not in the log: in a simulated world it did not
happen, and it is executed when the planner sends it again.
"""

from __future__ import annotations

import logging
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import msgspec

from syrepoe.shared.journal import Appender, read_lines, rewrite
from syrepoe.shared.messages import XY, ArmCommand, ArmResult, Count, CustomerAction, Name, ShelfSpec

log = logging.getLogger("syrepoe.arm")


class ShelfLeft(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    """A store's shelf as the robot left it at its last visit: the objects and the world's clock."""

    objects: tuple[XY, ...]
    clock: float


class WorldStart(msgspec.Struct, frozen=True, tag_field="type", tag="world", forbid_unknown_fields=True):
    """The world an episode starts in: seed and SPEC, or (a store visit) the shelf, the objects the
    customers left and the clock; ``left``: every store shelf as the robot left it (the next visit
    to it goes on from there), ``customers``: what they did before this visit."""

    episode: Count
    seed: Count
    initial: Name | None = None
    shelf: ShelfSpec | None = None
    objects: tuple[XY, ...] | None = None
    start_time: float = 0.0
    left: dict[str, ShelfLeft] = {}
    customers: tuple[CustomerAction, ...] = ()
    visit: Count | None = None


class Executed(msgspec.Struct, frozen=True, tag_field="type", tag="executed", forbid_unknown_fields=True):
    """A command carried out: what haptics said during it, and the result that went out."""

    command: ArmCommand
    result: ArmResult
    heard: tuple[tuple[Count, bool], ...] = ()  # per verdict call: samples judged, blocked
    silent: bool = False                         # haptics fell silent (the push was stopped)


Line = WorldStart | Executed


@dataclass
class HapticsHeard:
    """What haptics said during one command (recorded live, replayed on a rebuild)."""

    heard: list[tuple[int, bool]] = field(default_factory=list)
    silent: bool = False


class ScriptedHaptics:
    """Haptics as the log says it answered: the verdict calls of a push, replayed."""

    def __init__(self, heard: HapticsHeard) -> None:
        self._answers: Iterator[tuple[int, bool]] = iter(heard.heard)
        self._silent = heard.silent
        self.heard = HapticsHeard()

    def judge(self, action_id: int, seq: int, samples: list[tuple[float, tuple[float, ...]]],
              batched: bool) -> tuple[int, bool]:
        """(samples judged, blocked) as the log has it; TimeoutError where haptics fell silent."""
        answer = next(self._answers, None)
        if answer is None:
            if self._silent:
                raise TimeoutError(f"haptics fell silent at sample {seq} of action {action_id} (as logged)")
            raise ValueError(f"the log has no more verdicts for action {action_id} at sample {seq}: "
                             "the world does not replay as it ran")
        self.heard.heard.append(answer)
        return answer


class ArmJournal:
    """The log at ``path`` (see the module docstring)."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self._out: Appender | None = None
        self._encoder = msgspec.json.Encoder()

    def start(self, world: WorldStart) -> None:
        """A new world (the start of a run, an episode reset): the log is that world alone."""
        self.close()
        rewrite(self.path, self._encoder.encode(world))
        self._out = Appender(self.path)

    def record(self, command: ArmCommand, result: ArmResult, heard: HapticsHeard) -> None:
        """Logs an executed command (flushed: the result may go out after this)."""
        assert self._out is not None, "start() or read() first"
        self._out.write(self._encoder.encode(Executed(command, result, tuple(heard.heard), heard.silent)))

    def read(self) -> tuple[WorldStart, list[Executed]] | None:
        """The world and the commands executed in it (None if there is no log, or none a world can
        be rebuilt from: the arm then starts afresh, and says so); the log is then open to go on. A
        last line cut short (the arm died while writing it) is dropped: its result never went out.
        A damaged line ends the log there (:func:`syrepoe.shared.journal.read_lines`): the world is
        the one of the commands before it (the planner sends the next one again)."""
        if not self.path.exists():
            return None
        start: WorldStart | None = None
        executed: list[Executed] = []
        for line in read_lines(self.path, msgspec.json.Decoder(Line), "an arm's journal"):
            if isinstance(line, WorldStart):
                start, executed = line, []
            elif start is None:
                break  # a command before any world: nothing after it can be replayed
            else:
                executed.append(line)
        if start is None:
            log.warning("%s: no world to rebuild in it: the arm starts afresh (its world from its options)",
                        self.path)
            return None
        self._out = Appender(self.path)
        return start, executed

    def close(self) -> None:
        if self._out is not None:
            self._out.close()
            self._out = None
