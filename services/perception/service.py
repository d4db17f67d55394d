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
from shared.bus import DEFAULT_ROUTER, Stats, open_client, publisher, stop_on_signals
from shared.keys import Keys
from shared.messages import CameraFrame, ObjectType, Observation
from shared.ontology import grid_shelf
from shared.recording import add_args, open_recording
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
    ap = argparse.ArgumentParser(prog="syrepoe-perception", description=__doc__)
    ap.add_argument("--router", default=DEFAULT_ROUTER)
    ap.add_argument("--robot", default="robot1")
    ap.add_argument("--shelf", default="shelf1", help="shelf name in the key expressions")
    ap.add_argument("--rows", type=int, default=2, help="rows of the shelf (default 2)")
    ap.add_argument("--depth", type=int, default=3, help="objects per row (default 3: the real shelf)")
    add_args(ap)
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(asctime)s perception %(levelname)s %(message)s")
    try:
        object_type = grid_shelf(args.rows, args.depth).object_type
        keys = Keys(args.robot, args.shelf)
    except ValueError as e:
        ap.error(str(e))
    stop = threading.Event()
    stop_on_signals(stop)
    session = open_client(args.router)
    rec = open_recording("perception", args)
    try:
        run(session, keys, object_type, stop, rec)
    finally:
        session.close()
        if rec is not None:
            rec.flush()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
