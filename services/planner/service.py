"""The planner service: plans on the reasoner's row abstraction and drives the episodes.

The decision policy is :mod:`.policy` (a suggested sideways push, else the first step of an
optimal plan on the rows), one episode on the bus is :mod:`.episode` (the loop of thesis Fig.
3.2, a required service that goes away waited for), a store run's work orders :mod:`.orders`.
This module runs the episodes in turn: without work orders one episode in the world the arm
has; with them, each starts with a reset of every service that takes work orders. With a
journal, a restarted planner resumes its episode and its report keeps what came before.
"""

from __future__ import annotations

import argparse
import logging
import sys
import time
from collections.abc import Iterator
from dataclasses import asdict

from syrepoe.services.planner.episode import EpisodeReport, PlannerConfig, report_of, run_episode
from syrepoe.services.planner.journal import PlannerJournal, Reported, Resume, Started
from syrepoe.services.planner.orders import store_orders, store_shelves
from syrepoe.services.planner.policy import next_command, warm_up
from syrepoe.shared import jsonout
from syrepoe.shared.bus import answer, reset_services, wait_alive
from syrepoe.shared.config import StackConfig
from syrepoe.shared.messages import EpisodeReset, ShelfSpec, StockRequest, StockResult
from syrepoe.shared.node import Inbox, Node
from syrepoe.shared.options import add_seed, add_store_visits
from syrepoe.shared.service import serve, service_parser
from syrepoe.shared.stack import REQUIRED, WORK_ORDER_TAKERS
from syrepoe.shared.wire import encode

__all__ = ["PlannerConfig", "episodes", "main", "next_command", "parser", "run", "run_episode"]
log = logging.getLogger("syrepoe.planner")


def episodes(node: Node, config: PlannerConfig, journal: PlannerJournal | None = None,
             resume: Resume | None = None) -> Iterator[EpisodeReport]:
    """The episodes of ``config``, one report each: without resets one episode in the world
    the arm has; else, per reset, the arm and the reasoner start afresh (a new world, an empty
    world model) and an episode runs (:func:`run_episode`); ``journal`` records them. ``resume``:
    what the journal held at a restart: the episodes reported already are left out and the one
    under way is resumed."""
    session, keys, rec = node.session, node.keys, node.rec
    resume = resume or Resume()
    first = True
    settings: dict[str, dict[str, object]] = {}
    for n, reset in enumerate(config.resets or (None,)):
        if node.stop.is_set() or n in resume.reported:
            continue
        under_way = resume if resume.episode == n else None
        if reset is not None and under_way is None:
            try:
                if first:
                    wait_alive(session, keys, REQUIRED, 30.0, give_up=node.stop)  # SIGTERM ends the wait
                give_work_order(node, reset, config.recovery_timeout, config.takers)
            except (RuntimeError, TimeoutError) as e:  # this episode cannot run; the next work order may
                failed = report_of(reset)
                failed.error = str(e)
                first = False
                yield failed
                if journal is not None:
                    journal.write(Started(n))
                    journal.write(Reported(n, False))
                continue
            if rec is not None:  # its line in the log comes with the first image (on the world's clock)
                rec.at_order(reset)
        if journal is not None and under_way is None:
            journal.write(Started(n))
        elif under_way is not None:
            log.info("episode %d resumed at action %d (%d results heard before the restart)", n,
                     -1 if under_way.last_sent is None else under_way.last_sent.action_id, len(under_way.heard))
        report = run_episode(node, config, alive_timeout=30.0 if first else None, journal=journal, resume=under_way,
                             order=reset, settings=settings)
        settings = settings or report.settings  # asked once a run: every process reads the run's one file
        first = False
        yield report
        if journal is not None:
            journal.write(Reported(n, report.success))


def give_work_order(node: Node, order: EpisodeReset, recovery_timeout: float, services: tuple[str, ...] = (),
                    ) -> None:
    """Resets every service that takes work orders (``services``: these only) with ``order``. One that
    is away at an episode boundary (killed, restarting) is waited for, up to ``recovery_timeout`` s,
    and the order given again (to every one: an order given twice is the same world, a store
    visit's customers come once); RuntimeError if one refuses it, TimeoutError if one stays away."""
    takers = services or WORK_ORDER_TAKERS
    deadline = time.monotonic() + recovery_timeout
    while True:
        try:
            reset_services(node.session, node.keys, order, takers)
            return
        except TimeoutError as e:
            left = deadline - time.monotonic()
            if left <= 0 or node.stop.is_set():
                raise TimeoutError(f"{e}, nor within the recovery time ({recovery_timeout:g} s)") from None
            log.warning("%s: waiting up to %.0f s for the services to be up, then giving the order again", e, left)
            try:
                wait_alive(node.session, node.keys, takers, left, give_up=node.stop)
            except TimeoutError as away:
                raise TimeoutError(f"{e}, nor within the recovery time ({recovery_timeout:g} s): {away}") from None


def run(node: Node, config: PlannerConfig) -> int:
    """Runs the episodes and prints each report as a JSON line; with ``config.stay``, then stays
    up until ``node.stop``. Exit status 0 if every episode succeeded, else 1 (with a journal, the
    episodes reported before a restart count too)."""
    for shelf in {s.name: s for s in (config.shelf, *(r.shelf for r in config.resets)) if s is not None}.values():
        warm_up(shelf)
    journal = None if config.journal is None else PlannerJournal(config.journal)
    resume = None if journal is None else journal.read()
    ok = resume is None or all(resume.reported.values())
    # a planner that stays takes stock requests from the start: one asked for while the first
    # episodes run waits for them (declared only after them, a call right after the first report
    # found no one to answer it)
    requests = node.requests(node.keys.topic("planner/stock"), StockRequest) if config.stay else None
    try:
        for report in episodes(node, config, journal, resume):
            print(jsonout.dumps(asdict(report)), file=sys.stdout, flush=True)
            ok &= report.success
    finally:
        if journal is not None:
            journal.close()
    if requests is not None:
        stay(node, config, requests, first=max(1, len(config.resets)))
    node.close()
    return 0 if ok else 1


def stay(node: Node, config: PlannerConfig, requests: Inbox[StockRequest], first: int) -> None:
    """Until ``node.stop``: every stock request (``planner/stock``, in ``requests``) is an episode,
    numbered from ``first``, in a new world (seed ``config.seed`` + its number, or
    ``config.initial``), its report printed as the others are and its result the answer. One at a
    time: a request that comes during an episode waits for it (Zenoh holds the asker's query until
    its timeout)."""
    node.ready()
    episode = first
    settings: dict[str, dict[str, object]] = {}
    while not node.stop.is_set():
        received = requests.get(timeout=0.5)
        if received is None or received.query is None:
            continue
        log.info("stock request from %s: episode %d", received.message.by, episode)
        order = EpisodeReset(episode, config.seed + episode, config.initial, config.shelf)
        try:
            give_work_order(node, order, config.recovery_timeout, config.takers)
        except (RuntimeError, TimeoutError) as e:
            result = StockResult(episode, False, f"the work order failed: {e}")
        else:
            report = run_episode(node, config, order=order, settings=settings)
            settings = settings or report.settings
            print(jsonout.dumps(asdict(report)), file=sys.stdout, flush=True)
            result = StockResult(episode, report.success, summary(report))
        node.accept(received.key)
        answer(received.query, encode(result))
        episode += 1


def summary(report: EpisodeReport) -> str:
    """One line on an episode: success or not, its actions, the objects known and present, its error."""
    line = (f"{'success' if report.success else 'failed'}: {len(report.actions)} actions, {report.objects_known}/"
            f"{report.objects_present} objects known")
    return line + (f"; {report.error}" if report.error else "")


def parser() -> argparse.ArgumentParser:
    """The options of ``syrepoe-planner``."""
    ap = service_parser("planner", __doc__, journal="record the episodes in FILE (a restarted planner resumes the "
                                                    "episode under way and its report keeps what came before)")
    ap.add_argument("--verbose", action="store_true", help="log every reasoner state")
    ap.add_argument("--stay", action="store_true", help="after the episode, stay up until stopped (syrepoe up), "
                                                        "running an episode whenever one is asked for (planner/stock: "
                                                        "the ROS 2 bridge's stock_shelf) in a new world from --seed "
                                                        "+ its number (or --initial)")
    ap.add_argument("--episodes", type=int, default=1,
                    help="run this many episodes on the running stack, seeds --seed, --seed + 1, ...; each "
                         "starts with a reset of the arm's world and the reasoner (default 1: the world the "
                         "arm started with, no reset); one JSON line per episode")
    ap.add_argument("--fresh-world", action="store_true",
                    help="start every episode, a single one too, with a reset: a new world from --seed (or "
                         "--initial) and an empty world model (compose's planner job: each run a new episode)")
    add_seed(ap, "the first episode's seed (with --episodes or --fresh-world), or the store run's (with --store)")
    ap.add_argument("--takers", type=lambda v: tuple(n for n in v.split(",") if n), default=WORK_ORDER_TAKERS,
                    metavar="NAMES", help="the services every work order goes to, comma-separated (default the "
                                          f"table's: {','.join(WORK_ORDER_TAKERS)}; the launcher says which when "
                                          "its stack has more, e.g. the ROS 2 bridge)")
    ap.add_argument("--initial", help="SPEC of every episode's world (with --episodes or --fresh-world; default: "
                                      "the generator)")
    store = ap.add_argument_group("a store run", "work orders for a store's shelves (the services may start "
                                                 "without a shelf)")
    add_store_visits(store, required=False)
    return ap


def work_orders(args: argparse.Namespace, shelf: ShelfSpec | None) -> tuple[EpisodeReset, ...]:
    """The episodes' work orders the options ask for (none: one episode in the arm's world);
    ValueError naming the options that do not go together."""
    if args.episodes < 1:
        raise ValueError(f"--episodes must be at least 1, got {args.episodes}")
    fresh = args.episodes > 1 or args.fresh_world
    if args.store is not None:
        if fresh or args.initial is not None:
            raise ValueError("--store makes its own work orders: leave out --episodes, --fresh-world and --initial")
        if args.visits < 1:
            raise ValueError(f"--visits must be at least 1, got {args.visits}")
        return store_orders(store_shelves(args.store, args.shelves), args.visits, args.seed, not args.no_memory)
    if args.visits != 1 or args.shelves is not None or args.no_memory:
        raise ValueError("--visits, --shelves and --no-memory go with --store")
    return tuple(EpisodeReset(i, args.seed + i, args.initial, shelf) for i in range(args.episodes)) if fresh else ()


def planner_config(args: argparse.Namespace, shelf: ShelfSpec | None, settings: StackConfig) -> PlannerConfig:
    """The planner's config from its options and the stack's settings; ValueError without a shelf
    or work orders. What the pose filter decides: the check of a "done" short of the capacity and
    the fresh images before acting on an uncertain front object, under kalman only (the paper's
    rule keeps no measured variance)."""
    resets = work_orders(args, shelf)
    if shelf is None and not resets:
        raise ValueError("the planner needs a shelf: --rows and --depth (the services' shelf), or --store")
    p, kalman = settings.planner, settings.reasoner.pose_filter == "kalman"
    return PlannerConfig(shelf, p.max_actions, p.step_timeout, resets, args.stay, p.recovery_timeout, args.journal,
                         settings.reasoner.pose_margin, kalman, p.look_again / 1000.0 if kalman else 0.0, args.seed,
                         args.initial, args.takers)


def main(argv: list[str] | None = None) -> int:
    """``syrepoe-planner``: runs the episodes and prints each report as JSON; exit 1 if one failed."""
    return serve("planner", parser(), argv, planner_config, run)


if __name__ == "__main__":
    raise SystemExit(main())
