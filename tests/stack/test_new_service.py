"""A service added by one entry of the table (tests/stack/echo_service.py) is started by the
launcher's command lines, wired to the others, and allowed by the secure router exactly its row:
real processes, mutual TLS, the router's access control."""

from __future__ import annotations

import json
import queue
import time
from pathlib import Path

import pytest

from syrepoe.processes import Wiring, commands, free_port, prepare_tls
from syrepoe.shared.bus import open_client, wait_alive
from syrepoe.shared.keys import Keys
from syrepoe.shared.messages import ServiceConfig, ServiceStats
from syrepoe.shared.security import Credentials, identity, write_access
from syrepoe.shared.wire import decode
from syrepoe.supervisor import Supervisor
from tests.stack.echo_service import ECHO_STACK

DENIAL = "unauthorized to Put (ingress) on syrepoe/robot1/shelf1/arm/command"


def test_a_service_added_by_one_entry_is_started_wired_and_allowed(tmp_path: Path,
                                                                   monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("RUST_LOG", "error,zenoh::net::routing::interceptor::access_control=trace")
    tls = prepare_tls(tmp_path / "tls", stack=ECHO_STACK)  # a certificate for the new role too
    assert (tls / "robot1.echo.crt").exists()
    wiring = Wiring(f"tls/127.0.0.1:{free_port()}", rows=2, depth=3, tls=tls,
                    access=write_access(tmp_path / "access.json", ECHO_STACK.access), journal_dir=tmp_path)
    cmds = commands(wiring, {"arm": ["--seed", "1", "--initial", ".xx,x.."], "echo": ["--try-forbidden"]},
                    stack=ECHO_STACK)
    assert list(cmds) == ["router", "haptics", "perception", "reasoner", "arm", "echo", "planner"]
    assert cmds["echo"][:3] == ["python", "-m", "tests.stack.echo_service"] and "--access" in cmds["router"]
    heard: queue.Queue[int] = queue.Queue()
    sup = Supervisor(cmds, tmp_path, watched=[n for n in cmds if n != "planner"], on_give_up=lambda: None)
    session = None
    try:
        sup.start()
        # an observer (its own certificate) sees the new topic: the router passes it, as the row says
        session = open_client(wiring.router, credentials=Credentials(identity("robot1", "observer"), tls))
        session.declare_subscriber(Keys().topic("echo/heard"), lambda s: heard.put(
            decode(s.payload.to_bytes(), ServiceStats).accepted["arm/result"]))
        planner = sup.procs["planner"]
        assert planner.stdout is not None
        report = json.loads(planner.stdout.readline())
        assert planner.wait(timeout=60) == 0, report
        assert report["success"] and report["actions"], report
        # the settings of every service up when the episode ended (on a loaded machine the echo
        # service, which the planner does not wait for, may come up after a 3-action episode)
        assert set(report["settings"]) - {"echo"} == {"haptics", "perception", "reasoner", "arm", "planner"}
        wait_alive(session, Keys(), ["echo"], timeout=30)
        (reply,) = list(session.get(Keys().config("echo"), timeout=10))  # the observer may ask its config
        assert reply.ok is not None and decode(reply.ok.payload.to_bytes(), ServiceConfig).service == "echo"
        # every result: the actions', the first image's and each fresh image's the planner took first
        results = len(report["actions"]) + 1 + (tmp_path / "planner.log").read_text().count("a fresh image first")
        counts = [heard.get(timeout=10)]
        while not heard.empty() or counts[-1] < results:
            counts.append(heard.get(timeout=10))
        assert counts[-1] == results
        # and what its row does not allow was dropped by the router: the arm never saw action 99
        deadline = time.monotonic() + 20
        while DENIAL not in (tmp_path / "router.log").read_text() and time.monotonic() < deadline:
            time.sleep(0.2)  # the router's log is a file another process writes: looked at until it says so
        assert DENIAL in (tmp_path / "router.log").read_text()
        assert "action 99" not in (tmp_path / "arm.log").read_text()
    finally:
        if session is not None:
            session.close()
        sup.stop()
