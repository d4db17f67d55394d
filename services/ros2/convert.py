"""What the stack's messages are as ROS 2 messages (no Zenoh here: the bridge service sends them).

Frames: ``world`` is the world's (the robot's base in PyBullet, the knowledge base's frame of the
shelf's location in the kinematic world); ``shelf`` the shelf's own frame as the rest of the stack
uses it (x across the shelf from its left wall, y into it from its open front, z up from its
floor, metres); ``camera`` the camera's optical frame (z along the line of sight, x right, y down
in the image), the frame of the image and its intrinsics.
"""

from __future__ import annotations

import functools
import json
import math
from collections.abc import Callable
from typing import Any

from syrepoe.services.ros2.interfaces import (
    CameraInfo,
    ColorRGBA,
    Header,
    Image,
    JointState,
    Marker,
    MarkerArray,
    Point,
    Pose,
    PoseArray,
    Quaternion,
    String,
    TFMessage,
    Time,
    Transform,
    TransformStamped,
    Vector3,
)
from syrepoe.shared.messages import CameraFrame, JointTrajectory, Observation, ReasonerState, ShelfSpec
from syrepoe.shared.recording import BORDER_BLOCKED, DETECTION_WORDS, FILL

WORLD_FRAME, SHELF_FRAME, CAMERA_FRAME = "world", "shelf", "camera"


def _colour(rgb: tuple[int, int, int], alpha: float) -> ColorRGBA:
    return ColorRGBA(rgb[0] / 255.0, rgb[1] / 255.0, rgb[2] / 255.0, alpha)


def image(frame: CameraFrame) -> Image:
    """The camera's grey image (``mono8``), in the camera frame at the frame's time."""
    return Image(Header(Time.of(frame.t), CAMERA_FRAME), frame.height, frame.width, "mono8", 0, frame.width,
                 frame.pixels)


def camera_info(frame: CameraFrame) -> CameraInfo:
    """The image's pinhole intrinsics (no distortion: the worlds render an ideal pinhole)."""
    k = (frame.fx, 0.0, frame.cx, 0.0, frame.fy, frame.cy, 0.0, 0.0, 1.0)
    p = (frame.fx, 0.0, frame.cx, 0.0, 0.0, frame.fy, frame.cy, 0.0, 0.0, 0.0, 1.0, 0.0)
    return CameraInfo(Header(Time.of(frame.t), CAMERA_FRAME), frame.height, frame.width, "plumb_bob", [0.0] * 5, k,
                      (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0), p)


def _transform(t: Time, parent: str, child: str, pose: tuple[float, ...]) -> TransformStamped:
    x, y, z, qx, qy, qz, qw = pose
    return TransformStamped(Header(t, parent), child, Transform(Vector3(x, y, z), Quaternion(qx, qy, qz, qw)))


def shelf_transform(frame: CameraFrame) -> TFMessage | None:
    """``world`` -> ``shelf`` (for /tf_static), where the world says the shelf is; None if it does not."""
    if frame.shelf_pose is None:
        return None
    return TFMessage([_transform(Time.of(frame.t), WORLD_FRAME, SHELF_FRAME, frame.shelf_pose)])


def camera_transform(frame: CameraFrame) -> TFMessage | None:
    """``shelf`` -> ``camera`` (for /tf) at the image's time; None if the world does not say."""
    if frame.camera_pose is None:
        return None
    return TFMessage([_transform(Time.of(frame.t), SHELF_FRAME, CAMERA_FRAME, frame.camera_pose)])


def joint_state(joints: JointTrajectory, i: int) -> JointState:
    """Sample ``i`` of an action's joints as a JointState at its time (what the world does not
    model stays empty: the kinematic world's positions)."""
    return JointState(Header(Time.of(joints.times[i])), list(joints.names),
                      list(joints.positions[i]) if joints.positions else [], [],
                      list(joints.efforts[i]) if joints.efforts else [])


Bridged = tuple[str, float, Callable[[], Any]]
"""A ROS 2 message the bridge publishes: its topic as :data:`syrepoe.services.ros2.service.TOPICS`
names it, its time (s), and how to make it (None: the world did not say, say a camera's pose).
Made only when asked for: a message nobody hears is never built nor encoded."""


def bridged(message: CameraFrame | JointTrajectory | Observation | ReasonerState, shelf: ShelfSpec | None
            ) -> list[Bridged]:
    """What the bridge publishes for one message of the stack (the live bridge and an exported bag
    alike); the poses and the beliefs need the shelf's object size: none without a shelf."""
    if isinstance(message, JointTrajectory):
        return [("joint_states", t, functools.partial(joint_state, message, i)) for i, t in enumerate(message.times)]
    if isinstance(message, CameraFrame):
        return [("/tf_static", message.t, functools.partial(shelf_transform, message)),
                ("/tf", message.t, functools.partial(camera_transform, message)),
                ("camera/image_raw", message.t, functools.partial(image, message)),
                ("camera/camera_info", message.t, functools.partial(camera_info, message))]
    if shelf is None:
        return []
    if isinstance(message, Observation):
        return [("detections", message.t, functools.partial(detections, message, shelf))]
    return [("world_model", message.t, functools.partial(world_model, message, shelf)),
            ("shelf_state", message.t, functools.partial(shelf_state, message, shelf))]


def detections(observation: Observation, shelf: ShelfSpec) -> PoseArray:
    """Perception's poses in the shelf frame, each at its object's half height (a seen pose is a
    place on the floor; the markers say nothing of orientation: the identity)."""
    z = shelf.object_type.height / 2
    return PoseArray(Header(Time.of(observation.t), SHELF_FRAME),
                     [Pose(Point(x, y, z)) for x, y in observation.poses])


def world_model(state: ReasonerState, shelf: ShelfSpec) -> MarkerArray:
    """Every belief as a box in the thesis' colours (green seen, blue inferred, yellow moved; red
    where it is not manipulable), its id and detection method as text above it, and where the
    model has it, the pose's 2-sigma ellipse as a flat cylinder. The first marker deletes the
    last state's (a belief that went must not stay in a viewer)."""
    t, ot = Time.of(state.t), shelf.object_type
    header = Header(t, SHELF_FRAME)
    markers = [Marker(header, "", action=Marker.DELETEALL)]  # no namespace: every namespace's
    for k, o in enumerate(state.state.objects):
        rgb = BORDER_BLOCKED if o.manipulable is False else FILL[o.detection]
        centre = Point(o.x, o.y, ot.height / 2)
        markers.append(Marker(header, "beliefs", k, Marker.CUBE, Marker.ADD, Pose(centre),
                              Vector3(ot.width, ot.depth, ot.height), _colour(rgb, 0.3 + 0.6 * o.existence)))
        words = f"{o.id}: {DETECTION_WORDS[o.detection]}" + ("" if o.manipulable is not False else ", blocked")
        markers.append(Marker(header, "labels", k, Marker.TEXT_VIEW_FACING, Marker.ADD,
                              Pose(Point(o.x, o.y, ot.height + 0.02)), Vector3(0.0, 0.0, 0.015),
                              ColorRGBA(1.0, 1.0, 1.0, 1.0), text=words))
        if o.sigma is not None:
            sx, sy = (max(2.0 * s, 1e-4) for s in o.sigma)
            markers.append(Marker(header, "uncertainty", k, Marker.CYLINDER, Marker.ADD, Pose(Point(o.x, o.y, 0.001)),
                                  Vector3(2.0 * sx, 2.0 * sy, 0.002), _colour(FILL[o.detection], 0.5)))
    return MarkerArray(markers)


def shelf_state(state: ReasonerState, shelf: ShelfSpec) -> String:
    """The rows as the planner sees them and the shelf's state, as JSON in a std_msgs/String (no
    standard message holds a row abstraction; a string of JSON needs no package on the ROS 2
    side): ``{"shelf", "t", "done", "rows": [{"index", "count", "capacity", "front_occupied",
    "front_blocked"}], "objects": N}``."""
    rows = [{"index": r.index, "count": r.count, "capacity": r.capacity, "front_occupied": r.front_occupied,
             "front_blocked": r.front_blocked} for r in state.state.rows]
    t = state.t if math.isfinite(state.t) else 0.0
    return String(json.dumps({"shelf": shelf.name, "t": t, "done": state.state.done, "rows": rows,
                              "objects": len(state.state.objects)}, separators=(",", ":")))
