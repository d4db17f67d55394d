"""A run's edges, as a new user meets them: a log folder another run holds, a disk that is
read-only, full at the start or filling up during the run (one line naming the folder and the
reason), and reports that stream as each episode ends (Ctrl-C keeps every finished one)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest

from syrepoe.processes import make_log_dir

ROOT = Path(__file__).resolve().parents[2]
SYREPOE = [sys.executable, "-m", "syrepoe.cli"]
EPISODE = ["episode", "--random", "--rows", "2", "--depth", "3", "--world", "kinematic", "--no-record"]


def _error_lines(err: str) -> list[str]:
    return [ln for ln in err.splitlines() if ln.startswith("error:")]


@pytest.fixture
def small_disk(tmp_path: Path, request: pytest.FixtureRequest) -> Iterator[Path]:
    """A tmpfs of the size (and options) the test's parameter says, mounted for the test alone."""
    options = request.param
    where = tmp_path / "disk"
    where.mkdir()
    subprocess.run(["mount", "-t", "tmpfs", "-o", options, "tmpfs", str(where)], check=True)
    try:
        yield where
    finally:
        subprocess.run(["umount", "-l", str(where)], check=True)


def test_a_log_folder_another_run_holds_is_refused_and_left_alone(tmp_path: Path) -> None:
    # a second run in the same folder silently wiped the first one's journals, database and logs
    logs = make_log_dir(tmp_path / "logs")  # held by this process, as a running launcher holds it
    (logs / "planner.journal").write_text("the first run's\n")
    kb = tmp_path / "store.ttl"
    subprocess.run([*SYREPOE, "store", "import", str(ROOT / "examples/store/planogram.csv"), "--out", str(kb)],
                   cwd=ROOT, check=True, capture_output=True)
    for command in (EPISODE, ["store", "run", "--store", str(kb)]):
        p = subprocess.run([*SYREPOE, *command, "--log-dir", str(logs)], cwd=ROOT, capture_output=True, text=True,
                           timeout=60, check=False)
        assert p.returncode == 2, p.stderr
        assert _error_lines(p.stderr) == [f"error: --log-dir {logs}: in use by another run (pid {os.getpid()}): "
                                          "wait for it to end, or give another --log-dir"]
    assert (logs / "planner.journal").read_text() == "the first run's\n"


@pytest.mark.parametrize("small_disk", ["ro,size=1m"], indirect=True)
def test_a_read_only_log_folder_is_one_line(small_disk: Path) -> None:
    p = subprocess.run([*SYREPOE, *EPISODE, "--log-dir", str(small_disk)], cwd=ROOT, capture_output=True, text=True,
                       timeout=60, check=False)
    assert p.returncode == 2 and _error_lines(p.stderr) == [
        f"error: --log-dir {small_disk}: cannot write in it (Read-only file system)"], p.stderr
    assert "Traceback" not in p.stderr


@pytest.mark.parametrize("small_disk", ["size=4m"], indirect=True)
def test_a_disk_too_full_for_a_run_is_refused_before_it_starts(small_disk: Path) -> None:
    p = subprocess.run([*SYREPOE, *EPISODE, "--log-dir", str(small_disk / "run")], cwd=ROOT, capture_output=True,
                       text=True, timeout=60, check=False)
    assert p.returncode == 2, p.stderr
    (line,) = _error_lines(p.stderr)
    assert line.startswith(f"error: --log-dir {small_disk / 'run'}: only 4.2 MB free on its disk") and "20 MB" in line


@pytest.mark.parametrize("small_disk", ["size=21m"], indirect=True)
def test_a_disk_that_fills_during_a_run_is_named_in_one_line(small_disk: Path) -> None:
    run = subprocess.Popen([*SYREPOE, *EPISODE, "--episodes", "500", "--json", "--log-dir", str(small_disk / "run")],
                           cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert run.stdout is not None
        first = json.loads(run.stdout.readline())  # the first episode's report: the run is under way
        with (small_disk / "filler").open("wb") as f:  # another writer fills the disk
            try:
                while True:
                    f.write(bytes(1 << 20))
                    f.flush()
            except OSError:
                pass
        out, err = run.communicate(timeout=180)
    finally:
        if run.poll() is None:
            run.kill()
            run.wait()
    assert first["success"] and run.returncode == 1
    (line,) = _error_lines(err)
    assert line.startswith(f"error: the disk of {small_disk / 'run'} is full"), err
    assert all(json.loads(x) for x in out.splitlines())  # what was reported stays whole


def test_reports_stream_and_ctrl_c_keeps_every_finished_one(tmp_path: Path) -> None:
    run = subprocess.Popen([*SYREPOE, *EPISODE, "--episodes", "1000", "--json", "--log-dir", str(tmp_path / "logs")],
                           cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert run.stdout is not None
        first = json.loads(run.stdout.readline())  # printed as the episode ended, the run going on
        assert run.poll() is None
        run.send_signal(signal.SIGINT)
        out, err = run.communicate(timeout=60)
    finally:
        if run.poll() is None:
            run.kill()
            run.wait()
    rest = [json.loads(x) for x in out.splitlines()]
    assert run.returncode == 130 and first["success"] and first["seed"] == 0
    assert [r["seed"] for r in rest] == list(range(1, 1 + len(rest)))  # nothing lost, nothing twice
    # not a terminal: one line of progress per episode on standard error
    assert "episode 1/1000: success (1 succeeded so far)" in err
    assert _error_lines(err) == ["error: stopped by Ctrl-C; every process of the run was stopped"]
