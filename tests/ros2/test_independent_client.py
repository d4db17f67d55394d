"""The bridge seen by an independent ROS-2-over-Zenoh client library from the package index
(zenoh-ros2-sdk: its own key expressions, type hashes, liveliness tokens and attachments): its
subscriber hears the shelf's state and its service client calls ``stock_shelf``, on ``syrepoe
up``'s stack with the bridge, real processes."""

from __future__ import annotations

import json
import queue
from pathlib import Path
from typing import Any

from zenoh_ros2_sdk import ROS2ServiceClient, ROS2Subscriber

from syrepoe.processes import Wiring, commands, free_port
from syrepoe.shared.bus import open_client, wait_alive
from syrepoe.shared.keys import Keys
from syrepoe.shared.stack import REQUIRED, ROS2_STACK
from syrepoe.supervisor import Supervisor

# the hash ROS 2 prints for std_srvs/srv/Trigger (the library computes a service's from its
# definitions only when they are in its registry, which it fills from GitHub; none here)
TRIGGER_HASH = "RIHS01_eeff2cd6fa5ad9d27cdf4dec64818317839b62f212a91e6b5304b634b2062c5f"


def test_an_independent_client_library_hears_the_shelf_and_calls_stock_shelf(tmp_path: Path) -> None:
    port = free_port()
    wiring = Wiring(f"tcp/127.0.0.1:{port}", rows=2, depth=3, journal_dir=tmp_path)
    cmds = commands(wiring, {"arm": ["--seed", "1", "--initial", ".xx,x.."],
                             "planner": ["--stay", "--seed", "1", "--initial", ".xx,x.."]}, stack=ROS2_STACK)
    stack = Supervisor(cmds, tmp_path, watched=[n for n in cmds if n != "planner"], on_give_up=lambda: None)
    heard: queue.Queue[Any] = queue.Queue()
    session = subscriber = client = None
    try:
        stack.start()
        session = open_client(wiring.router)
        wait_alive(session, Keys(), [*REQUIRED, "ros2", "planner"], timeout=60)
        out = stack.procs["planner"].stdout
        assert out is not None and json.loads(out.readline())["success"]  # the first episode
        # the library computes String's hash from its definition itself: it must find the bridge's key
        subscriber = ROS2Subscriber(topic="/syrepoe/robot1/shelf_state", msg_type="std_msgs/msg/String",
                                    callback=heard.put, msg_definition="string data", router_port=port)
        assert subscriber.type_hash == "RIHS01_df668c740482bbd48fb39d76a70dfd4bd59db1288021743503259e948f6b1a18"
        client = ROS2ServiceClient(service_name="/syrepoe/robot1/stock_shelf", srv_type="std_srvs/srv/Trigger",
                                   request_definition="", response_definition="bool success\nstring message",
                                   router_port=port, timeout=120, type_hash=TRIGGER_HASH)
        response = client.call()
        assert response is not None and response.success, response
        assert response.message.startswith("episode 1: success: ")
        # the episode's states reached the library's subscriber, the last one done
        states = [json.loads(heard.get(timeout=30).data)]
        while not states[-1]["done"]:
            states.append(json.loads(heard.get(timeout=30).data))
        assert states[-1]["shelf"] == "real_shelf" and [r["count"] for r in states[-1]["rows"]] == [3, 3]
    finally:
        # the library's session is one per process, kept open for its next user: an open Zenoh
        # session at the interpreter's exit hangs it (the suite's process never ended)
        for entity in (client, subscriber):
            if entity is not None:
                entity.close()
        if subscriber is not None:
            subscriber.session_mgr.close()
        if session is not None:
            session.close()
        stack.stop()
