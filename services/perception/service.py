"""The perception service: camera frames in (``arm/camera``), object poses out (``perception/observation``).
The markers' size comes from the shelf's object type: ``--rows``/``--depth``, or the work order
(``perception/reset``)."""

from __future__ import annotations

import argparse
import logging
from dataclasses import dataclass

import numpy as np

from services.perception.aruco import MarkerPerception
from shared.markers import SHELF_MARKER_ID
from shared.messages import CameraFrame, EpisodeReset, ObjectType, Observation, ShelfSpec
from shared.node import Inbox, Node, Received, Stats
from shared.recording import at
from shared.service import serve, service_parser
from shared.wire import decode, encode

log = logging.getLogger("syrepoe.perception")


@dataclass(frozen=True)
class PerceptionConfig:
    """What perception needs to know: the shelf's object type (the markers' size and where
    they sit on an object's front face); None: started without a shelf, the first work order
    (``perception/reset``) gives it."""

    object_type: ObjectType | None


def run(node: Node, config: PerceptionConfig) -> Stats:
    """Serves until ``node.stop``; returns the counters. ``node.rec``: where to show images and markers."""
    keys, rec = node.keys, node.rec
    perception = None if config.object_type is None else MarkerPerception(config.object_type)
    frames: Inbox[CameraFrame | EpisodeReset] = node.subscribe(keys.camera, CameraFrame)
    node.requests(keys.reset("perception"), EpisodeReset, frames)
    observations = node.publisher(keys.observation)
    if rec is not None:
        import rerun as rr
    blank = encode(CameraFrame(0, 0.0, 64, 48, 50.0, 50.0, 31.5, 23.5, bytes(64 * 48)))
    for _ in range(8):  # before the first frame counts: Python specializes code that runs often
        (perception or MarkerPerception(ObjectType("warm_up", 0.07, 0.07, 0.2))).warm_up()
        frame = decode(blank, CameraFrame)  # and the frame's decoder, the observation's encoder
        encode(Observation(t=frame.t, poses=((0.1, 0.1),), action_id=frame.action_id))
    node.ready()

    def handle(received: Received[CameraFrame | EpisodeReset]) -> None:
        nonlocal perception
        if isinstance(received.message, EpisodeReset):  # the work order: its shelf's object type, if it names one
            if rec is not None:
                rec.at_order(received.message)
            if received.message.shelf is not None:
                perception = MarkerPerception(received.message.shelf.object_type)
                log.info("episode %d: the markers of %s", received.message.episode,
                         received.message.shelf.object_type.name)
            return
        if perception is None:
            raise ValueError(f"{received.key}: perception has no shelf yet (started without one, and no work "
                             "order has named one): it cannot tell the markers' size")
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
        return PerceptionConfig(None if shelf is None else shelf.object_type)

    return serve("perception", ap, argv, configure, run)


if __name__ == "__main__":
    raise SystemExit(main())
