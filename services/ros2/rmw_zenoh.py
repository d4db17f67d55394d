"""rmw_zenoh's wire format (ros2/rmw_zenoh, docs/design.md and liveliness_utils.cpp; the same in
Jazzy, Kilted and Rolling), so that a ROS 2 node on the same Zenoh network sees this bridge as
one of its own:

- a topic's data key: ``<domain>/<name without its leading />/<DDS type name>/<type hash>``;
  a service's queryable the same with the service's type;
- the graph: one liveliness token per entity, ``@ros2_lv/<domain>/<session id>/<node id>/
  <entity id>/<NN|MP|MS|SS|SC>/<enclave>/<namespace>/<node>`` and, for a publisher,
  subscription, service or client, ``/<topic>/<type>/<type hash>/<QoS>``, each ``/`` inside a
  name written ``%`` (the root namespace and enclave ``/`` become ``%``);
- every sample (and query, and reply) carries an attachment of 33 bytes: the sequence number
  (int64, from 1 per publisher), the source timestamp (int64 ns since the epoch) and the GID
  (LEB128 length 16, then 16 bytes), zenoh-ext's serialization of the three;
- an entity's GID is XXH3-128 of its liveliness key expression, low 64 bits then high 64 bits,
  each little-endian.
"""

from __future__ import annotations

import struct
import time
from dataclasses import dataclass
from enum import IntEnum

import xxhash

from syrepoe.services.ros2.schema import dds_type_name, ros_name, type_hash

ADMIN_SPACE = "@ros2_lv"
ATTACHMENT = struct.Struct("<qqB16s")
GID_SIZE = 16


class Reliability(IntEnum):
    RELIABLE = 1
    BEST_EFFORT = 2


class Durability(IntEnum):
    TRANSIENT_LOCAL = 1
    VOLATILE = 2


@dataclass(frozen=True)
class QoS:
    """The QoS a liveliness token announces (rmw_zenoh writes only what differs from ROS 2's
    default profile: reliable, volatile, keep last 10)."""

    reliability: Reliability = Reliability.RELIABLE
    durability: Durability = Durability.VOLATILE
    depth: int = 10

    def keyexpr(self) -> str:
        """rmw_zenoh's ``qos_to_keyexpr``: reliability:durability:history,depth:deadline s,ns:
        lifespan s,ns:liveliness,lease s,ns, each empty where it is the default."""
        reliability = "" if self.reliability == Reliability.RELIABLE else str(int(self.reliability))
        durability = "" if self.durability == Durability.VOLATILE else str(int(self.durability))
        depth = "" if self.depth == 10 else str(self.depth)
        return f"{reliability}:{durability}:,{depth}:,:,:,,"


DEFAULT_QOS = QoS()
LATCHED_QOS = QoS(durability=Durability.TRANSIENT_LOCAL, depth=1)  # /tf_static, as tf2 declares it


def fully_qualified(namespace: str, relative: str) -> str:
    """A relative topic or service name in ``namespace``; an absolute one (``/tf``) as it is."""
    return relative if relative.startswith("/") else f"{namespace.rstrip('/')}/{relative}"


def mangle(name: str) -> str:
    """A name as a single key segment: every ``/`` becomes ``%``."""
    return name.replace("/", "%")


def topic_key(domain: int, name: str, ros_type: type) -> str:
    """The data key of topic (or service) ``name`` (fully qualified) of type ``ros_type``."""
    return f"{domain}/{name.strip('/')}/{dds_type_name(ros_name(ros_type))}/{type_hash(ros_type)}"


def gid_of(liveliness_keyexpr: str) -> bytes:
    """An entity's GID, as rmw_zenoh derives it from its liveliness key expression."""
    return xxhash.xxh3_128_intdigest(liveliness_keyexpr.encode("utf-8")).to_bytes(GID_SIZE, "little")


def attachment(sequence_number: int, gid: bytes, timestamp_ns: int | None = None) -> bytes:
    """A sample's attachment: its sequence number, source timestamp (now unless given) and GID."""
    if len(gid) != GID_SIZE:
        raise ValueError(f"a GID is {GID_SIZE} bytes, got {len(gid)}")
    return ATTACHMENT.pack(sequence_number, time.time_ns() if timestamp_ns is None else timestamp_ns, GID_SIZE, gid)


def read_attachment(data: bytes) -> tuple[int, int, bytes]:
    """(sequence number, source timestamp ns, GID) of an attachment; ValueError if it is not one."""
    if len(data) != ATTACHMENT.size:
        raise ValueError(f"an rmw_zenoh attachment is {ATTACHMENT.size} bytes, got {len(data)}")
    seq, stamp, length, gid = ATTACHMENT.unpack(data)
    if length != GID_SIZE:
        raise ValueError(f"an rmw_zenoh attachment's GID is {GID_SIZE} bytes, this one says {length}")
    return seq, stamp, gid


@dataclass(frozen=True)
class NodeName:
    """A ROS 2 node: its domain, namespace (``/syrepoe/robot1``), name and enclave, and the
    Zenoh session id and node id rmw_zenoh puts in its tokens."""

    domain: int
    namespace: str
    name: str
    zid: str
    node_id: int = 0
    enclave: str = "/"

    def fully_qualified(self, relative: str) -> str:
        """A relative topic or service name in this node's namespace; an absolute one as it is."""
        return fully_qualified(self.namespace, relative)

    def _head(self, entity_id: int, kind: str) -> str:
        return "/".join((ADMIN_SPACE, str(self.domain), self.zid, str(self.node_id), str(entity_id), kind,
                         mangle(self.enclave), mangle(self.namespace), mangle(self.name)))

    def node_token(self) -> str:
        """The node's liveliness token (``NN``)."""
        return self._head(self.node_id, "NN")

    def entity_token(self, entity_id: int, kind: str, name: str, ros_type: type, qos: QoS = DEFAULT_QOS) -> str:
        """A publisher's (``MP``), subscription's (``MS``), service's (``SS``) or client's (``SC``)
        liveliness token, for topic or service ``name`` (fully qualified) of type ``ros_type``."""
        if kind not in ("MP", "MS", "SS", "SC"):
            raise ValueError(f"entity kind {kind!r}: one of MP, MS, SS, SC")
        return "/".join((self._head(entity_id, kind), mangle(name), dds_type_name(ros_name(ros_type)),
                         type_hash(ros_type), qos.keyexpr()))
