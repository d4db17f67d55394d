"""The ROS 2 bridge: the stack as one ROS 2 node on the same Zenoh network, in rmw_zenoh's wire
format (:mod:`.rmw_zenoh`), so that ROS 2 tools on a host with rmw_zenoh see it as one of their own.

It hears the arm's camera (``arm/camera``) and joints (``arm/joints``), perception's poses
(``perception/observation``) and the world model (``reasoner/state``), and publishes, under the
node's namespace (``/syrepoe/<robot>`` unless ``ros2.namespace`` says otherwise), on domain
``ros2.domain_id``:

- ``joint_states`` (sensor_msgs/msg/JointState: each sample of the arm's joints),
- ``camera/image_raw`` (sensor_msgs/msg/Image, mono8) and ``camera/camera_info``,
- ``detections`` (geometry_msgs/msg/PoseArray, shelf frame),
- ``world_model`` (visualization_msgs/msg/MarkerArray: each belief a box in the thesis' colours,
  its id and detection method as text, its pose's 2-sigma ellipse),
- ``shelf_state`` (std_msgs/msg/String holding JSON: the rows and done),
- ``/tf`` (shelf -> camera, with each image) and ``/tf_static`` (world -> shelf), tf2_msgs/msg/TFMessage.

Its ROS 2 graph entities are liveliness tokens: the node and one per publisher. It publishes on
ROS 2 keys outside the stack's own (``syrepoe/...``) with the session itself: the table's rows
cover the stack's keys.
"""

from __future__ import annotations

import argparse
import logging
import re
import sys
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import zenoh

from syrepoe.services.ros2 import convert
from syrepoe.services.ros2.cdr import encode
from syrepoe.services.ros2.interfaces import CameraInfo, Image, JointState, MarkerArray, PoseArray, String, TFMessage
from syrepoe.services.ros2.rmw_zenoh import DEFAULT_QOS, LATCHED_QOS, NodeName, QoS, attachment, gid_of, topic_key
from syrepoe.services.ros2.schema import ros_name
from syrepoe.shared.config import Ros2Settings, StackConfig
from syrepoe.shared.messages import CameraFrame, JointTrajectory, Observation, ReasonerState, ShelfSpec
from syrepoe.shared.node import Node, Received
from syrepoe.shared.service import serve, service_parser
from syrepoe.shared.stack import ROS2_STACK

log = logging.getLogger("syrepoe.ros2")

# (relative topic name, ROS 2 type): what the node publishes, in the order of its entity ids
TOPICS: tuple[tuple[str, type, QoS], ...] = (
    ("joint_states", JointState, DEFAULT_QOS),
    ("camera/image_raw", Image, DEFAULT_QOS),
    ("camera/camera_info", CameraInfo, DEFAULT_QOS),
    ("detections", PoseArray, DEFAULT_QOS),
    ("world_model", MarkerArray, DEFAULT_QOS),
    ("shelf_state", String, DEFAULT_QOS),
    ("/tf", TFMessage, DEFAULT_QOS),
    # as tf2 declares it; there is no publication cache for a late subscriber: it comes with every image
    ("/tf_static", TFMessage, LATCHED_QOS),
)


@dataclass(frozen=True)
class Ros2Config:
    """The bridge's settings (``[ros2]``), the robot's name (the default namespace) and the shelf
    (for the objects' size; None until one is given)."""

    settings: Ros2Settings
    robot: str
    shelf: ShelfSpec | None = None

    @property
    def namespace(self) -> str:
        """``ros2.namespace``, or ``/syrepoe/<robot>`` (a ROS 2 name takes no ``-``: ``_`` instead)."""
        return self.settings.namespace or f"/syrepoe/{re.sub(r'[^A-Za-z0-9_]', '_', self.robot)}"


class RosPublisher:
    """One ROS 2 publisher: a Zenoh publisher on its rmw_zenoh key, its liveliness token, its GID
    and its sequence number (from 1)."""

    def __init__(self, session: zenoh.Session, node: NodeName, entity_id: int, relative: str, ros_type: type,
                 qos: QoS = DEFAULT_QOS) -> None:
        self.name = node.fully_qualified(relative)
        self.key = topic_key(node.domain, self.name, ros_type)
        self.token_key = node.entity_token(entity_id, "MP", self.name, ros_type, qos)
        self.gid = gid_of(self.token_key)
        self.ros_type = ros_type
        self.seq = 0
        # undeclared in reverse order on close (Zenoh's own objects: not typed)
        self.pub = session.declare_publisher(self.key, congestion_control=zenoh.CongestionControl.BLOCK)
        self.declared: list[Any] = [self.pub, session.liveliness().declare_token(self.token_key)]

    @property
    def wanted(self) -> bool:
        """Whether any subscriber matches (Zenoh knows it from the subscribers' declarations): a
        message nobody hears is not encoded (an image is the bridge's largest cost)."""
        status: Any = self.pub.matching_status  # a MatchingStatus (zenoh's stub says bool)
        return bool(status.matching)

    def put(self, message: Any) -> None:
        """``message`` in CDR with its attachment."""
        if type(message) is not self.ros_type:
            raise TypeError(f"{self.name} carries {ros_name(self.ros_type)}, not {type(message).__name__}")
        self.seq += 1
        self.pub.put(encode(message), attachment=attachment(self.seq, self.gid))

    def undeclare(self) -> None:
        while self.declared:
            self.declared.pop().undeclare()


class Ros2Bridge:
    """The node's publishers and the shelf; each message heard becomes its ROS 2 messages."""

    def __init__(self, node: Node, config: Ros2Config) -> None:
        self.node, self.config = node, config
        keys = node.keys
        self.inbox = node.subscribe(keys.camera, CameraFrame)
        node.subscribe(keys.observation, Observation, self.inbox)
        node.subscribe(keys.topic("arm/joints"), JointTrajectory, self.inbox)
        node.subscribe(keys.topic("reasoner/state"), ReasonerState, self.inbox)
        s = config.settings
        self.ros_node = NodeName(s.domain_id, config.namespace, s.node_name, str(node.session.info.zid()))
        self.node_token: Any = node.session.liveliness().declare_token(self.ros_node.node_token())
        self.publishers = {name: RosPublisher(node.session, self.ros_node, k + 1, name, t, qos)
                           for k, (name, t, qos) in enumerate(TOPICS)}

    def handle(self, received: Received[CameraFrame | JointTrajectory | Observation | ReasonerState]) -> None:
        m = received.message
        shelf = self.config.shelf
        if isinstance(m, JointTrajectory):
            publisher = self.publishers["joint_states"]
            if publisher.wanted:
                for state in convert.joint_states(m):
                    publisher.put(state)
        elif isinstance(m, CameraFrame):
            self._send("/tf_static", lambda: convert.shelf_transform(m))
            self._send("/tf", lambda: convert.camera_transform(m))
            self._send("camera/image_raw", lambda: convert.image(m))
            self._send("camera/camera_info", lambda: convert.camera_info(m))
        elif shelf is None:
            return  # poses and beliefs need the objects' size: nothing to say of them yet
        elif isinstance(m, Observation):
            self._send("detections", lambda: convert.detections(m, shelf))
        else:
            self._send("world_model", lambda: convert.world_model(m, shelf))
            self._send("shelf_state", lambda: convert.shelf_state(m, shelf))

    def _send(self, topic: str, make: Callable[[], Any]) -> None:
        """``make()``'s message on ``topic``, if anyone listens and there is one."""
        publisher = self.publishers[topic]
        if publisher.wanted and (message := make()) is not None:
            publisher.put(message)

    def close(self) -> None:
        for p in self.publishers.values():
            p.undeclare()
        self.node_token.undeclare()


def run(node: Node, config: Ros2Config) -> int:
    """Bridges until ``node.stop``."""
    bridge = Ros2Bridge(node, config)
    log.info("ROS 2 node %s/%s on domain %d", config.namespace, config.settings.node_name, config.settings.domain_id)
    node.ready()
    try:
        with node:
            node.run(bridge.inbox, bridge.handle)
    finally:
        bridge.close()
    return 0


def main(argv: list[str] | None = None) -> int:
    ap = service_parser("ros2", __doc__, stack=ROS2_STACK)

    def configure(args: argparse.Namespace, shelf: ShelfSpec | None, settings: StackConfig) -> Ros2Config:
        return Ros2Config(settings.ros2, args.robot, shelf)

    return serve("ros2", ap, argv, configure, run, stack=ROS2_STACK)


if __name__ == "__main__":
    sys.exit(main())
