"""The perception service: camera frames in (``arm/camera``), object poses out (``perception/observation``)."""

from __future__ import annotations

import argparse
import logging
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:  # rerun costs ~0.4 s to import: only a recorded run loads it
    pass

from services.perception.aruco import MarkerPerception
from shared.markers import SHELF_MARKER_ID
from shared.messages import CameraFrame, ObjectType, Observation, ShelfSpec
from shared.node import Node, Received, Stats
from shared.recording import at
from shared.service import serve, service_parser
from shared.wire import decode, encode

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
    if rec is not None:
        import rerun as rr
    blank = encode(CameraFrame(0, 0.0, 64, 48, 50.0, 50.0, 31.5, 23.5, bytes(64 * 48)))
    for _ in range(8):  # before the first frame counts: Python specializes code that runs often
        perception.warm_up()
        frame = decode(blank, CameraFrame)  # and the frame's decoder, the observation's encoder
        encode(Observation(t=frame.t, poses=((0.1, 0.1),), action_id=frame.action_id))
    node.ready()

    def handle(received: Received[CameraFrame]) -> None:
        frame = received.message
        image = np.frombuffer(frame.pixels, dtype=np.uint8).reshape(frame.height, frame.width)
        k = np.array([[frame.fx, 0.0, frame.cx], [0.0, frame.fy, frame.cy], [0.0, 0.0, 1.0]])
        detection = perception.detect(image, k)  # NoShelfMarker (a ValueError): rejected
        observations.put(Observation(t=frame.t, poses=detection.poses, action_id=frame.action_id,
                                     markers=detection.pose_markers))
        if rec is not None:
            at(rec, frame.action_id, frame.t)
            rec.log("camera/image", rr.Image(image))
            rec.log("camera/markers", rr.LineStrips2D(
                [np.vstack([c.reshape(4, 2), c.reshape(4, 2)[:1]]) for c in detection.corners],
                colors=[(0, 200, 255) if i == SHELF_MARKER_ID else (255, 230, 0) for i in detection.marker_ids],
                radii=rr.Radius.ui_points(2.5),
                labels=["shelf marker" if i == SHELF_MARKER_ID else f"m{i}" for i in detection.marker_ids],
                show_labels=False))
            # each marker's id at its centre, in dark text on the label's light box: readable on any image
            rec.log("camera/marker_ids", rr.Points2D(
                [c.reshape(4, 2).mean(axis=0) for c in detection.corners], radii=rr.Radius.ui_points(3.0),
                colors=[(0, 90, 160) if i == SHELF_MARKER_ID else (170, 0, 0) for i in detection.marker_ids],
                labels=["shelf marker" if i == SHELF_MARKER_ID else f"m{i}" for i in detection.marker_ids],
                show_labels=True))

    with node:
        node.run(frames, handle)
    return node.stats


def parser() -> argparse.ArgumentParser:
    """The options of ``syrepoe-perception``."""
    return service_parser("perception", __doc__)


def main(argv: list[str] | None = None) -> int:
    """``syrepoe-perception``: the service as a process."""
    ap = parser()

    def configure(_: argparse.Namespace, shelf: ShelfSpec | None) -> PerceptionConfig:
        assert shelf is not None  # the parser has the shelf options
        return PerceptionConfig(shelf.object_type)

    return serve("perception", ap, argv, configure, run)


if __name__ == "__main__":
    raise SystemExit(main())
