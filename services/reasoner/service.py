"""The reasoner service: the world model, updated from action results (``arm/result``) and
observations (``perception/observation``), served on ``reasoner/state`` (a queryable, and
published once an action's result and the observation after it are both applied; a result
whose observation is more than 0.1 s late is published on its own).

An observation is applied only after the result of the action it follows, whatever
order the two arrive in. janus is not thread-safe: one worker thread owns the world
model; the queryable replies with the last state the worker encoded.
"""

from __future__ import annotations

import argparse
import logging
import queue
import threading
from collections.abc import Callable
from dataclasses import replace

import rerun as rr
import zenoh

from services.reasoner import DEFAULT_POSE_MARGIN
from services.reasoner.world_model import ReasonerError, WorldModel
from shared.bus import Stats, answer, publisher
from shared.keys import Keys
from shared.messages import ArmResult, EpisodeReset, Observation, PushResult, ReasonerState, ShelfSpec, WorldModelState
from shared.recording import BORDER_BLOCKED, BORDER_FREE, FILL
from shared.service import ServiceContext, serve, service_parser
from shared.wire import WireError, decode, encode

log = logging.getLogger("syrepoe.reasoner")


def run(session: zenoh.Session, keys: Keys, shelf: ShelfSpec, pose_margin: float, stop: threading.Event,
        vision_only: bool = False, rec: rr.RecordingStream | None = None) -> Stats:
    """Serves until ``stop``; returns the counters.

    ``vision_only``: the baseline without haptic inference: every push is taken as
    successful (the arm still stops at a block), so nothing is found non-manipulable
    and no hidden object is inferred.
    """
    stats = Stats("reasoner")
    # warm up the rules on a throwaway model (the first analysis is several times slower),
    # then start the real one afresh: janus holds one world model per process
    warm = WorldModel(shelf, pose_margin)
    warm.observe(Observation(0.0, ((shelf.row_centre(0), shelf.object_type.depth / 2),)))
    warm.rows()
    model = WorldModel(shelf, pose_margin)
    # results, observations and resets in the order they came: (key, payload, the reset query or None)
    inbox: queue.Queue[tuple[str, bytes, zenoh.Query | None]] = queue.Queue()
    def forward(key: str) -> Callable[[zenoh.Sample], None]:
        return lambda s: inbox.put((key, s.payload.to_bytes(), None))

    subs = [session.declare_subscriber(k, forward(k)) for k in (keys.result, keys.observation)]
    reset_key = keys.reset("reasoner")
    reset_q = session.declare_queryable(reset_key, lambda q: inbox.put(
        (reset_key, b"" if q.payload is None else q.payload.to_bytes(), q)))
    pub = publisher(session, keys.reasoner_state)
    applied, observed, errors = -1, -1, 0
    current = [encode(ReasonerState(applied, observed, model.state()))]
    queryable = session.declare_queryable(keys.reasoner_state, lambda q: q.reply(keys.reasoner_state, current[0]))
    stats_q = stats.serve(session, keys)
    token = session.liveliness().declare_token(keys.alive("reasoner"))
    waiting: dict[int, Observation] = {}  # observations that came before their action's result
    unpublished = False

    def publish() -> None:
        state = model.state()
        current[0] = encode(ReasonerState(applied, observed, state, errors))
        pub.put(current[0])
        if rec is not None:
            show_world_model(rec, shelf, state, max(applied, observed))

    try:
        while not stop.is_set():
            try:
                key, payload, reset_query = inbox.get(timeout=0.1)
            except queue.Empty:
                if unpublished:  # an action's result whose observation has not come (yet): show it anyway
                    publish()
                    unpublished = False
                continue
            if reset_query is not None:
                try:
                    reset = decode(payload, EpisodeReset, key)
                except WireError as e:
                    stats.reject(key, str(e))
                    answer(reset_query, str(e))
                    continue
                stats.accept(key)
                log.info("episode %d: an empty world model", reset.episode)
                model = WorldModel(shelf, pose_margin)
                applied, observed, errors, unpublished = -1, -1, 0, False
                waiting.clear()
                current[0] = encode(ReasonerState(applied, observed, model.state()))
                answer(reset_query, payload)
                continue
            try:
                if key == keys.result:
                    r = decode(payload, ArmResult, key)
                    if r.result is not None:
                        result = r.result
                        if vision_only and isinstance(result, PushResult):
                            result = replace(result, success=True)
                        model.apply_action(result)
                    applied = max(applied, r.action_id)
                else:
                    o = decode(payload, Observation, key)
                    model.check_observation(o)  # now, not when its action's result has come
                    waiting[o.action_id if o.action_id is not None else applied] = o
                for aid in sorted(a for a in waiting if a <= applied):
                    model.observe(waiting.pop(aid))
                    observed = max(observed, aid)
            except WireError as e:
                stats.reject(key, str(e))
                continue
            except ReasonerError as e:
                # the event is wrong for this model (say, a pose off the shelf): the model is unchanged
                errors += 1
                stats.reject(key, str(e))
                continue
            stats.accept(key)
            log.info("applied action %d, observation after %d", applied, observed)
            # The planner waits for the state after an action's result *and* the observation
            # after it; the state in between is published only if the observation is late, so
            # it is never computed on the decision path.
            unpublished = observed < applied
            if not unpublished:
                publish()
    finally:
        token.undeclare()
        stats_q.undeclare()
        reset_q.undeclare()
        queryable.undeclare()
        for s in subs:
            s.undeclare()
        pub.undeclare()
    return stats


def show_world_model(rec: rr.RecordingStream, shelf: ShelfSpec, state: WorldModelState, action_id: int) -> None:
    """The world model seen from above, front at the bottom, in the thesis' colours."""
    rec.set_time("action", sequence=action_id)
    rec.log("world_model/shelf", rr.Boxes2D(mins=[[0.0, 0.0]], sizes=[[shelf.width, shelf.depth]],
                                            colors=[(150, 150, 150)], radii=0.001))
    w, d = shelf.object_type.width, shelf.object_type.depth
    centres = [[o.x, shelf.depth - o.y] for o in state.objects]
    # Boxes2D has no fill: a box at half size with a stroke of a quarter size covers the whole
    rec.log("world_model/objects/fill", rr.Boxes2D(centers=centres, half_sizes=[[w / 4, d / 4]] * len(centres),
                                                   radii=min(w, d) / 4,
                                                   colors=[FILL[o.detection] for o in state.objects]))
    rec.log("world_model/objects/border", rr.Boxes2D(
        centers=centres, half_sizes=[[w / 2, d / 2]] * len(centres), radii=0.0015,
        colors=[BORDER_BLOCKED if o.manipulable is False else BORDER_FREE for o in state.objects],
        labels=[o.id for o in state.objects]))
    rec.log("world_model/done", rr.TextLog("done" if state.done else "not done"))


def main(argv: list[str] | None = None) -> int:
    """``syrepoe-reasoner``: the service as a process."""
    ap = service_parser("reasoner", __doc__)
    ap.add_argument("--pose-margin", type=float, default=DEFAULT_POSE_MARGIN)
    ap.add_argument("--vision-only", action="store_true", help="baseline: ignore the haptic result of pushes")

    def configure(args: argparse.Namespace, shelf: ShelfSpec | None) -> tuple[ShelfSpec, float, bool]:
        assert shelf is not None  # the parser has the shelf options
        return shelf, args.pose_margin, args.vision_only

    def body(ctx: ServiceContext, config: tuple[ShelfSpec, float, bool]) -> int:
        shelf, margin, vision_only = config
        run(ctx.session, ctx.keys, shelf, margin, ctx.stop, vision_only=vision_only, rec=ctx.rec)
        return 0

    return serve("reasoner", ap, argv, configure, body)

if __name__ == "__main__":
    raise SystemExit(main())
