"""The bridge's ROS 2 types against independent implementations: every type hash against rosbags'
type stores and ros2-pyterfaces (and the values ROS 2 prints, where independent projects quote
them), every CDR encoding decoded field by field by rosbags and by Foxglove's mcap-ros2-support."""

from __future__ import annotations

import dataclasses
import importlib
import inspect
import math
from typing import Any

import pytest
from mcap_ros2._dynamic import generate_dynamic
from ros2_pyterfaces.core.description import hash_rihs01
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from syrepoe.services.ros2 import interfaces as ros
from syrepoe.services.ros2.cdr import encode
from syrepoe.services.ros2.schema import dds_type_name, ros_name, type_hash

TYPES: list[type] = [c for _, c in inspect.getmembers(ros, inspect.isclass) if hasattr(c, "ROS_TYPE")]
MESSAGES = [c for c in TYPES if "/msg/" in ros_name(c)]
STORES = {"jazzy": Stores.ROS2_JAZZY, "kilted": Stores.ROS2_KILTED, "lyrical": Stores.ROS2_LYRICAL}
TRIGGER_SRV = "---\nbool success\nstring message\n"


def typestore(distro: str = "jazzy") -> Any:
    """rosbags' type store of ``distro``, with std_srvs/srv/Trigger's request and response (rosbags
    has no std_srvs)."""
    store = get_typestore(STORES[distro])
    for name, text in (("Trigger_Request", ""), ("Trigger_Response", "bool success\nstring message")):
        (definition,) = get_types_from_msg(text, f"std_srvs/msg/{name}").values()  # rosbags reads .msg only
        store.register({f"std_srvs/srv/{name}": definition})
    return store


def test_the_hashes_ros2_itself_prints() -> None:
    """Fixed points quoted by rmw_zenoh's design document (String) and by many independent
    implementations (Trigger, ServiceEventInfo: a .msg ``char[16]`` is ``uint8[16]`` to ROS 2)."""
    assert type_hash(ros.String) == "RIHS01_df668c740482bbd48fb39d76a70dfd4bd59db1288021743503259e948f6b1a18"
    assert type_hash(ros.Trigger) == "RIHS01_eeff2cd6fa5ad9d27cdf4dec64818317839b62f212a91e6b5304b634b2062c5f"
    assert type_hash(ros.ServiceEventInfo) == \
        "RIHS01_41bcbbe07a75c9b52bc96bfd5c24d7f0fc0a08c0cb7921b3373c5732345a6f45"
    assert dds_type_name("std_srvs/srv/Trigger") == "std_srvs::srv::dds_::Trigger_"


@pytest.mark.parametrize("distro", sorted(STORES))
def test_every_message_hashes_as_rosbags_says_in_each_distribution(distro: str) -> None:
    store = get_typestore(STORES[distro])
    # (rosbags hashes a .msg char as char, where ROS 2 reads uint8: ServiceEventInfo is checked above)
    assert {ros_name(c): type_hash(c) for c in MESSAGES if c is not ros.ServiceEventInfo} == \
        {ros_name(c): store.hash_rihs01(ros_name(c)) for c in MESSAGES if c is not ros.ServiceEventInfo}


@pytest.mark.parametrize("cls", [c for c in TYPES if c is not ros.TFMessage], ids=ros_name)
def test_every_type_hashes_as_ros2_pyterfaces_says(cls: type) -> None:
    """(ros2-pyterfaces has no tf2_msgs: TFMessage is checked against rosbags above.)"""
    package, kind, name = ros_name(cls).split("/")
    module = importlib.import_module(f"ros2_pyterfaces.core.{package}.{kind}")
    assert type_hash(cls) == hash_rihs01(getattr(module, name))


def _samples() -> list[Any]:
    h = ros.Header(ros.Time(1_765_000_000, 123_456_789), "shelf")
    return [
        ros.String("héllo, shelf"),
        ros.JointState(h, ["panda_joint1", "panda_joint2"], [0.1, -1.2], [], [3.5, -0.25]),
        ros.Image(h, 2, 3, "mono8", 0, 3, bytes([0, 1, 2, 253, 254, 255])),
        ros.CameraInfo(h, 480, 640, "plumb_bob", [0.0] * 5, (620.0, 0.0, 320.0, 0.0, 620.0, 240.0, 0.0, 0.0, 1.0),
                       (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0), tuple(float(i) for i in range(12)), 1, 2,
                       ros.RegionOfInterest(1, 2, 3, 4, True)),
        ros.PoseArray(h, [ros.Pose(ros.Point(0.075, 0.03, 0.1)), ros.Pose(ros.Point(-1.0, 2.5, 0.0),
                                                                         ros.Quaternion(0.0, 0.0, 0.6, 0.8))]),
        ros.MarkerArray([ros.Marker(h, "", action=ros.Marker.DELETEALL),
                         ros.Marker(h, "beliefs", 7, ros.Marker.CUBE, ros.Marker.ADD, ros.Pose(ros.Point(1, 2, 3)),
                                    ros.Vector3(0.06, 0.06, 0.2), ros.ColorRGBA(0.2, 0.7, 0.3, 0.9),
                                    ros.Duration(1, 5), True, [ros.Point(1, 1, 1)], [ros.ColorRGBA(1, 0, 0, 1)],
                                    "res", ros.CompressedImage(h, "jpeg", b"\xff\xd8"),
                                    [ros.UVCoordinate(0.5, 0.25)], "object_7: seen", "mesh",
                                    ros.MeshFile("a.stl", b"\x01\x02"), True)]),
        ros.TFMessage([ros.TransformStamped(h, "camera", ros.Transform(ros.Vector3(0.15, -0.45, 0.1),
                                                                       ros.Quaternion(0.5, -0.5, 0.5, -0.5)))]),
        ros.TriggerResponse(True, "stocked: 6 actions"),
        ros.TriggerRequest(),
    ]


def _plain(value: Any) -> Any:
    """A message as nested lists and dicts of plain values, for a field-by-field comparison."""
    if hasattr(value, "__msgtype__"):  # rosbags'
        return {f.name: _plain(getattr(value, f.name)) for f in dataclasses.fields(value)
                if f.name != "__msgtype__" and not f.name.isupper()}  # its constants are fields
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        fields = {f.name: _plain(getattr(value, f.name)) for f in dataclasses.fields(value)}
        return fields or {"structure_needs_at_least_one_member": 0}
    if hasattr(value, "_type"):  # mcap-ros2-support's
        return {k: _plain(getattr(value, k)) for k in value.__slots__}
    if isinstance(value, (bytes, bytearray)):
        return list(value)
    if hasattr(value, "tolist"):  # numpy arrays (rosbags' numeric arrays)
        return _plain(value.tolist())
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, float):
        return round(value, 5) if math.isfinite(value) else value
    return value


@pytest.mark.parametrize("message", _samples(), ids=lambda m: m.ROS_TYPE)
def test_every_encoding_reads_back_in_rosbags_field_by_field(message: Any) -> None:
    store = typestore()
    data = encode(message)
    assert data[:4] == b"\x00\x01\x00\x00"  # CDR, little-endian
    decoded = store.deserialize_cdr(data, message.ROS_TYPE)
    assert _plain(decoded) == _plain(message)
    assert bytes(store.serialize_cdr(decoded, message.ROS_TYPE)) == data  # and rosbags writes the same bytes


@pytest.mark.parametrize("message", [m for m in _samples() if "/srv/" not in m.ROS_TYPE], ids=lambda m: m.ROS_TYPE)
def test_every_encoding_reads_back_in_foxgloves_decoder(message: Any) -> None:
    definition, _ = get_typestore(Stores.ROS2_JAZZY).generate_msgdef(message.ROS_TYPE, ros_version=2)
    decoders = generate_dynamic(message.ROS_TYPE, definition)
    decoded = decoders[message.ROS_TYPE](encode(message))
    assert _plain(decoded) == _plain(message)


def test_a_value_the_type_cannot_hold_is_refused_naming_the_field() -> None:
    with pytest.raises(ValueError, match=r"sensor_msgs/msg/Image.height: -1 is not a uint32"):
        encode(ros.Image(height=-1))
    with pytest.raises(ValueError, match=r"sensor_msgs/msg/CameraInfo.k: expected 9 elements, got 3"):
        encode(ros.CameraInfo(k=(1.0, 2.0, 3.0)))
    with pytest.raises(ValueError, match=r"std_srvs/srv/Trigger_Event.request: at most 1 elements, got 2"):
        encode(ros.TriggerEvent(request=(ros.TriggerRequest(), ros.TriggerRequest())))
    with pytest.raises(ValueError, match=r"std_msgs/msg/String.data: expected a string, got int"):
        encode(ros.String(7))  # type: ignore[arg-type]
