"""Recovery: each of the six processes killed with SIGKILL at a seeded moment of an episode; the
launcher restarts it and the episode still succeeds, with the exact world model and every action
executed once (checked against the arm's journal, the world's own log). Real processes, real
Zenoh on loopback; the checks are the fault benchmark's (bench/bench_faults.py)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from bench.bench_faults import FaultRun, run_with_kill
from syrepoe.shared.stack import SERVICES as ORDER
from tests.processes import ROOT, free_port


def _recovered(run: FaultRun, process: str, restarted_after: bool = False) -> None:
    """The run's checks passed, actions were decided and carried out after the kill, and the
    launcher restarted the killed process, and only it (before the report; the services talk peer
    to peer, so an episode may end without the router: ``restarted_after`` lets a restart that
    comes after it count, as up's go on)."""
    assert run.problems == [], run.problems
    assert run.recovery_s is not None  # killed mid-episode: actions were decided and carried out after it
    restarts = run.report["restarts"]
    assert isinstance(restarts, list) and all(r["exit"] == -signal.SIGKILL for r in restarts)
    assert [r["process"] for r in restarts] == [process] or (process == "router" and restarts == [])
    if restarted_after:
        assert [r["process"] for r in restarts] == [process]


@pytest.mark.parametrize("process", ORDER)
def test_an_episode_survives_any_one_process_killed(process: str, tmp_path: Path) -> None:
    _recovered(run_with_kill(process, seed=7, log_dir=tmp_path, rows=5, depth=10, timeout=60), process)


def test_clients_reconnect_when_the_router_is_restarted(tmp_path: Path) -> None:
    # every message through the router (clients, not peers): its death cuts every link, and the
    # liveliness tokens go with it; the restarted router is reached again and the episode goes on
    run = run_with_kill("router", seed=11, log_dir=tmp_path, rows=5, depth=10, timeout=60, extra=("--via-router",))
    assert run.problems == [], run.problems
    restarts = run.report["restarts"]
    assert run.recovery_s is not None and isinstance(restarts, list) and [r["process"] for r in restarts] == ["router"]


@pytest.mark.parametrize("process", ORDER)
def test_work_under_up_survives_a_process_killed(process: str, tmp_path: Path) -> None:
    # the same checks as an episode's (a kill that changed nothing would pass the run's own)
    _recovered(run_with_kill(process, seed=3, log_dir=tmp_path, rows=4, depth=6, timeout=60, up=True), process,
               restarted_after=True)


def test_a_pybullet_episode_survives_the_arm_killed(tmp_path: Path) -> None:
    # the simulated physics is rebuilt from the journal, bit for bit: the episode goes on in it
    run = run_with_kill("arm", seed=2, log_dir=tmp_path, rows=2, depth=3, timeout=120, world="pybullet")
    assert run.problems == [], run.problems


def test_up_gives_up_on_a_process_that_keeps_crashing(tmp_path: Path) -> None:
    p = subprocess.Popen([sys.executable, "-m", "syrepoe.cli", "up", "--port", str(free_port()),
                          "--log-dir", str(tmp_path), "--tls-dir", str(tmp_path / "tls")], cwd=ROOT,
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                         text=True)
    assert p.stdout is not None
    try:
        pid = json.loads(p.stdout.readline())["pids"]["haptics"]
        for crash in range(1, 7):
            os.kill(pid, signal.SIGKILL)
            if crash <= 5:  # restarted, and said so (the episode's report may come between)
                while "restarted" not in (line := json.loads(p.stdout.readline())):
                    assert "report" in line, line
                assert (line["restarted"], line["exit"]) == ("haptics", -9)
                pid = line["pid"]
        _, err = p.communicate(timeout=60)
    finally:
        if p.poll() is None:
            p.kill()
    assert p.returncode == 1
    assert "error: haptics exited with -9 (it crashed 6 times within 60 s)" in err
