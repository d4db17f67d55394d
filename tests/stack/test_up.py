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
                          "--log-dir", str(tmp_path), "--tls-dir", str(tmp_path / "tls")], cwd=ROOT,
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE,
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


def test_up_hands_every_service_the_configuration(tmp_path: Path) -> None:
    from syrepoe.shared.bus import open_client
    from syrepoe.shared.keys import Keys
    from syrepoe.shared.messages import ServiceConfig
    from syrepoe.shared.wire import decode

    port = free_port()
    p = subprocess.Popen([sys.executable, "-m", "syrepoe.cli", "up", "--insecure", "--port", str(port), "--log-dir",
                          str(tmp_path), "--config", str(ROOT / "examples" / "stack.toml"), "--set",
                          "reasoner.pose_margin=0.15", "--set", "arm.customer_takes=0.5"],
                         cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert p.stdout is not None
        assert json.loads(p.stdout.readline())["up"] is True
        session = open_client(f"tcp/127.0.0.1:{port}")
        try:  # each service, asked what it runs with
            for service in ("haptics", "perception", "reasoner", "arm", "planner"):
                replies = [r.ok for r in session.get(Keys().config(service), timeout=10.0) if r.ok is not None]
                assert replies, service
                said = decode(replies[0].payload.to_bytes(), ServiceConfig)
                assert said.service == service
                assert said.settings["reasoner.pose_margin"] == 0.15 and said.settings["arm.customer_takes"] == 0.5
        finally:
            session.close()
    finally:
        p.send_signal(signal.SIGINT)
        p.communicate(timeout=30)
    assert p.returncode == 0
