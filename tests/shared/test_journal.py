"""The journals' common reading: a last line cut short by a crash is dropped; a damaged line
elsewhere ends what is read (the lines before it count, the file as it was is set aside and a
warning says so), so that a service goes on instead of failing at every restart."""

from __future__ import annotations

import logging
from pathlib import Path

import msgspec
import pytest

from syrepoe.shared.journal import LastOrder, read_lines
from syrepoe.shared.messages import EpisodeReset
from syrepoe.shared.shelves import grid_shelf


class Line(msgspec.Struct):
    n: int


DECODER = msgspec.json.Decoder(Line)


def test_a_last_line_cut_short_is_cut_off_the_file(tmp_path: Path) -> None:
    path = tmp_path / "j"
    path.write_bytes(b'{"n": 1}\n{"n": 2}\n{"n"')
    assert read_lines(path, DECODER, "a test journal") == [Line(1), Line(2)]
    assert path.read_bytes() == b'{"n": 1}\n{"n": 2}\n'  # the next line starts clean
    assert not (tmp_path / "j.damaged").exists()


def test_a_damaged_line_ends_the_journal_there_and_is_said(tmp_path: Path, caplog: pytest.LogCaptureFixture) -> None:
    path = tmp_path / "j"
    damaged = b'{"n": 1}\n{"n": 2}\nnonsense\n{"n": 4}\n'
    path.write_bytes(damaged)
    with caplog.at_level(logging.WARNING, "syrepoe.journal"):
        assert read_lines(path, DECODER, "a test journal") == [Line(1), Line(2)]
    assert path.read_bytes() == b'{"n": 1}\n{"n": 2}\n'
    assert (tmp_path / "j.damaged").read_bytes() == damaged  # nothing lost: set aside whole
    assert "j:3: not a line of a test journal" in caplog.text and "j.damaged" in caplog.text


def test_the_last_work_order_is_kept(tmp_path: Path) -> None:
    journal = LastOrder(tmp_path / "perception.journal")
    assert journal.read() is None
    first, second = EpisodeReset(0, 1, None, grid_shelf(2, 3)), EpisodeReset(1, 2, None, grid_shelf(4, 6))
    journal.write(first)
    journal.write(second)
    assert LastOrder(tmp_path / "perception.journal").read() == second
    (tmp_path / "perception.journal").write_bytes(b"garbage\n")
    assert LastOrder(tmp_path / "perception.journal").read() is None  # said, and the service starts without one
