"""The mutation run's own parts (bench/bench_mutations.py): its hand mutants still name lines that
exist (a refactor that moves one fails here, not at the next run), and a mutant leaves its file
exactly as it found it."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from bench import bench_mutations as bm

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.parametrize("m", bm.MUTANTS, ids=lambda m: f"{m.path}: {m.claim}")
def test_each_hand_mutant_changes_a_line_that_is_there(m: bm.Mutant) -> None:
    source = (ROOT / m.path).read_text(encoding="utf-8")
    assert source.count(m.old) >= 1, f"{m.path} no longer has {m.old!r}"
    assert m.old != m.new
    for test in m.tests:
        assert (ROOT / test).is_file(), f"{test} (named by the mutant of {m.path}) does not exist"


def test_every_explained_survivor_names_a_file_of_the_run() -> None:
    for path, operator, line, *_ in bm.EXPLAINED:
        assert any(path.startswith(p + "/") for p in bm.PACKAGES), path
        assert line and operator and line in (ROOT / path).read_text(encoding="utf-8"), (path, line)


def test_a_mutant_leaves_the_bytes_and_the_time_stamp_as_they_were(tmp_path: Path) -> None:
    f = tmp_path / "m.py"
    f.write_bytes(b"x = 1\r\n")  # CRLF: a text round trip would change it
    os.utime(f, ns=(1_000_000_000, 2_000_000_000))
    with bm.Mutated(f, "x = 2\n"):
        assert f.read_text() == "x = 2\n"
    assert f.read_bytes() == b"x = 1\r\n"
    assert f.stat().st_mtime_ns == 2_000_000_000  # else a mutant's .pyc could pass for the original's


def test_a_mutant_is_undone_when_its_tests_raise(tmp_path: Path) -> None:
    f = tmp_path / "m.py"
    f.write_text("x = 1\n")
    with pytest.raises(KeyboardInterrupt), bm.Mutated(f, "x = 2\n"):
        raise KeyboardInterrupt  # Ctrl-C during a mutant's tests
    assert f.read_text() == "x = 1\n"
