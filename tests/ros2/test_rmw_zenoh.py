"""rmw_zenoh's wire format: data keys, liveliness tokens read back the way rmw_zenoh's graph cache
reads them (liveliness_utils.cpp: the parts by index, ``%`` for ``/``, the QoS by ``:`` and
``,``), the attachment's 33 bytes, and the GID as XXH3-128 of the token."""

from __future__ import annotations

import struct

import pytest
import xxhash

from syrepoe.services.ros2.interfaces import Image, String, Trigger
from syrepoe.services.ros2.rmw_zenoh import (
    DEFAULT_QOS,
    LATCHED_QOS,
    NodeName,
    attachment,
    gid_of,
    read_attachment,
    topic_key,
)

NODE = NodeName(0, "/syrepoe/robot1", "syrepoe_bridge", "a65191b96ed4ee9ff64e50e81f225a7c", node_id=0)
# liveliness_utils.cpp's KeyexprIndex
INDEX = ("admin", "domain", "zid", "nid", "id", "entity", "enclave", "namespace", "node", "topic", "type", "hash",
         "qos")


def graph_cache_reads(token: str) -> dict[str, object]:
    """A token as rmw_zenoh's ``Entity::make(keyexpr)`` takes it apart: no empty part, the
    admin space, a known entity, the names demangled and, past the node, a QoS of six ``:``
    parts whose history, deadline and lifespan have two ``,`` parts and liveliness three."""
    parts = token.split("/")
    assert len(parts) >= 9 and all(parts), token
    fields: dict[str, object] = dict(zip(INDEX, parts, strict=False))
    assert fields["admin"] == "@ros2_lv" and fields["entity"] in ("NN", "MP", "MS", "SS", "SC")
    for name in ("enclave", "namespace", "node", "topic", "type", "hash"):
        if name in fields:
            fields[name] = str(fields[name]).replace("%", "/")
    if fields["entity"] != "NN":
        assert len(parts) >= 13
        qos = str(fields["qos"]).split(":")
        assert len(qos) >= 6 and len(qos[2].split(",")) >= 2 and len(qos[3].split(",")) >= 2
        assert len(qos[4].split(",")) >= 2 and len(qos[5].split(",")) >= 3
        fields["qos"] = qos
    return fields


def test_the_data_key_of_a_topic_and_of_a_service() -> None:
    # the design document's example: /chatter of std_msgs/msg/String on domain 0
    assert topic_key(0, "/chatter", String) == \
        "0/chatter/std_msgs::msg::dds_::String_/RIHS01_df668c740482bbd48fb39d76a70dfd4bd59db1288021743503259e948f6b1a18"
    assert topic_key(7, "/syrepoe/robot1/camera/image_raw", Image).startswith(
        "7/syrepoe/robot1/camera/image_raw/sensor_msgs::msg::dds_::Image_/RIHS01_d31d41a9")
    assert topic_key(0, "/syrepoe/robot1/stock_shelf", Trigger) == (
        "0/syrepoe/robot1/stock_shelf/std_srvs::srv::dds_::Trigger_/"
        "RIHS01_eeff2cd6fa5ad9d27cdf4dec64818317839b62f212a91e6b5304b634b2062c5f")


def test_the_tokens_read_back_as_the_graph_cache_reads_them() -> None:
    node = graph_cache_reads(NODE.node_token())
    assert node == {"admin": "@ros2_lv", "domain": "0", "zid": NODE.zid, "nid": "0", "id": "0", "entity": "NN",
                    "enclave": "/", "namespace": "/syrepoe/robot1", "node": "syrepoe_bridge"}
    publisher = graph_cache_reads(NODE.entity_token(3, "MP", NODE.fully_qualified("camera/image_raw"), Image))
    assert (publisher["id"], publisher["topic"], publisher["type"]) == (
        "3", "/syrepoe/robot1/camera/image_raw", "sensor_msgs::msg::dds_::Image_")
    assert str(publisher["hash"]).startswith("RIHS01_d31d41a9")
    assert publisher["qos"] == ["", "", ",", ",", ",", ",,"]  # ROS 2's default profile: every part empty
    latched = graph_cache_reads(NODE.entity_token(4, "MP", "/tf_static", String, LATCHED_QOS))
    assert latched["qos"] == ["", "1", ",1", ",", ",", ",,"]  # transient local, depth 1
    assert NODE.fully_qualified("/tf") == "/tf" and DEFAULT_QOS.keyexpr() == "::,:,:,:,,"
    with pytest.raises(ValueError, match="entity kind 'XX'"):
        NODE.entity_token(1, "XX", "/a", String)


def test_the_gid_is_xxh3_128_of_the_token_low_half_first() -> None:
    token = NODE.node_token()
    h = xxhash.xxh3_128(token.encode())
    digest = h.digest()  # canonical: high 64 bits then low 64 bits, big-endian
    assert gid_of(token) == digest[8:][::-1] + digest[:8][::-1]
    assert gid_of(token) != gid_of(token + "x") and len(gid_of(token)) == 16


def test_the_attachment_is_33_bytes_as_zenoh_ext_serializes_the_three() -> None:
    gid = bytes(range(16))
    data = attachment(5, gid, timestamp_ns=1_765_000_000_123_456_789)
    assert len(data) == 33
    assert data == struct.pack("<q", 5) + struct.pack("<q", 1_765_000_000_123_456_789) + b"\x10" + gid
    assert read_attachment(data) == (5, 1_765_000_000_123_456_789, gid)
    with pytest.raises(ValueError, match="33 bytes, got 32"):
        read_attachment(data[:-1])
    with pytest.raises(ValueError, match="this one says 15"):
        read_attachment(data[:16] + b"\x0f" + gid)
    with pytest.raises(ValueError, match="a GID is 16 bytes, got 3"):
        attachment(1, b"abc")
