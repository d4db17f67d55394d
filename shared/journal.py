"""Append-only journals of JSON lines, as the services keep them to survive a restart (the
reasoner's events, the arm's executed commands, the planner's episode): each line is flushed
as it is written (a crashed process loses none of them), a rewrite is atomic (a temporary
file renamed over the journal), and a last line cut short by a crash is dropped on reading.
A damaged line elsewhere (a disk error, a hand edit) ends what is read: the lines before it
are the journal, the rest is set aside whole in ``<journal>.damaged`` and a warning says so:
a service goes on from the last good line instead of failing at every restart."""

from __future__ import annotations

import logging
import os
from pathlib import Path
from typing import IO, Any

import msgspec

from syrepoe.shared.messages import EpisodeReset

log = logging.getLogger("syrepoe.journal")


def rewrite(path: Path, first_line: bytes) -> None:
    """Replaces the journal at ``path`` by one line, atomically and durably."""
    tmp = path.with_name(path.name + ".tmp")
    with tmp.open("wb") as f:
        f.write(first_line + b"\n")
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def read_lines(path: Path, decoder: msgspec.json.Decoder[Any], what: str) -> list[Any]:
    """The journal's lines, decoded, up to the first damaged one (``what``: whose journal, for
    the warning). A last line without its newline was being written when the process died: it is
    cut off the file (so that the next line starts clean) and left out. A damaged line elsewhere:
    the file is copied whole to ``<path>.damaged``, cut before that line, and a warning names it."""
    data = path.read_bytes()
    lines = data.split(b"\n")
    out = []
    good = 0  # bytes of the lines read so far
    for number, raw in enumerate(lines, start=1):
        if raw.strip():
            try:
                out.append(decoder.decode(raw))
            except (msgspec.DecodeError, ValueError) as e:
                if number < len(lines):
                    aside = path.with_name(path.name + ".damaged")
                    aside.write_bytes(data)
                    log.warning("%s:%d: not a line of %s (%s): going on from the %d lines before it; the "
                                "journal as it was is in %s", path, number, what, e, len(out), aside)
                with path.open("r+b") as f:
                    f.truncate(good)
                break
        good += len(raw) + 1
    return out


class Appender:
    """Appends lines to a journal, each flushed."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self._file: IO[bytes] = path.open("ab")

    def write(self, line: bytes) -> None:
        """Appends ``line`` (OSError naming the journal if it cannot: a full disk)."""
        try:
            self._file.write(line + b"\n")
            self._file.flush()
        except OSError as e:
            raise OSError(e.errno, f"cannot write the journal ({e.strerror})", str(self.path)) from None

    def close(self) -> None:
        self._file.close()


class LastOrder:
    """The journal of a service whose state is its last work order (perception: the markers of
    the shelf's object type; haptics: where its signal is recorded): written before the order is
    confirmed, read at a restart, so that a service restarted mid-episode works on the episode's
    shelf without the order being sent again."""

    def __init__(self, path: Path) -> None:
        self.path = path

    def read(self) -> EpisodeReset | None:
        """The last work order (None: there is none yet, or the line is damaged: said by :func:`read_lines`)."""
        if not self.path.exists():
            return None
        orders = read_lines(self.path, msgspec.json.Decoder(EpisodeReset), "a work-order journal")
        return orders[-1] if orders else None

    def write(self, order: EpisodeReset) -> None:
        """The journal is ``order`` alone (atomically replaced)."""
        rewrite(self.path, msgspec.json.encode(order))
