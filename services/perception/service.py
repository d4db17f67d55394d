"""The perception service: camera frames in (``arm/camera``), object poses out (``perception/observation``)."""

from __future__ import annotations

import argparse
import logging
from dataclasses import dataclass

import numpy as np
import rerun as rr

from services.perception.aruco import MarkerPerception
from shared.messages import CameraFrame, ObjectType, Observation, ShelfSpec
from shared.node import Node, Received, Stats
from shared.service import serve, service_parser

log = logging.getLogger("syrepoe.perception")


@dataclass(frozen=True)
class PerceptionConfig:
    """What perception needs to know: the shelf's object type (the markers' size and where
    they sit on an object's front face)."""

    object_type: ObjectType


def run(node: Node, config: PerceptionConfig) -> Stats:
    """Serves until ``node.stop``; returns the counters. ``node.rec``: where to show images and markers."""
    keys, rec = node.keys, node.rec
    perception = MarkerPerception(config.object_type)
    frames = node.subscribe(keys.camera, CameraFrame)
    observations = node.publisher(keys.observation)
    perception.warm_up()  # before the first frame counts
    node.ready()

    def handle(received: Received[CameraFrame]) -> None:
        frame = received.message
        image = np.frombuffer(frame.pixels, dtype=np.uint8).reshape(frame.height, frame.width)
        k = np.array([[frame.fx, 0.0, frame.cx], [0.0, frame.fy, frame.cy], [0.0, 0.0, 1.0]])
        detection = perception.detect(image, k)  # NoShelfMarker (a ValueError): rejected
        observations.put(Observation(t=frame.t, poses=detection.poses, action_id=frame.action_id))
        if rec is not None:
            rec.set_time("action", sequence=frame.action_id)
            rec.log("camera/image", rr.Image(image))
            rec.log("camera/markers", rr.LineStrips2D([np.vstack([c.reshape(4, 2), c.reshape(4, 2)[:1]])
                                                       for c in detection.corners],
                                                      colors=(255, 60, 60),
                                                      labels=[str(i) for i in detection.marker_ids]))

    with node:
        node.run(frames, handle)
    return node.stats


def main(argv: list[str] | None = None) -> int:
    """``syrepoe-perception``: the service as a process."""
    ap = service_parser("perception", __doc__)

    def configure(_: argparse.Namespace, shelf: ShelfSpec | None) -> PerceptionConfig:
        assert shelf is not None  # the parser has the shelf options
        return PerceptionConfig(shelf.object_type)

    return serve("perception", ap, argv, configure, run)


if __name__ == "__main__":
    raise SystemExit(main())
