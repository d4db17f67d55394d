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
from typing import TYPE_CHECKING

from msgspec.structs import replace

from services.reasoner import DEFAULT_POSE_MARGIN
from services.reasoner.cli import add_limit_args, limits_from
from services.reasoner.journal import Journal
from services.reasoner.world_model import DEFAULT_LIMITS, InputLimits, ReasonerError, WorldModel
from shared.messages import (
    ArmResult,
    EpisodeReset,
    Observation,
    PlaceResult,
    PushResult,
    ReasonerState,
    Reconciled,
    ShelfSpec,
)
from shared.node import Node, Received, Stats
from shared.service import serve, service_parser
from shared.shelves import knowledge_base_shelf
from shared.wire import decode, encode

if TYPE_CHECKING:  # rdflib and Oxigraph load only when a world-model database is used
    from services.reasoner.memory import WorldModelStore

log = logging.getLogger("syrepoe.reasoner")
WARM_UP = 8  # rounds of the decision path on a throwaway model before the real one starts


@dataclass(frozen=True)
class ReasonerConfig:
    """The shelf the world model is of, the pose error margin, and whether to run the
    vision-only baseline (every push taken as successful: no haptic inference)."""

    shelf: ShelfSpec | None  # None: started without a shelf; the first work order names one
    pose_margin: float = DEFAULT_POSE_MARGIN
    vision_only: bool = False
    limits: InputLimits = DEFAULT_LIMITS  # what one event may hold
    journal: Path | None = None  # the journal (see services.reasoner.journal); None: keep none
    snapshot_every: int = 1000   # events between the journal's snapshots
    world_models: Path | None = None  # the store's world-model database (services.reasoner.memory); None: none


def run(node: Node, config: ReasonerConfig) -> Stats:
    """Serves until ``node.stop``; returns the counters.

    ``config.vision_only``: the baseline without haptic inference: every push is taken as
    successful (the arm still stops at a block), so nothing is found non-manipulable
    and no hidden object is inferred.
    """
    keys, rec, margin = node.keys, node.rec, config.pose_margin
    # warm up the rules on a throwaway model (the first analysis is several times slower),
    # then start the real one afresh: janus holds one world model per process
    warm_shelf = config.shelf or knowledge_base_shelf("real_shelf")
    warm = WorldModel(warm_shelf, margin)
    front = (warm_shelf.row_centre(0), warm_shelf.object_type.depth / 2)
    for i in range(WARM_UP):  # the decision path a few times: Python specializes code that runs often
        warm.observe(Observation(2.0 * i, (front,)))
        warm.apply_action(PlaceResult(2.0 * i + 1.0, *front, success=False))
        decode(encode(ReasonerState(i, i, warm.state())), ReasonerState)
        decode(encode(ArmResult(i, "place", 0, PlaceResult(1.0, *front))), ArmResult)  # what comes in, too
        decode(encode(Observation(1.0, (front,), i)), Observation)
    model = None if config.shelf is None else WorldModel(config.shelf, margin, config.limits)
    applied, observed, errors, last_t = -1, -1, 0, 0.0
    reconciled: tuple[Reconciled, ...] = ()  # the visit's, on every state after its first observation
    saved = False  # the model as it is now is in the database
    db = None
    if config.world_models is not None:
        from services.reasoner.memory import WorldModelStore

        db = WorldModelStore(config.world_models)
    journal = None if config.journal is None else Journal(config.journal, config.snapshot_every)
    if journal is not None:  # a restart: the model as it was, from the journal
        recovered = journal.recover(margin, config.limits, config.shelf)
        if recovered is None:
            if model is not None:
                journal.start(model.shelf)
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
    no_shelf = "the reasoner has no shelf yet: it was started without one, and no work order has named one"
    current: list[bytes | str] = [no_shelf if model is None else
                                  encode(ReasonerState(applied, observed, model.state(), errors, last_t))]
    node.serve(keys.reasoner_state, lambda: current[0])
    node.ready()
    waiting: dict[int, Observation] = {}  # observations that came before their action's result
    unpublished = False

    if rec is not None:  # the view imports rerun (~0.4 s): only a recorded run loads it
        from services.reasoner.view import markers_seen, show_legend, show_world_model

        if model is not None:  # else the work order's shelf has it, under its path
            show_legend(rec)

    def publish() -> None:
        nonlocal saved
        assert model is not None
        shelf = model.shelf
        state = model.state()
        encoded = encode(ReasonerState(applied, observed, state, errors, last_t, reconciled))
        current[0] = encoded
        states.put(encoded)
        if db is not None and state.done and not saved:  # the visit's result, kept at once
            db.save(model, last_t)
            saved = True
            log.info("%s done: its world model saved to %s", shelf.name, db.path)
        if rec is not None:
            if last_seen[0] is not None and last_seen[0].markers:
                markers.update(markers_seen(state, last_seen[0], margin * min(shelf.object_type.width,
                                                                              shelf.object_type.depth)))
            last_seen[0] = None
            show_world_model(rec, shelf, state, max(applied, observed), last_t, markers)

    def leave() -> None:
        """The robot leaves the shelf: its model goes to the database (if there is one)."""
        if db is not None and model is not None and not saved:
            db.save(model, last_t)
            log.info("left %s: its world model saved to %s", model.shelf.name, db.path)

    def handle(received: Received[ArmResult | Observation | EpisodeReset]) -> None:
        nonlocal model, applied, observed, errors, unpublished, last_t, reconciled, saved
        message = received.message
        if isinstance(message, EpisodeReset):
            shelf = message.shelf or (None if model is None else model.shelf) or config.shelf
            if shelf is None:
                raise ValueError(f"{received.key}: the work order names no shelf, and the reasoner has none")
            leave()
            model, how = start_model(shelf, message, db, margin, config.limits)
            if rec is not None:
                rec.at_order(message)
                show_legend(rec)
            log.info("episode %d at %s: %s", message.episode, shelf.name, how)
            applied, observed, errors, unpublished, reconciled, saved = -1, -1, 0, False, (), False
            last_t = model.last_t or 0.0
            waiting.clear()
            markers.clear()
            if journal is not None:
                journal.start(shelf)
                if model.last_t is not None:  # a stored model: the journal starts from it
                    journal.snapshot(model, applied, observed, model.last_t)
            current[0] = encode(ReasonerState(applied, observed, model.state(), t=last_t))
            return
        if model is None:
            raise ValueError(f"{received.key}: {no_shelf}")
        if (message.action_id is not None and message.action_id <= (
                applied if isinstance(message, ArmResult) else observed)):
            # applied already: sent again after a restart somewhere (the arm answers a repeated
            # command with its stored result); the asker is waiting for the state: send it again
            log.info("%s of action %d again: applied already", type(message).__name__, message.action_id)
            if isinstance(current[0], bytes):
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
                if not reconciled and (verdicts := model.reconciliation()):
                    reconciled = tuple(verdicts)
                    show_reconciliation(verdicts, aid, seen.t)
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
        saved = False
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

    def show_reconciliation(verdicts: list[Reconciled], action_id: int, t: float) -> None:
        counts = Reconciled.tally(verdicts)
        log.info("the stored beliefs against what is seen now: %s", ", ".join(f"{n} {v}" for v, n in counts.items()))
        for r in verdicts:
            if r.verdict in ("dropped", "revised"):
                log.info("  %s %s: %s", r.object_id, r.verdict, r.reason)
        if rec is not None:
            from services.reasoner.view import show_reconciliation as show

            show(rec, verdicts, action_id, t)

    try:
        with node:
            node.run(inbox, handle, idle, rejects=(ValueError,))  # ReasonerError is one
    finally:
        try:
            leave()
        finally:
            if db is not None:
                db.close()
            if journal is not None:
                journal.close()
    return node.stats


def start_model(shelf: ShelfSpec, order: EpisodeReset, db: WorldModelStore | None, margin: float,
                limits: InputLimits) -> tuple[WorldModel, str]:
    """The world model an episode starts from, and how it came: at a store visit with memory,
    the shelf's stored model (its beliefs to be reconciled with what the robot sees now); else
    an empty one."""
    stored = db.load(shelf.name, margin) if order.visit is not None and order.memory and db is not None else None
    if stored is not None and stored.shelf != shelf:
        log.warning("the stored model of %s is of another shelf than the work order's: not used", shelf.name)
        return WorldModel(shelf, margin, limits), "an empty world model (the stored one is of another shelf)"
    if stored is None:
        return WorldModel(shelf, margin, limits), "an empty world model"
    stored.limits = limits
    stored.begin_visit()
    return stored, f"the stored world model ({len(stored.stored_objects())} objects, saved at t={stored.last_t})"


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
    ap.add_argument("--world-models", type=Path, metavar="DIR",
                    help="the store's world-model database (Oxigraph, a folder; made if missing): at a store visit "
                         "the shelf's stored model is loaded, and every shelf's model is saved when it is done, "
                         "when the robot leaves it and when the reasoner stops; default: none")
    add_limit_args(ap)
    return ap


def main(argv: list[str] | None = None) -> int:
    """``syrepoe-reasoner``: the service as a process."""
    ap = parser()

    def configure(args: argparse.Namespace, shelf: ShelfSpec | None) -> ReasonerConfig:
        if args.snapshot_every < 1:
            raise ValueError(f"--snapshot-every must be at least 1, got {args.snapshot_every}")
        if args.journal is not None and not args.journal.parent.is_dir():
            raise ValueError(f"--journal {args.journal}: the folder {args.journal.parent} does not exist")
        if args.world_models is not None:
            if args.world_models.exists() and not args.world_models.is_dir():
                raise ValueError(f"--world-models {args.world_models}: not a folder (the database is a folder)")
            from services.reasoner.memory import StoreError, WorldModelStore

            try:  # before connecting: a database another process holds is a usage error, said at once
                WorldModelStore(args.world_models).close()
            except StoreError as e:
                raise ValueError(f"--world-models: {e}") from None
        return ReasonerConfig(shelf, args.pose_margin, args.vision_only, limits_from(args), args.journal,
                              args.snapshot_every, args.world_models)

    return serve("reasoner", ap, argv, configure, run)

if __name__ == "__main__":
    raise SystemExit(main())
