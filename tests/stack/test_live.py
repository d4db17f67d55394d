"""Watching a run live: ``--connect`` streams to a viewer's gRPC server, ``--spawn`` starts one."""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import threading
from pathlib import Path

import pytest
from rerun.chunk import RrdReader

from syrepoe.processes import free_port
from syrepoe.supervisor import BIN
from tests.processes import ROOT


@pytest.mark.filterwarnings("ignore:RRD file has no footer")  # a live server's file has none
def test_connect_streams_the_run_to_a_live_viewer(tmp_path: Path) -> None:
    port, saved = free_port(), tmp_path / "live.rrd"
    env = {**os.environ, "RERUN_TELEMETRY_ENABLED": "false"}
    # a job started in the background (`cmd &`) inherits SIGINT ignored, and an ignored signal stays
    # ignored across exec: the server would never stop. A handled one is the default after exec.
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        server = subprocess.Popen([str(BIN / "rerun"), "--serve-grpc", "--bind", "127.0.0.1", "--port", str(port),
                                   "--save", str(saved)], env=env, text=True, stdout=subprocess.PIPE,
                                  stderr=subprocess.STDOUT, start_new_session=True)
    finally:
        signal.signal(signal.SIGINT, previous)
    try:
        assert server.stdout is not None
        for line in server.stdout:  # it says when it listens
            if "Listening for gRPC connections" in line:
                break
        # then it logs each connection: read on, or a full pipe stalls it (and its stop)
        threading.Thread(target=server.stdout.read, daemon=True).start()
        p = subprocess.run([sys.executable, "-m", "syrepoe.cli", "episode", "--initial", ".xx,x..", "--seed", "1",
                            "--json", "--no-record", "--log-dir", str(tmp_path / "logs"), "--connect",
                            f"rerun+http://127.0.0.1:{port}/proxy"], cwd=ROOT, capture_output=True, text=True,
                           timeout=180, stdin=subprocess.DEVNULL, check=False)
        assert p.returncode == 0, p.stderr[-2000:]
    finally:
        os.killpg(server.pid, signal.SIGINT)
        try:
            server.wait(20)
        except subprocess.TimeoutExpired:
            os.killpg(server.pid, signal.SIGKILL)  # leave nothing running, then fail
            server.wait()
            raise
    paths = {str(ch.entity_path) for ch in RrdReader(saved).stream().to_chunks()}
    assert {"/world_model/objects/border", "/haptics/filtered", "/camera/image", "/log", "/plan"} <= paths


def test_spawn_starts_a_web_viewer_and_stops_it_after_a_run_nobody_watches(tmp_path: Path) -> None:
    p = subprocess.run([sys.executable, "-m", "syrepoe.cli", "episode", "--initial", ".xx,x..", "--seed", "1",
                        "--no-record", "--spawn", "--log-dir", str(tmp_path / "logs")], cwd=ROOT, capture_output=True,
                       text=True, timeout=180, stdin=subprocess.DEVNULL, check=False)
    assert p.returncode == 0, p.stderr[-2000:]
    page = re.search(r"live viewer: (http://127\.0\.0\.1:(\d+)\S*)", p.stderr)
    assert page and "url=rerun%2Bhttp" in page.group(1) and "localhost" not in page.group(1)
    # stopped with the run: no process of that viewer is left
    mark = f"--web-viewer-port\0{page.group(2)}\0".encode()
    left = [d.name for d in Path("/proc").iterdir() if d.name.isdigit() and _cmdline(d).find(mark) >= 0]
    assert not left


def _cmdline(proc: Path) -> bytes:
    try:
        return (proc / "cmdline").read_bytes()
    except OSError:  # the process ended while we looked
        return b""
