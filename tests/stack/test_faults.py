"""Faults in the running stack: malformed messages on every key the services listen to,
and a service killed mid-episode. Real processes, real Zenoh on loopback."""

from __future__ import annotations

import json
import math
import queue
import signal
import time
from collections.abc import Iterator

import msgpack
import pytest
import zenoh

from syrepoe.processes import Wiring, commands
from syrepoe.shared.bus import open_client, query_stats, wait_alive
from syrepoe.shared.keys import Keys
from syrepoe.shared.messages import (
    ArmCommand,
    ArmResult,
    EpisodeReset,
    Observation,
    PushResult,
    ReasonerState,
    ServiceStats,
)
from syrepoe.shared.wire import decode, encode
from syrepoe.supervisor import stop_processes
from tests.nodes import stats_until
from tests.processes import Stack, free_port

KEYS = Keys()
SERVICES = ("haptics", "perception", "reasoner", "arm")


def _start(stack: Stack, names: tuple[str, ...], spec: str, extra: dict[str, list[str]] | None = None) -> None:
    cmds = commands(Wiring(stack.endpoint, KEYS.robot, KEYS.shelf, rows=2, depth=3),
                    {"arm": ["--seed", "1", "--initial", spec]})
    for name in names:
        stack.start_command(name, [*cmds[name], *(extra or {}).get(name, [])])


@pytest.fixture
def stack() -> Iterator[Stack]:
    s = Stack(f"tcp/127.0.0.1:{free_port()}")
    try:
        _start(s, ("router",), ".xx,x..")
        yield s
    finally:
        stop_processes(s.processes)


def _bad_messages() -> list[bytes]:
    return [b"\xff\xfe not msgpack", msgpack.packb([1, 2]), msgpack.packb({"type": "teleport", "schema_version": 1}),
            msgpack.packb({"type": "arm_command", "schema_version": 7, "action_id": 1, "action": "place"})]


def test_malformed_messages_on_every_key(stack: Stack) -> None:
    _start(stack, SERVICES, ".xx,x..")
    session = open_client(stack.endpoint)
    try:
        wait_alive(session, KEYS, SERVICES, timeout=30)
        nan_efforts = msgpack.packb({"type": "joint_efforts", "schema_version": 1, "action_id": 1, "seq": 0,
                                     "t": 0.0, "efforts": [1.0, math.nan]})
        off_shelf = encode(Observation(t=1.0, poses=((0.1, 5.0),), action_id=0))  # a pose outside the shelf
        nowhere = encode(ArmResult(1, "push", 0, PushResult(1.0, 0.2, 0.1, 0.07, False)))  # no object there
        bad_row = encode(ArmCommand(1, "place", row=9))
        per_key = {
            KEYS.command: [*_bad_messages(), bad_row],                           # arm
            KEYS.verdict: _bad_messages(),                                       # arm
            KEYS.efforts: [*_bad_messages(), nan_efforts],                       # haptics
            KEYS.camera: [*_bad_messages(), msgpack.packb({"type": "camera_frame", "schema_version": 1,
                                                           "action_id": 0, "t": 0.0, "width": 4, "height": 4,
                                                           "fx": 1.0, "fy": 1.0, "cx": 0.0, "cy": 0.0,
                                                           "pixels": b"\x00"})],  # perception
            KEYS.result: [*_bad_messages(), nowhere],                            # reasoner
            KEYS.observation: [*_bad_messages(), off_shelf],                     # reasoner
        }
        listener = {KEYS.command: "arm", KEYS.verdict: "arm", KEYS.efforts: "haptics", KEYS.camera: "perception",
                    KEYS.result: "reasoner", KEYS.observation: "reasoner"}
        for key, payloads in per_key.items():
            for p in payloads:
                session.put(key, p)
        # wait on the services' own counters until every message is accounted for
        deadline = time.monotonic() + 60
        for key, payloads in per_key.items():
            s = _rejected(session, listener[key], key, len(payloads), max(0.0, deadline - time.monotonic()))
            assert s.rejected.get(key, 0) == len(payloads), (key, s)
            assert s.accepted.get(key, 0) == 0, (key, s)
        # resets (queries): a malformed one is refused with the reason, as is a world the arm cannot build
        refusals = {"arm": [*_bad_messages(), encode(EpisodeReset(1, 1, "xxxx,x"))], "reasoner": _bad_messages()}
        for service, payloads in refusals.items():
            for p in payloads:
                (reply,) = list(session.get(KEYS.reset(service), payload=p, timeout=10.0))
                assert reply.ok is None and reply.err is not None
            assert query_stats(session, KEYS, service).rejected[KEYS.reset(service)] == len(payloads)
        assert "xxxx" in reply_text(session, KEYS.reset("arm"), encode(EpisodeReset(1, 1, "xxxx,x")))
        for name in SERVICES:
            assert stack.processes[name].poll() is None, f"{name} died"
        # the reasoner's state is untouched
        (reply,) = list(session.get(KEYS.reasoner_state, timeout=2.0))
        assert reply.ok is not None
        st = decode(reply.ok.payload.to_bytes(), ReasonerState)
        assert (st.applied_action, st.observed_after, st.state.objects) == (-1, -1, ())
        # and the stack still stocks the shelf
        _start(stack, ("planner",), ".xx,x..")
        out, _ = stack.processes["planner"].communicate(timeout=120)
        report = json.loads(out.strip().splitlines()[-1])
        assert report["success"], report["error"]
    finally:
        session.close()
    logs = "".join(stack.output(n) for n in SERVICES)
    assert "not msgpack" in logs and "schema_version 7" in logs and "outside the shelf" in logs
    assert "row 9 is not a row of the shelf" in logs and "efforts[1]" in logs and "no known object" in logs


def reply_text(session: zenoh.Session, key: str, payload: bytes) -> str:
    (reply,) = list(session.get(key, payload=payload, timeout=10.0))
    assert reply.err is not None
    return str(reply.err.payload.to_bytes().decode("utf-8"))


def test_a_service_killed_for_good_fails_the_episode_clearly(stack: Stack) -> None:
    # no launcher here to restart it: the planner waits the recovery time for it, then fails
    _start(stack, SERVICES, "...,...")
    session = open_client(stack.endpoint)
    results: queue.Queue[ArmResult] = queue.Queue()
    try:
        session.declare_subscriber(KEYS.result, lambda s: results.put(decode(s.payload.to_bytes(), ArmResult)))
        wait_alive(session, KEYS, SERVICES, timeout=30)
        _start(stack, ("planner",), "...,...", {"planner": ["--step-timeout", "60", "--recovery-timeout", "2"]})
        while results.get(timeout=60).action_id < 2:  # the episode is under way
            pass
        stack.processes["perception"].send_signal(signal.SIGKILL)
        out, _ = stack.processes["planner"].communicate(timeout=30)  # well before the 60 s step timeout
        report = json.loads(out.strip().splitlines()[-1])
        assert not report["success"]
        assert "the perception service went away during the episode and did not come back within 2 s" in \
            report["error"]
        assert stack.processes["planner"].returncode == 1
    finally:
        session.close()


def _rejected(session: zenoh.Session, service: str, key: str, n: int, timeout: float) -> ServiceStats:
    """``service``'s counters once it has rejected ``n`` messages on ``key`` (or ``timeout`` s on)."""
    return stats_until(lambda: query_stats(session, KEYS, service), lambda s: s.rejected.get(key, 0) >= n, timeout)
