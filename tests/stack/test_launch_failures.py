"""The launcher's failure paths, each the case a new user ran into: the cause in one line, at
once, and no process left behind. Real processes on loopback."""

from __future__ import annotations

import json
import os
import select
import signal
import socket
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest

from syrepoe.processes import free_port
from syrepoe.supervisor import stop_processes

ROOT = Path(__file__).resolve().parents[2]
SYREPOE = [sys.executable, "-m", "syrepoe.cli"]


@pytest.fixture
def busy_port() -> Iterator[int]:
    """A port on 127.0.0.1 that something else listens on."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        yield int(s.getsockname()[1])


def run(*args: str, timeout: float = 60) -> subprocess.CompletedProcess[str]:
    return subprocess.run([*SYREPOE, *args], cwd=ROOT, capture_output=True, text=True, timeout=timeout, check=False)


def one_error_line(p: subprocess.CompletedProcess[str]) -> str:
    lines = [ln for ln in p.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: "), p.stderr
    return lines[0]


@pytest.mark.parametrize("command", ["episode", "up"])
def test_a_busy_port_is_named_before_anything_starts(command: str, busy_port: int, tmp_path: Path) -> None:
    extra = ["--initial", "x..,xx."] if command == "episode" else []
    p = run(command, "--port", str(busy_port), "--log-dir", str(tmp_path / "logs"), *extra)
    assert p.returncode == 2 and f"port {busy_port} on 127.0.0.1 is in use" in one_error_line(p)
    assert not (tmp_path / "logs").exists()


@pytest.mark.parametrize("bad", ["70000", "0", "-1", "http"])
def test_a_port_out_of_range_is_a_usage_error(bad: str, tmp_path: Path) -> None:
    p = run("episode", "--initial", "x..,xx.", "--port", bad, "--log-dir", str(tmp_path / "logs"))
    assert p.returncode == 2 and "--port" in p.stderr and "Traceback" not in p.stderr


def test_a_router_that_cannot_listen_says_why(busy_port: int) -> None:
    router = Path(sys.executable).parent / "syrepoe-router"
    p = subprocess.run([str(router), "--listen", f"tcp/127.0.0.1:{busy_port}"], cwd=ROOT,
                       capture_output=True, text=True, timeout=30, check=False)
    assert p.returncode == 1 and "Traceback" not in p.stderr, p.stderr
    assert f"syrepoe-router: error: cannot listen on tcp/127.0.0.1:{busy_port}" in p.stderr
    assert "Address already in use" in p.stderr


def test_up_with_a_bad_spec_fails_at_once_with_the_arms_reason(tmp_path: Path) -> None:
    free = free_port()
    p = run("up", "--initial", "abc", "--port", str(free), "--log-dir", str(tmp_path / "logs"), "--tls-dir",
            str(tmp_path / "tls"), timeout=30)
    # every other process stopped on the launcher's SIGTERM (the planner sat out its 10 s grace in
    # its wait for the arm's token and was killed: 10.8 s for "fails at once")
    assert "did not stop within" not in p.stderr, p.stderr
    line = one_error_line(p)
    assert p.returncode == 2 and line.startswith("error: arm exited with 2: SPEC 'abc'"), line


def test_a_process_that_outlasts_its_grace_is_killed_and_named(capfd: pytest.CaptureFixture[str]) -> None:
    """stop_processes: SIGTERM to each, then SIGKILL to those that outlast the grace, by name on
    stderr (that warning is what the launcher tests look for)."""
    deaf = subprocess.Popen([sys.executable, "-c", "import signal, sys, time\n"
                             "signal.signal(signal.SIGTERM, signal.SIG_IGN)\nprint('ready', flush=True)\n"
                             "time.sleep(60)"], stdout=subprocess.PIPE, text=True)
    polite = subprocess.Popen([sys.executable, "-c", "import time; print('ready', flush=True); time.sleep(60)"],
                              stdout=subprocess.PIPE, text=True)
    for p in (deaf, polite):  # its handler is in place once it has said so
        assert p.stdout is not None and p.stdout.readline() == "ready\n"
    assert stop_processes({"deaf": deaf, "polite": polite}, grace=1.0) == ["deaf"]
    assert (deaf.returncode, polite.returncode) == (-signal.SIGKILL, -signal.SIGTERM)
    warning = f"syrepoe: warning: deaf (pid {deaf.pid}) did not stop within 1 s of SIGTERM: killed"
    assert warning in capfd.readouterr().err


def _wait_gone(pids: list[int], timeout: float) -> list[int]:
    """The processes of ``pids`` still running after ``timeout`` s (waited on with pidfds: an event per exit)."""
    fds = {}
    for pid in pids:
        try:
            fds[os.pidfd_open(pid)] = pid
        except ProcessLookupError:
            continue  # gone already
    try:
        pending = set(fds)
        while pending:
            ready, _, _ = select.select(list(pending), [], [], timeout)
            if not ready:
                break
            pending -= set(ready)
        return [fds[fd] for fd in pending]
    finally:
        for fd in fds:
            os.close(fd)


def test_no_process_outlives_up_killed_with_sigkill(tmp_path: Path) -> None:
    free = free_port()
    up = subprocess.Popen([*SYREPOE, "up", "--port", str(free), "--log-dir", str(tmp_path / "logs"), "--tls-dir",
                           str(tmp_path / "tls")], cwd=ROOT,
                          stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert up.stdout is not None
        line = up.stdout.readline()
        pids = list(json.loads(line)["pids"].values())
        assert len(pids) == 6
        os.kill(up.pid, signal.SIGKILL)
        up.wait()
        assert _wait_gone(pids, timeout=60) == []  # a loaded machine: one took over 20 s once
    finally:
        if up.poll() is None:
            up.kill()
            up.wait()


@pytest.mark.parametrize(("args", "says"), [
    (["--seed", "-1"], "a seed is an integer >= 0"),
    (["--timeout", "0"], "a duration is a number of seconds > 0"),
    (["--timeout", "-5"], "a duration is a number of seconds > 0"),
    (["--timeout", "nan"], "a duration is a number of seconds > 0"),
    # before: --depth 100000 took 4.1 GB with no progress, --rows 100000 failed after 36 s with no reason
    (["--depth", "100000"], "at most 64 rows of 64 objects"),
    (["--rows", "100000"], "at most 64 rows of 64 objects"),
])
def test_bad_numbers_are_usage_errors(args: list[str], says: str, tmp_path: Path) -> None:
    p = run("episode", "--initial", "x..,xx.", "--log-dir", str(tmp_path / "logs"), *args)
    assert p.returncode == 2 and says in p.stderr and "Traceback" not in p.stderr, p.stderr


def test_bad_paths_are_refused_before_anything_starts(tmp_path: Path) -> None:
    a_file = tmp_path / "file"
    a_file.write_text("", encoding="utf-8")
    cases = [(["--log-dir", str(a_file)], "--log-dir"),
             (["--record", str(tmp_path)], "is a folder"),
             (["--record", str(tmp_path / "no" / "such" / "x.rrd")], "does not exist")]
    for args, says in cases:
        p = run("episode", "--initial", "x..,xx.", *args, *([] if "--log-dir" in args else
                                                            ["--log-dir", str(tmp_path / "logs")]))
        assert p.returncode == 2 and says in one_error_line(p), (args, p.stderr)
    assert not (tmp_path / "no").exists() and not (tmp_path / "logs").exists()


def test_a_failed_episode_keeps_what_the_reasoner_knew(tmp_path: Path) -> None:
    # the episode fails on its action limit: the report still has the model as it was
    p = run("episode", "--initial", ".xx,x..", "--seed", "1", "--max-actions", "2", "--json", "--no-record",
            "--log-dir", str(tmp_path / "logs"))
    report = json.loads(p.stdout)
    assert p.returncode == 1 and not report["success"] and "after 2 actions" in report["error"]
    assert report["objects_known"] >= 3 and len(report["world_model"]["rows"]) == 2


@pytest.mark.parametrize(("sig", "name", "status"), [(signal.SIGINT, "Ctrl-C", 130), (signal.SIGTERM, "SIGTERM", 143)])
def test_a_stopped_run_says_so_and_keeps_its_recording(sig: int, name: str, status: int, tmp_path: Path) -> None:
    import threading

    from syrepoe.shared.bus import open_client
    from syrepoe.shared.keys import Keys

    free = free_port()
    record = tmp_path / "run.rrd"
    run_ = subprocess.Popen([*SYREPOE, "episode", "--random", "--episodes", "1000", "--record", str(record),
                             "--port", str(free), "--log-dir", str(tmp_path / "logs")], cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        # stopped once the stack works: the arm's first result is seen on the bus
        session = open_client(f"tcp/127.0.0.1:{free}", timeout=30)
        working = threading.Event()
        sub = session.declare_subscriber(Keys().result, lambda _: working.set())
        try:
            assert working.wait(60)
        finally:
            sub.undeclare()
            session.close()
        run_.send_signal(sig)
        _, err = run_.communicate(timeout=60)
    finally:
        if run_.poll() is None:
            run_.kill()
            run_.wait()
    assert run_.returncode == status, err
    lines = [ln for ln in err.splitlines() if ln.startswith("error:")]
    assert len(lines) == 1 and lines[0].startswith(f"error: stopped by {name}"), err
    assert record.exists() and "the recording so far" in lines[0]


def test_alive_names_the_services_it_knows() -> None:
    alive = Path(sys.executable).parent / "syrepoe-alive"
    p = subprocess.run([str(alive), "nosuch"], cwd=ROOT, capture_output=True, text=True, timeout=30, check=False)
    assert p.returncode == 2 and "Traceback" not in p.stderr
    assert "invalid choice: 'nosuch'" in p.stderr and "arm" in p.stderr


def test_main_sh_with_only_a_world_runs_the_papers_shelf(tmp_path: Path) -> None:
    # the README suggests `bash scripts/main.sh --world kinematic`: it needs no --initial or --random
    p = subprocess.run(["bash", str(ROOT / "scripts" / "main.sh"), "--world", "kinematic", "--json", "--no-record",
                        "--log-dir", str(tmp_path / "logs")], cwd=ROOT, capture_output=True, text=True, timeout=600,
                       check=False)
    assert p.returncode == 0, p.stderr[-2000:]
    report = json.loads(p.stdout.strip().splitlines()[-1])
    assert report["success"] and report["seed"] == 1 and report["objects_present"] == 6


@pytest.mark.parametrize("command", [["episode", "--initial", "x..,xx."], ["up"],
                                     ["store", "run", "--store", "ontology/knowledge_base.ttl"]])
def test_a_bad_setting_is_named_before_anything_starts(command: list[str], tmp_path: Path) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text("[reasoner]\npose_margin = 0.9\n")
    for args, says in ((["--config", str(bad)], f"reasoner.pose_margin (from {bad} [reasoner]): expected `float` < "
                                                "0.45"),
                       (["--set", "planner.max_actons=3"], "[planner] has no setting 'max_actons' (did you mean "
                                                          "'max_actions'?)"),
                       (["--config", str(tmp_path / "none.toml")], "cannot be read")):
        p = run(*command, "--log-dir", str(tmp_path / "logs"), *args)
        assert p.returncode == 2 and says in one_error_line(p), (args, p.stderr)
    assert not (tmp_path / "logs").exists()  # nothing started, not even the log folder


def test_a_port_a_run_just_used_is_free_and_one_in_use_is_not() -> None:
    import socket

    from syrepoe.processes import check_port_free

    with socket.socket() as server:  # a listener, as the router is
        server.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        server.bind(("127.0.0.1", 0))
        server.listen()
        port = server.getsockname()[1]
        with pytest.raises(ValueError, match=f"port {port} on 127.0.0.1 is in use"):
            check_port_free(port)
        client = socket.create_connection(("127.0.0.1", port))
        accepted, _ = server.accept()
        accepted.close()  # the listener's side closes first, as a router stopping does: TIME_WAIT on the port
        client.recv(1)  # the close has reached the client
        client.close()
    # before: "in use" for about a minute after a run, though the router could listen there
    check_port_free(port)
