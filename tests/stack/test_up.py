"""``syrepoe up``: comes up, runs the episode, stops cleanly on Ctrl-C (a process that dies is
restarted: tests/stack/test_recovery.py)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from pathlib import Path

from tests.processes import free_port

ROOT = Path(__file__).resolve().parents[2]


def _up(tmp_path: Path) -> tuple[subprocess.Popen[str], dict[str, object]]:
    p = subprocess.Popen([sys.executable, "-m", "syrepoe.cli", "up", "--port", str(free_port()),
                          "--log-dir", str(tmp_path)], cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                         text=True)
    assert p.stdout is not None
    line = p.stdout.readline()  # the launcher says so once every service is alive
    assert line, p.stderr.read() if p.stderr else ""
    return p, json.loads(line)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return True


def test_up_runs_the_episode_and_stops_cleanly_on_ctrl_c(tmp_path: Path) -> None:
    p, status = _up(tmp_path)
    assert status["up"] is True
    pids: dict[str, int] = status["pids"]  # type: ignore[assignment]
    assert set(pids) == {"router", "haptics", "perception", "reasoner", "arm", "planner"}
    p.send_signal(signal.SIGINT)
    out, err = p.communicate(timeout=30)
    assert p.returncode == 0, err
    assert json.loads(out.strip().splitlines()[-1]) == {"up": False, "stopped": True}
    assert not any(_alive(pid) for pid in pids.values())
