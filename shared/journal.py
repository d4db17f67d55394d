"""Append-only journals of JSON lines, as the services keep them to survive a restart (the
reasoner's events, the arm's executed commands, the planner's episode): each line is flushed
as it is written (a crashed process loses none of them), a rewrite is atomic (a temporary
file renamed over the journal), and a last line cut short by a crash is dropped on reading."""

from __future__ import annotations

import os
from pathlib import Path
from typing import IO, Any

import msgspec


def rewrite(path: Path, first_line: bytes) -> None:
    """Replaces the journal at ``path`` by one line, atomically and durably."""
    tmp = path.with_name(path.name + ".tmp")
    with tmp.open("wb") as f:
        f.write(first_line + b"\n")
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def read_lines(path: Path, decoder: msgspec.json.Decoder[Any], what: str) -> list[Any]:
    """The journal's lines, decoded; ValueError naming the line (``what``: whose journal) if one
    is damaged. A last line without its newline was being written when the process died: it is
    cut off the file (so that the next line starts clean) and left out."""
    lines = path.read_bytes().split(b"\n")
    out = []
    for number, raw in enumerate(lines, start=1):
        if not raw.strip():
            continue
        try:
            out.append(decoder.decode(raw))
        except (msgspec.DecodeError, ValueError) as e:
            if number == len(lines):
                with path.open("r+b") as f:
                    f.truncate(sum(len(b) + 1 for b in lines[:-1]))
                break
            raise ValueError(f"{path}:{number}: not a line of {what} ({e})") from None
    return out


class Appender:
    """Appends lines to a journal, each flushed."""

    def __init__(self, path: Path) -> None:
        self._file: IO[bytes] = path.open("ab")

    def write(self, line: bytes) -> None:
        self._file.write(line + b"\n")
        self._file.flush()

    def close(self) -> None:
        self._file.close()
