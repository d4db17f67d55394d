"""``syrepoe export-bag``: the main job's episode as a rosbag2, read back completely by rosbags'
reader and by the mcap reader with Foxglove's ROS 2 decoder; the world model in the bag is the one
the live reasoner reported (the journals replayed under the run's settings)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.rosbag2 import Reader

from syrepoe.services.ros2.schema import ros_name, type_hash
from syrepoe.services.ros2.service import TOPICS
from tests.ros2.test_interfaces import typestore

ROOT = Path(__file__).resolve().parents[2]
NS = "/syrepoe/robot1"


def _syrepoe(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "syrepoe.cli", *args], cwd=ROOT, capture_output=True, text=True,
                          timeout=300, check=False)


@pytest.fixture(scope="module")
def episode(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict[str, Any]]:
    """The main job's episode (scripts/main.sh: the paper's partly full shelf, the PyBullet world), its
    log folder and report."""
    logs = tmp_path_factory.mktemp("episode")
    done = _syrepoe("episode", "--world", "pybullet", "--json", "--no-record", "--log-dir", str(logs))
    assert done.returncode == 0, done.stderr
    return logs, json.loads(done.stdout)


def test_the_episode_exported_reads_back_completely(episode: tuple[Path, dict[str, Any]], tmp_path: Path) -> None:
    logs, report = episode
    out = tmp_path / "bag"
    done = _syrepoe("export-bag", str(logs), "--out", str(out))
    assert done.returncode == 0, done.stderr
    assert sorted(p.name for p in out.iterdir()) == ["bag_0.mcap", "metadata.yaml"]
    store = typestore()
    by_topic: dict[str, list[Any]] = {}
    stamps: list[int] = []
    with Reader(out) as bag:  # rosbags: the metadata and every message
        expected = {(name if name.startswith("/") else f"{NS}/{name}"): t for name, t, _ in TOPICS}
        assert {c.topic: c.msgtype for c in bag.connections} == {k: ros_name(t) for k, t in expected.items()}
        assert {c.topic: c.digest for c in bag.connections} == {k: type_hash(t) for k, t in expected.items()}
        for connection, stamp, raw in bag.messages():
            by_topic.setdefault(connection.topic, []).append(store.deserialize_cdr(raw, connection.msgtype))
            stamps.append(stamp)
        assert bag.message_count == len(stamps) == sum(len(v) for v in by_topic.values())
    assert done.stdout.startswith(f"{out}: {len(stamps)} messages on 8 topics")
    # the images: the first, one after each action, each fresh image the planner took
    looks = (logs / "planner.log").read_text().count("a fresh image first")
    assert len(by_topic[f"{NS}/camera/image_raw"]) == len(report["actions"]) + 1 + looks
    # the world model the replayed reasoner ends with is the one the live reasoner reported
    final = json.loads(by_topic[f"{NS}/shelf_state"][-1].data)
    assert final["done"] and [r["count"] for r in final["rows"]] == [r["count"] for r in report["world_model"]["rows"]]
    boxes = sorted((m.pose.position.x, m.pose.position.y) for m in by_topic[f"{NS}/world_model"][-1].markers
                   if m.ns == "beliefs")
    beliefs = sorted((o["x"], o["y"]) for o in report["world_model"]["objects"])
    assert [c for b in boxes for c in b] == pytest.approx([c for b in beliefs for c in b], abs=1e-4)
    assert max(stamps) / 1e9 <= report["simulation"]["sim_time"] + 1.0  # over the episode's (simulated) time
    # the Panda's joints through every motion, positions and torques
    joints = by_topic[f"{NS}/joint_states"]
    assert len(joints) > 100 and all(len(j.position) == len(j.effort) == 7 for j in joints)
    # Foxglove's decoder reads every message too, from the schemas the bag carries
    with (out / "bag_0.mcap").open("rb") as f:
        decoded = [(channel.topic, message) for _, channel, _, message in
                   make_reader(f, decoder_factories=[DecoderFactory()]).iter_decoded_messages()]
    assert {t: sum(1 for d, _ in decoded if d == t) for t in by_topic} == {t: len(v) for t, v in by_topic.items()}
    states = [m for t, m in decoded if t == f"{NS}/shelf_state"]
    assert json.loads(states[-1].data) == final


def test_what_cannot_be_exported_says_why(episode: tuple[Path, dict[str, Any]], tmp_path: Path) -> None:
    logs, _ = episode
    (tmp_path / "there").mkdir()
    refused = _syrepoe("export-bag", str(logs), "--out", str(tmp_path / "there"))
    assert refused.returncode == 1 and "exists already (a bag is written to a new folder)" in refused.stderr
    missing = _syrepoe("export-bag", str(tmp_path / "nowhere"), "--out", str(tmp_path / "b"))
    assert missing.returncode == 1 and "no such folder" in missing.stderr
    (tmp_path / "empty").mkdir()
    empty = _syrepoe("export-bag", str(tmp_path / "empty"), "--out", str(tmp_path / "c"))
    assert empty.returncode == 1 and "arm.journal: not there" in empty.stderr
    rrd = _syrepoe("export-bag", str(tmp_path / "run.rrd"), "--out", str(tmp_path / "d"))
    assert rrd.returncode == 2 and "give the run's log folder" in rrd.stderr
