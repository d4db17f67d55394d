"""The ROS 2 types the bridge speaks, as ROS 2 Jazzy defines them (common_interfaces,
rcl_interfaces, geometry2): each field in its ``.msg`` file's order with its ROS 2 type (see
:mod:`.schema`). Constants of a ``.msg`` (e.g. Marker's CUBE) are class constants: a type
description holds fields only, so they do not enter the type hash.

Checked against two independent implementations: every type's hash against rosbags' Jazzy
type store and ros2-pyterfaces, and every encoding decoded by rosbags and by Foxglove's
mcap-ros2-support (tests/ros2/test_interfaces.py).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Annotated, ClassVar

from syrepoe.services.ros2.schema import (
    BOOL,
    FLOAT32,
    FLOAT64,
    INT32,
    INT64,
    STRING,
    UINT8,
    UINT32,
    Arr,
    Seq,
)

Str = Annotated[str, STRING]
F32 = Annotated[float, FLOAT32]
F64 = Annotated[float, FLOAT64]
I32 = Annotated[int, INT32]
U32 = Annotated[int, UINT32]
U8 = Annotated[int, UINT8]
Bool = Annotated[bool, BOOL]
Bytes = Annotated[bytes, Seq(UINT8)]
F64s = Annotated[list[float], Seq(FLOAT64)]


@dataclass(frozen=True)
class Time:
    ROS_TYPE: ClassVar[str] = "builtin_interfaces/msg/Time"
    sec: I32 = 0
    nanosec: U32 = 0

    @staticmethod
    def of(seconds: float) -> Time:
        """``seconds`` (since the epoch, or of simulated time) as ROS 2 time."""
        ns = max(0, round(seconds * 1e9))
        return Time(ns // 1_000_000_000, ns % 1_000_000_000)


@dataclass(frozen=True)
class Duration:
    ROS_TYPE: ClassVar[str] = "builtin_interfaces/msg/Duration"
    sec: I32 = 0
    nanosec: U32 = 0


@dataclass(frozen=True)
class Header:
    ROS_TYPE: ClassVar[str] = "std_msgs/msg/Header"
    stamp: Time = Time()
    frame_id: Str = ""


@dataclass(frozen=True)
class String:
    ROS_TYPE: ClassVar[str] = "std_msgs/msg/String"
    data: Str = ""


@dataclass(frozen=True)
class ColorRGBA:
    ROS_TYPE: ClassVar[str] = "std_msgs/msg/ColorRGBA"
    r: F32 = 0.0
    g: F32 = 0.0
    b: F32 = 0.0
    a: F32 = 0.0


@dataclass(frozen=True)
class Point:
    ROS_TYPE: ClassVar[str] = "geometry_msgs/msg/Point"
    x: F64 = 0.0
    y: F64 = 0.0
    z: F64 = 0.0


@dataclass(frozen=True)
class Quaternion:
    ROS_TYPE: ClassVar[str] = "geometry_msgs/msg/Quaternion"
    x: F64 = 0.0
    y: F64 = 0.0
    z: F64 = 0.0
    w: F64 = 1.0


@dataclass(frozen=True)
class Pose:
    ROS_TYPE: ClassVar[str] = "geometry_msgs/msg/Pose"
    position: Point = Point()
    orientation: Quaternion = Quaternion()


@dataclass(frozen=True)
class PoseArray:
    ROS_TYPE: ClassVar[str] = "geometry_msgs/msg/PoseArray"
    header: Header = Header()
    poses: list[Pose] = field(default_factory=list)


@dataclass(frozen=True)
class Vector3:
    ROS_TYPE: ClassVar[str] = "geometry_msgs/msg/Vector3"
    x: F64 = 0.0
    y: F64 = 0.0
    z: F64 = 0.0


@dataclass(frozen=True)
class Transform:
    ROS_TYPE: ClassVar[str] = "geometry_msgs/msg/Transform"
    translation: Vector3 = Vector3()
    rotation: Quaternion = Quaternion()


@dataclass(frozen=True)
class TransformStamped:
    ROS_TYPE: ClassVar[str] = "geometry_msgs/msg/TransformStamped"
    header: Header = Header()
    child_frame_id: Str = ""
    transform: Transform = Transform()


@dataclass(frozen=True)
class TFMessage:
    ROS_TYPE: ClassVar[str] = "tf2_msgs/msg/TFMessage"
    transforms: list[TransformStamped] = field(default_factory=list)


@dataclass(frozen=True)
class JointState:
    ROS_TYPE: ClassVar[str] = "sensor_msgs/msg/JointState"
    header: Header = Header()
    name: Annotated[list[str], Seq(STRING)] = field(default_factory=list)
    position: F64s = field(default_factory=list)
    velocity: F64s = field(default_factory=list)
    effort: F64s = field(default_factory=list)


@dataclass(frozen=True)
class Image:
    ROS_TYPE: ClassVar[str] = "sensor_msgs/msg/Image"
    header: Header = Header()
    height: U32 = 0
    width: U32 = 0
    encoding: Str = ""
    is_bigendian: U8 = 0
    step: U32 = 0
    data: Bytes = b""


@dataclass(frozen=True)
class RegionOfInterest:
    ROS_TYPE: ClassVar[str] = "sensor_msgs/msg/RegionOfInterest"
    x_offset: U32 = 0
    y_offset: U32 = 0
    height: U32 = 0
    width: U32 = 0
    do_rectify: Bool = False


@dataclass(frozen=True)
class CameraInfo:
    ROS_TYPE: ClassVar[str] = "sensor_msgs/msg/CameraInfo"
    header: Header = Header()
    height: U32 = 0
    width: U32 = 0
    distortion_model: Str = ""
    d: F64s = field(default_factory=list)
    k: Annotated[tuple[float, ...], Arr(FLOAT64, 9)] = (0.0,) * 9
    r: Annotated[tuple[float, ...], Arr(FLOAT64, 9)] = (0.0,) * 9
    p: Annotated[tuple[float, ...], Arr(FLOAT64, 12)] = (0.0,) * 12
    binning_x: U32 = 0
    binning_y: U32 = 0
    roi: RegionOfInterest = RegionOfInterest()


@dataclass(frozen=True)
class CompressedImage:
    ROS_TYPE: ClassVar[str] = "sensor_msgs/msg/CompressedImage"
    header: Header = Header()
    format: Str = ""
    data: Bytes = b""


@dataclass(frozen=True)
class UVCoordinate:
    ROS_TYPE: ClassVar[str] = "visualization_msgs/msg/UVCoordinate"
    u: F32 = 0.0
    v: F32 = 0.0


@dataclass(frozen=True)
class MeshFile:
    ROS_TYPE: ClassVar[str] = "visualization_msgs/msg/MeshFile"
    filename: Str = ""
    data: Bytes = b""


@dataclass(frozen=True)
class Marker:
    ROS_TYPE: ClassVar[str] = "visualization_msgs/msg/Marker"
    CUBE: ClassVar[int] = 1
    CYLINDER: ClassVar[int] = 3
    TEXT_VIEW_FACING: ClassVar[int] = 9
    ADD: ClassVar[int] = 0
    DELETEALL: ClassVar[int] = 3
    header: Header = Header()
    ns: Str = ""
    id: I32 = 0
    type: I32 = 0
    action: I32 = 0
    pose: Pose = Pose()
    scale: Vector3 = Vector3()
    color: ColorRGBA = ColorRGBA()
    lifetime: Duration = Duration()
    frame_locked: Bool = False
    points: list[Point] = field(default_factory=list)
    colors: list[ColorRGBA] = field(default_factory=list)
    texture_resource: Str = ""
    texture: CompressedImage = CompressedImage()
    uv_coordinates: list[UVCoordinate] = field(default_factory=list)
    text: Str = ""
    mesh_resource: Str = ""
    mesh_file: MeshFile = MeshFile()
    mesh_use_embedded_materials: Bool = False


@dataclass(frozen=True)
class MarkerArray:
    ROS_TYPE: ClassVar[str] = "visualization_msgs/msg/MarkerArray"
    markers: list[Marker] = field(default_factory=list)


# std_srvs/srv/Trigger: a service is described by its request, its response and its event
# message (what ROS 2 introspection publishes), each a type of its own.

@dataclass(frozen=True)
class TriggerRequest:
    ROS_TYPE: ClassVar[str] = "std_srvs/srv/Trigger_Request"


@dataclass(frozen=True)
class TriggerResponse:
    ROS_TYPE: ClassVar[str] = "std_srvs/srv/Trigger_Response"
    success: Bool = False
    message: Str = ""


@dataclass(frozen=True)
class ServiceEventInfo:
    ROS_TYPE: ClassVar[str] = "service_msgs/msg/ServiceEventInfo"
    event_type: U8 = 0
    stamp: Time = Time()
    # the .msg says char[16]: ROS 2 reads a .msg char as uint8 (rosidl_adapter), and hashes it so
    client_gid: Annotated[tuple[int, ...], Arr(UINT8, 16)] = (0,) * 16
    sequence_number: Annotated[int, INT64] = 0


@dataclass(frozen=True)
class TriggerEvent:
    ROS_TYPE: ClassVar[str] = "std_srvs/srv/Trigger_Event"
    info: ServiceEventInfo = ServiceEventInfo()
    request: Annotated[tuple[TriggerRequest, ...], Seq(TriggerRequest, bound=1)] = ()
    response: Annotated[tuple[TriggerResponse, ...], Seq(TriggerResponse, bound=1)] = ()


@dataclass(frozen=True)
class Trigger:
    """The service type itself: only its type description and hash are used (the key of the
    service's queryable); requests and responses travel as :class:`TriggerRequest` and
    :class:`TriggerResponse`."""

    ROS_TYPE: ClassVar[str] = "std_srvs/srv/Trigger"
    request_message: TriggerRequest = TriggerRequest()
    response_message: TriggerResponse = TriggerResponse()
    event_message: TriggerEvent = TriggerEvent()
