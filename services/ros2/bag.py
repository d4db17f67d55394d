"""A rosbag2 in MCAP storage, as ``ros2 bag record`` writes one: a folder with ``<name>_0.mcap``
(profile ``ros2``; each topic a channel of CDR messages whose schema is its type's definition in
``ros2msg`` form) and ``metadata.yaml`` (rosbag2's version 8: the topics with their types, type
hashes and message counts, the bag's start and duration)."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from mcap.writer import Writer

from syrepoe.services.ros2.cdr import encode
from syrepoe.services.ros2.schema import msg_definition, ros_name, type_hash


@dataclass
class _Topic:
    channel: int
    ros_type: type
    count: int = 0


class BagWriter:
    """Writes the bag in folder ``path`` (made; ValueError if it exists: a bag is never
    overwritten). :meth:`write` a message at a time, in any order of time; :meth:`close` writes
    the metadata."""

    def __init__(self, path: Path, distro: str = "jazzy") -> None:
        if path.exists():
            raise ValueError(f"--out {path}: exists already (a bag is written to a new folder)")
        path.mkdir(parents=True)
        self.path, self.distro = path, distro
        self.file_name = f"{path.name}_0.mcap"
        self._file = (path / self.file_name).open("wb")
        self._mcap = Writer(self._file)
        self._mcap.start(profile="ros2", library="syrepoe")
        self._schemas: dict[type, int] = {}
        self._topics: dict[str, _Topic] = {}
        self.first: int | None = None
        self.last = 0

    def write(self, topic: str, message: Any, stamp_ns: int) -> None:
        """``message`` (a ROS 2 type of :mod:`.interfaces`) on ``topic`` at ``stamp_ns``."""
        cls = type(message)
        entry = self._topics.get(topic)
        if entry is None:
            if cls not in self._schemas:
                self._schemas[cls] = self._mcap.register_schema(ros_name(cls), "ros2msg",
                                                                msg_definition(cls).encode("utf-8"))
            entry = self._topics[topic] = _Topic(self._mcap.register_channel(topic, "cdr", self._schemas[cls]), cls)
        elif cls is not entry.ros_type:
            raise TypeError(f"{topic} carries {ros_name(entry.ros_type)}, not {ros_name(cls)}")
        self._mcap.add_message(entry.channel, log_time=stamp_ns, data=encode(message), publish_time=stamp_ns,
                               sequence=entry.count)
        entry.count += 1
        self.first = stamp_ns if self.first is None else min(self.first, stamp_ns)
        self.last = max(self.last, stamp_ns)

    @property
    def counts(self) -> dict[str, int]:
        """The messages written, by topic."""
        return {name: t.count for name, t in self._topics.items()}

    def close(self) -> None:
        """Finishes the MCAP file and writes ``metadata.yaml``."""
        self._mcap.finish()  # type: ignore[no-untyped-call]  # mcap's own annotations leave it out
        self._file.close()
        start = self.first or 0
        total = sum(t.count for t in self._topics.values())

        def q(text: str) -> str:  # a YAML string: JSON's quoting is YAML's
            return json.dumps(text)

        topics = "".join(
            f"    - topic_metadata:\n        name: {q(name)}\n        type: {q(ros_name(t.ros_type))}\n"
            f"        serialization_format: cdr\n        offered_qos_profiles: {q('')}\n"
            f"        type_description_hash: {q(type_hash(t.ros_type))}\n      message_count: {t.count}\n"
            for name, t in self._topics.items())
        (self.path / "metadata.yaml").write_text(
            "rosbag2_bagfile_information:\n  version: 8\n  storage_identifier: mcap\n"
            f"  duration:\n    nanoseconds: {self.last - start}\n"
            f"  starting_time:\n    nanoseconds_since_epoch: {start}\n  message_count: {total}\n"
            f"  topics_with_message_count:\n{topics}"
            f"  compression_format: {q('')}\n  compression_mode: {q('')}\n"
            f"  relative_file_paths:\n    - {q(self.file_name)}\n"
            f"  files:\n    - path: {q(self.file_name)}\n"
            f"      starting_time:\n        nanoseconds_since_epoch: {start}\n"
            f"      duration:\n        nanoseconds: {self.last - start}\n      message_count: {total}\n"
            f"  custom_data: ~\n  ros_distro: {q(self.distro)}\n", encoding="utf-8")
