"""The stack's messages as ROS 2 messages (without Zenoh)."""

from __future__ import annotations

import json

import msgspec

from syrepoe.services.ros2 import convert
from syrepoe.services.ros2.interfaces import Marker
from syrepoe.shared.messages import (
    CameraFrame,
    ObjectState,
    Observation,
    ReasonerState,
    RowState,
    WorldModelState,
)
from syrepoe.shared.recording import BORDER_BLOCKED, FILL
from syrepoe.shared.shelves import grid_shelf

SHELF = grid_shelf(2, 3)


def test_the_image_and_its_intrinsics() -> None:
    frame = CameraFrame(4, 12.5, 3, 2, 600.0, 610.0, 1.5, 1.0, bytes([0, 50, 100, 150, 200, 250]))
    image = convert.image(frame)
    assert (image.width, image.height, image.step, image.encoding, image.data) == (3, 2, 3, "mono8", frame.pixels)
    assert (image.header.frame_id, image.header.stamp.sec, image.header.stamp.nanosec) == ("camera", 12, 500_000_000)
    info = convert.camera_info(frame)
    assert info.k == (600.0, 0.0, 1.5, 0.0, 610.0, 1.0, 0.0, 0.0, 1.0) and info.p[:3] == (600.0, 0.0, 1.5)
    assert (info.width, info.height, info.distortion_model, info.d) == (3, 2, "plumb_bob", [0.0] * 5)


def test_the_detections_in_the_shelf_frame() -> None:
    poses = convert.detections(Observation(3.0, ((0.05, 0.03), (0.15, 0.09))), SHELF)
    assert poses.header.frame_id == "shelf"
    assert [(p.position.x, p.position.y, p.position.z) for p in poses.poses] == [
        (0.05, 0.03, SHELF.object_type.height / 2), (0.15, 0.09, SHELF.object_type.height / 2)]


def _state() -> ReasonerState:
    objects = (ObjectState("object_1", 0.05, 0.03, True, "sight", 1.0, sigma=(0.002, 0.004)),
               ObjectState("object_2", 0.05, 0.09, False, "inference", 2.0),
               ObjectState("object_3", 0.15, 0.03, None, "action", 2.0, existence=0.5))
    rows = (RowState(0, 0.05, 2, 3, True, True), RowState(1, 0.15, 1, 3, True, False))
    return ReasonerState(5, 5, WorldModelState(objects, rows, False, ()), t=7.25)


def test_every_belief_a_box_in_the_thesis_colours_with_its_words() -> None:
    markers = convert.world_model(_state(), SHELF).markers
    assert markers[0].action == Marker.DELETEALL and markers[0].ns == ""  # the last state's go first
    boxes = [m for m in markers if m.ns == "beliefs"]
    assert [(b.pose.position.x, b.pose.position.y, b.type) for b in boxes] == [
        (0.05, 0.03, Marker.CUBE), (0.05, 0.09, Marker.CUBE), (0.15, 0.03, Marker.CUBE)]
    ot = SHELF.object_type
    assert (boxes[0].scale.x, boxes[0].scale.y, boxes[0].scale.z) == (ot.width, ot.depth, ot.height)
    colours = [tuple(round(c * 255) for c in (b.color.r, b.color.g, b.color.b)) for b in boxes]
    assert colours == [FILL["sight"], BORDER_BLOCKED, FILL["action"]]
    assert [round(b.color.a, 2) for b in boxes] == [0.9, 0.9, 0.6]  # the less likely to be there, the fainter
    assert [m.text for m in markers if m.ns == "labels"] == [
        "object_1: seen", "object_2: inferred, blocked", "object_3: moved"]
    (ellipse,) = [m for m in markers if m.ns == "uncertainty"]  # only object_1's pose has its sigma
    assert (ellipse.type, ellipse.scale.x, ellipse.scale.y) == (Marker.CYLINDER, 0.008, 0.016)
    assert {m.header.frame_id for m in markers} == {"shelf"} and markers[1].header.stamp.sec == 7


def test_the_shelf_state_as_json() -> None:
    data = json.loads(convert.shelf_state(_state(), SHELF).data)
    assert data == {"shelf": SHELF.name, "t": 7.25, "done": False, "objects": 3, "rows": [
        {"index": 0, "count": 2, "capacity": 3, "front_occupied": True, "front_blocked": True},
        {"index": 1, "count": 1, "capacity": 3, "front_occupied": True, "front_blocked": False}]}


def test_the_frames_world_shelf_camera_as_the_world_says() -> None:
    bare = CameraFrame(4, 12.5, 1, 1, 600.0, 600.0, 0.0, 0.0, b"\x00")
    assert convert.shelf_transform(bare) is None and convert.camera_transform(bare) is None  # not said: none
    posed = msgspec.structs.replace(bare, camera_pose=(0.15, -0.45, 0.1, -0.5, 0.5, -0.5, 0.5),
                                    shelf_pose=(1.0, 2.0, 0.3, 0.0, 0.0, 0.6, 0.8))
    static = convert.shelf_transform(posed)
    assert static is not None
    (shelf,) = static.transforms
    assert (shelf.header.frame_id, shelf.child_frame_id, shelf.transform.translation.x,
            shelf.transform.rotation.z) == ("world", "shelf", 1.0, 0.6)
    moving = convert.camera_transform(posed)
    assert moving is not None
    (camera,) = moving.transforms
    assert (camera.header.frame_id, camera.child_frame_id, camera.transform.translation.y,
            camera.transform.rotation.w, camera.header.stamp.sec) == ("shelf", "camera", -0.45, 0.5, 12)
