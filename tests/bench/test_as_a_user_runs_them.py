"""The benchmarks as a user runs them (the README's command lines): a relative path works, a
configuration that solves nothing is warned about, Ctrl-C ends a benchmark with one line, and
the figures go where asked, never over the shipped ones by default."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
from pathlib import Path

from bench import plots

ROOT = Path(__file__).resolve().parents[2]
PDDL = ROOT / "tests/planning/pddl"


def test_bench_ipc_takes_a_relative_path_as_the_readme_shows(tmp_path: Path) -> None:
    # before: `--ipc out/ipc` failed every run (each runs in a temporary folder) and said 0 solved
    ipc = tmp_path / "ipc" / "gripper98"
    ipc.mkdir(parents=True)
    shutil.copy(PDDL / "gripper-domain.pddl", ipc / "domain.pddl")
    shutil.copy(PDDL / "gripper-4.pddl", ipc / "instance-1.pddl")
    p = subprocess.run([sys.executable, "-m", "bench.bench_ipc", "--ipc", "ipc", "--domains", "gripper98",
                        "--instances", "1", "--configs", "syrepoe GBFS h^FF", "--results", "runs.jsonl"],
                       cwd=tmp_path, env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"}, capture_output=True,
                       text=True, timeout=120, check=False)
    assert p.returncode == 0, p.stderr
    assert "| gripper98 | 1 |" in p.stdout and "warning" not in p.stderr
    (ipc / "instance-1.pddl").write_text("(define (problem broken)")  # every run fails now: said
    (tmp_path / "runs.jsonl").unlink()
    p = subprocess.run([sys.executable, "-m", "bench.bench_ipc", "--ipc", "ipc", "--domains", "gripper98",
                        "--instances", "1", "--configs", "syrepoe GBFS h^FF", "--results", "runs.jsonl"],
                       cwd=tmp_path, env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"}, capture_output=True,
                       text=True, timeout=120, check=False)
    assert "warning: syrepoe GBFS h^FF solved none of its 1 runs" in p.stderr


def test_ctrl_c_ends_a_benchmark_with_one_line() -> None:
    # before: a KeyboardInterrupt traceback; the stack it runs is stopped by its launcher
    logs = ROOT / "out/bench-faults/000-router"
    shutil.rmtree(logs, ignore_errors=True)  # an earlier run's: its pids.json would say "started" too soon
    # as from a terminal: SIGINT as it is by default (a shell's background job, CI's say, has it ignored,
    # and Python then installs no KeyboardInterrupt at all)
    run = subprocess.Popen([sys.executable, "-u", "-m", "bench.bench_faults", "--episodes", "30"], cwd=ROOT,
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True,
                           preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    try:
        assert run.stderr is not None
        # its first line comes when the first run ends: interrupt it before, once it runs a stack
        import time

        deadline = time.monotonic() + 60
        while not (logs / "pids.json").exists():  # polling a file another process makes: bounded
            assert time.monotonic() < deadline, "the benchmark started no stack"
            time.sleep(0.05)
        os.killpg(run.pid, signal.SIGINT)  # Ctrl-C: the whole foreground group, the stack it runs too
        _, err = run.communicate(timeout=60)
    finally:
        if run.poll() is None:
            run.kill()
            run.wait()
    assert run.returncode == 130 and "Traceback" not in err, err
    assert err.strip().splitlines()[-1] == "interrupted (Ctrl-C): the figures so far are above"
    pids = json.loads((logs / "pids.json").read_text())
    for pid in pids.values():  # the stack's processes went with it
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            continue
        deadline_gone = time.monotonic() + 20
        while time.monotonic() < deadline_gone:  # they stop within their grace (bounded polling)
            try:
                os.kill(pid, 0)
            except ProcessLookupError:
                break
            time.sleep(0.1)
        else:
            raise AssertionError(f"process {pid} of the interrupted run is still there")


def test_figures_go_where_asked_and_not_over_the_shipped_ones(tmp_path: Path) -> None:
    before = {p.name: p.stat().st_mtime for p in plots.SHIPPED.glob("*.png")}
    plots.configure(tmp_path / "figures")
    try:
        written = plots.decision_latency({"syrepoe": [1.0, 2.0, 3.0]})
    finally:
        plots.configure(ROOT / "out/figures")
    assert written is None or written.parent == (tmp_path / "figures").resolve()
    assert {p.name: p.stat().st_mtime for p in plots.SHIPPED.glob("*.png")} == before
    help_text = subprocess.run([sys.executable, "-m", "bench.bench_stack", "--help"], cwd=ROOT, capture_output=True,
                               text=True, check=True).stdout
    assert "--figures" in help_text and "default out/figures" in help_text
