"""The world's own log of what the arm executed (``--journal FILE``): a restarted arm rebuilds
the very world it left, and answers a command it executed with the stored result.

One JSON line per event: ``world`` (the world an episode starts in: seed and SPEC), then
``executed`` per command, with its result and what haptics said during it (how many samples
each verdict call judged, whether it was blocked, whether haptics fell silent), written and
flushed before the result is published. The simulated worlds are deterministic: the same
start and the same calls with the same verdicts give the same world, bit for bit, so the
rebuild replays the log's commands with its verdicts (:class:`ScriptedHaptics`). A command
the arm was executing when it died is not in the log: in a simulated world it did not
happen, and it is executed when the planner sends it again.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO

import msgspec

from shared.messages import ArmCommand, ArmResult, Count, Name


class WorldStart(msgspec.Struct, frozen=True, tag_field="type", tag="world", forbid_unknown_fields=True):
    """The world an episode starts in."""

    episode: Count
    seed: Count
    initial: Name | None = None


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
        self._file: IO[bytes] | None = None
        self._encoder = msgspec.json.Encoder()

    def start(self, world: WorldStart) -> None:
        """A new world (the start of a run, an episode reset): the log is that world alone."""
        tmp = self.path.with_name(self.path.name + ".tmp")
        with tmp.open("wb") as f:
            f.write(self._encoder.encode(world) + b"\n")
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, self.path)
        self._open()

    def record(self, command: ArmCommand, result: ArmResult, heard: HapticsHeard) -> None:
        """Logs an executed command (flushed: the result may go out after this)."""
        assert self._file is not None, "start() or read() first"
        line = Executed(command, result, tuple(heard.heard), heard.silent)
        self._file.write(self._encoder.encode(line) + b"\n")
        self._file.flush()

    def read(self) -> tuple[WorldStart, list[Executed]] | None:
        """The world and the commands executed in it (None if there is no log yet); the log is then
        open to go on. ValueError naming the line if it is damaged; a last line cut short (the
        arm died while writing it) is dropped: its result never went out."""
        if not self.path.exists():
            return None
        decoder = msgspec.json.Decoder(Line)
        lines = self.path.read_bytes().split(b"\n")
        start: WorldStart | None = None
        executed: list[Executed] = []
        for number, raw in enumerate(lines, start=1):
            if not raw.strip():
                continue
            try:
                line = decoder.decode(raw)
            except msgspec.DecodeError as e:
                if number == len(lines):  # no newline after it: written in part; cut it off
                    with self.path.open("r+b") as f:
                        f.truncate(sum(len(b) + 1 for b in lines[:-1]))
                    break
                raise ValueError(f"{self.path}:{number}: not a line of an arm's journal ({e})") from None
            if isinstance(line, WorldStart):
                start, executed = line, []
            elif start is None:
                raise ValueError(f"{self.path}:{number}: a command before the world it was executed in")
            else:
                executed.append(line)
        if start is None:
            raise ValueError(f"{self.path}: no world in it")
        self._open()
        return start, executed

    def close(self) -> None:
        if self._file is not None:
            self._file.close()
            self._file = None

    def _open(self) -> None:
        self.close()
        self._file = self.path.open("ab")
