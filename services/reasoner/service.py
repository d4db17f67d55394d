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
from dataclasses import dataclass
from pathlib import Path

from msgspec.structs import replace

from services.reasoner import DEFAULT_POSE_MARGIN
from services.reasoner.cli import add_limit_args, limits_from
from services.reasoner.journal import Journal
from services.reasoner.world_model import DEFAULT_LIMITS, InputLimits, ReasonerError, WorldModel
from shared.messages import ArmResult, EpisodeReset, Observation, PlaceResult, PushResult, ReasonerState, ShelfSpec
from shared.node import Node, Received, Stats
from shared.service import serve, service_parser
from shared.wire import decode, encode

log = logging.getLogger("syrepoe.reasoner")
WARM_UP = 8  # rounds of the decision path on a throwaway model before the real one starts


@dataclass(frozen=True)
class ReasonerConfig:
    """The shelf the world model is of, the pose error margin, and whether to run the
    vision-only baseline (every push taken as successful: no haptic inference)."""

    shelf: ShelfSpec
    pose_margin: float = DEFAULT_POSE_MARGIN
    vision_only: bool = False
    limits: InputLimits = DEFAULT_LIMITS  # what one event may hold
    journal: Path | None = None  # the journal (see services.reasoner.journal); None: keep none
    snapshot_every: int = 1000   # events between the journal's snapshots


def run(node: Node, config: ReasonerConfig) -> Stats:
    """Serves until ``node.stop``; returns the counters.

    ``config.vision_only``: the baseline without haptic inference: every push is taken as
    successful (the arm still stops at a block), so nothing is found non-manipulable
    and no hidden object is inferred.
    """
    keys, rec, shelf, margin = node.keys, node.rec, config.shelf, config.pose_margin
    # warm up the rules on a throwaway model (the first analysis is several times slower),
    # then start the real one afresh: janus holds one world model per process
    warm = WorldModel(shelf, margin)
    front = (shelf.row_centre(0), shelf.object_type.depth / 2)
    for i in range(WARM_UP):  # the decision path a few times: Python specializes code that runs often
        warm.observe(Observation(2.0 * i, (front,)))
        warm.apply_action(PlaceResult(2.0 * i + 1.0, *front, success=False))
        decode(encode(ReasonerState(i, i, warm.state())), ReasonerState)
        decode(encode(ArmResult(i, "place", 0, PlaceResult(1.0, *front))), ArmResult)  # what comes in, too
        decode(encode(Observation(1.0, (front,), i)), Observation)
    model = WorldModel(shelf, margin, config.limits)
    applied, observed, errors, last_t = -1, -1, 0, 0.0
    journal = None if config.journal is None else Journal(config.journal, config.snapshot_every)
    if journal is not None:  # a restart: the model as it was, from the journal
        recovered = journal.recover(margin, config.limits, shelf)
        if recovered is None:
            journal.start(shelf)
        else:
            model, applied, observed, last_t = recovered.model, recovered.applied, recovered.observed, recovered.last_t
            for problem in recovered.errors:
                log.error("journal: %s (the line was not applied)", problem)
            log.info("rebuilt the world model from %s: %d events, action %d applied, observation after %d",
                     config.journal, recovered.events, applied, observed)
    # results, observations and resets in the order they came
    inbox = node.subscribe(keys.result, ArmResult)
    node.subscribe(keys.observation, Observation, inbox)
    node.requests(keys.reset("reasoner"), EpisodeReset, inbox)
    states = node.publisher(keys.reasoner_state)
    markers: dict[str, int] = {}  # object id -> the marker it was last seen by (for the recording)
    last_seen: list[Observation | None] = [None]  # the observation applied since the last publish
    current = [encode(ReasonerState(applied, observed, model.state(), errors, last_t))]
    node.serve(keys.reasoner_state, lambda: current[0])
    node.ready()
    waiting: dict[int, Observation] = {}  # observations that came before their action's result
    unpublished = False

    if rec is not None:  # the view imports rerun (~0.4 s): only a recorded run loads it
        from services.reasoner.view import markers_seen, show_legend, show_world_model

        show_legend(rec)

    def publish() -> None:
        state = model.state()
        current[0] = encode(ReasonerState(applied, observed, state, errors, last_t))
        states.put(current[0])
        if rec is not None:
            if last_seen[0] is not None and last_seen[0].markers:
                markers.update(markers_seen(state, last_seen[0], margin * min(shelf.object_type.width,
                                                                              shelf.object_type.depth)))
            last_seen[0] = None
            show_world_model(rec, shelf, state, max(applied, observed), last_t, markers)

    def handle(received: Received[ArmResult | Observation | EpisodeReset]) -> None:
        nonlocal model, applied, observed, errors, unpublished, last_t
        message = received.message
        if isinstance(message, EpisodeReset):
            log.info("episode %d: an empty world model", message.episode)
            model = WorldModel(shelf, margin, config.limits)
            applied, observed, errors, unpublished, last_t = -1, -1, 0, False, 0.0
            waiting.clear()
            markers.clear()
            if journal is not None:
                journal.start(shelf)
            current[0] = encode(ReasonerState(applied, observed, model.state()))
            return
        if (message.action_id is not None and message.action_id <= (
                applied if isinstance(message, ArmResult) else observed)):
            # applied already: sent again after a restart somewhere (the arm answers a repeated
            # command with its stored result); the asker is waiting for the state: send it again
            log.info("%s of action %d again: applied already", type(message).__name__, message.action_id)
            states.put(current[0])
            return
        try:
            if isinstance(message, ArmResult):
                if message.result is not None:
                    result = message.result
                    if config.vision_only and isinstance(result, PushResult):
                        result = replace(result, success=True)
                    model.apply_action(result)
                    last_t = max(last_t, result.t)
                    message = replace(message, result=result)  # the journal holds what was applied
                applied = max(applied, message.action_id)
                if journal is not None:
                    journal.append(message)
            else:
                model.check_observation(message)  # now, not when its action's result has come
                waiting[message.action_id if message.action_id is not None else applied] = message
            for aid in sorted(a for a in waiting if a <= applied):
                seen = waiting.pop(aid)
                model.observe(seen)
                observed, last_t = max(observed, aid), max(last_t, seen.t)
                last_seen[0] = seen
                if journal is not None:
                    journal.append(replace(seen, action_id=aid))
        except ReasonerError:
            # the event is wrong for this model (say, a pose off the shelf): the model is unchanged
            errors += 1
            raise
        log.info("applied action %d, observation after %d", applied, observed)
        # The planner waits for the state after an action's result *and* the observation
        # after it; the state in between is published only if the observation is late, so
        # it is never computed on the decision path.
        unpublished = observed < applied
        if not unpublished:
            publish()
        if journal is not None and journal.due():
            journal.snapshot(model, applied, observed, model.last_t)

    def idle() -> None:
        nonlocal unpublished
        if unpublished:  # an action's result whose observation has not come (yet): show it anyway
            publish()
            unpublished = False

    try:
        with node:
            node.run(inbox, handle, idle, rejects=(ReasonerError,))
    finally:
        if journal is not None:
            journal.close()
    return node.stats


def parser() -> argparse.ArgumentParser:
    """The options of ``syrepoe-reasoner``."""
    ap = service_parser("reasoner", __doc__)
    ap.add_argument("--pose-margin", type=float, default=DEFAULT_POSE_MARGIN,
                    help="the pose error margin, a fraction of the object's width and depth (thesis: 0.2)")
    ap.add_argument("--vision-only", action="store_true", help="baseline: ignore the haptic result of pushes")
    ap.add_argument("--journal", type=Path, metavar="FILE",
                    help="journal every applied event to FILE and, at start, rebuild the world model from it (a "
                         "restart loses nothing); default: no journal")
    ap.add_argument("--snapshot-every", type=int, default=1000, metavar="N",
                    help="compact the journal to a snapshot every N events (bounds the time to rebuild)")
    add_limit_args(ap)
    return ap


def main(argv: list[str] | None = None) -> int:
    """``syrepoe-reasoner``: the service as a process."""
    ap = parser()

    def configure(args: argparse.Namespace, shelf: ShelfSpec | None) -> ReasonerConfig:
        assert shelf is not None  # the parser has the shelf options
        if args.snapshot_every < 1:
            raise ValueError(f"--snapshot-every must be at least 1, got {args.snapshot_every}")
        if args.journal is not None and not args.journal.parent.is_dir():
            raise ValueError(f"--journal {args.journal}: the folder {args.journal.parent} does not exist")
        return ReasonerConfig(shelf, args.pose_margin, args.vision_only, limits_from(args), args.journal,
                              args.snapshot_every)

    return serve("reasoner", ap, argv, configure, run)

if __name__ == "__main__":
    raise SystemExit(main())
