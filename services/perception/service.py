"""The perception service: camera frames in (``arm/camera``), object poses out (``perception/observation``)."""

from __future__ import annotations

import argparse
import logging
import queue
import threading

import numpy as np
import rerun as rr
import zenoh

from services.perception.aruco import MarkerPerception, NoShelfMarker
from shared.bus import Stats, publisher
from shared.keys import Keys
from shared.messages import CameraFrame, ObjectType, Observation, ShelfSpec
from shared.service import ServiceContext, serve, service_parser
from shared.wire import WireError, decode, encode

log = logging.getLogger("syrepoe.perception")


def run(session: zenoh.Session, keys: Keys, object_type: ObjectType, stop: threading.Event,
        rec: rr.RecordingStream | None = None) -> Stats:
    """Serves until ``stop``; returns the counters. ``rec``: where to show images and markers."""
    stats = Stats("perception")
    perception = MarkerPerception(object_type)
    inbox: queue.Queue[bytes] = queue.Queue()
    sub = session.declare_subscriber(keys.camera, lambda s: inbox.put(s.payload.to_bytes()))
    pub = publisher(session, keys.observation)
    stats_q = stats.serve(session, keys)
    perception.warm_up()  # before the first frame counts
    token = session.liveliness().declare_token(keys.alive("perception"))
    try:
        while not stop.is_set():
            try:
                payload = inbox.get(timeout=0.1)
            except queue.Empty:
                continue
            try:
                frame = decode(payload, CameraFrame, keys.camera)
                image = np.frombuffer(frame.pixels, dtype=np.uint8).reshape(frame.height, frame.width)
                k = np.array([[frame.fx, 0.0, frame.cx], [0.0, frame.fy, frame.cy], [0.0, 0.0, 1.0]])
                detection = perception.detect(image, k)
            except (WireError, NoShelfMarker, ValueError) as e:
                stats.reject(keys.camera, str(e))
                continue
            stats.accept(keys.camera)
            pub.put(encode(Observation(t=frame.t, poses=detection.poses, action_id=frame.action_id)))
            if rec is not None:
                rec.set_time("action", sequence=frame.action_id)
                rec.log("camera/image", rr.Image(image))
                rec.log("camera/markers", rr.LineStrips2D([np.vstack([c.reshape(4, 2), c.reshape(4, 2)[:1]])
                                                           for c in detection.corners],
                                                          colors=(255, 60, 60), labels=[str(i) for i in
                                                                                        detection.marker_ids]))
    finally:
        token.undeclare()
        stats_q.undeclare()
        sub.undeclare()
        pub.undeclare()
    return stats


def main(argv: list[str] | None = None) -> int:
    """``syrepoe-perception``: the service as a process."""
    ap = service_parser("perception", __doc__)

    def configure(_: argparse.Namespace, shelf: ShelfSpec | None) -> ObjectType:
        assert shelf is not None  # the parser has the shelf options
        return shelf.object_type

    def body(ctx: ServiceContext, object_type: ObjectType) -> int:
        run(ctx.session, ctx.keys, object_type, ctx.stop, ctx.rec)
        return 0

    return serve("perception", ap, argv, configure, body)

if __name__ == "__main__":
    raise SystemExit(main())
