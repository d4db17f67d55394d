"""What every service's ``main()`` does: common options (and those of its section of the stack's
configuration, :mod:`syrepoe.shared.config`), logging, the Zenoh session, the stop signal and the
Rerun recording, and the service's :class:`~syrepoe.shared.node.Node` built from them, around the
service's own ``run(node, config)``."""

from __future__ import annotations

import argparse
import logging
import os
import sys
import threading
from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar

from syrepoe.shared import argtypes
from syrepoe.shared.bus import DEFAULT_ROUTER, open_client, stop_on_signals
from syrepoe.shared.config import StackConfig, add_config_options, add_options, flat, from_args
from syrepoe.shared.helptext import HelpFormatter, plain
from syrepoe.shared.keys import Keys
from syrepoe.shared.messages import ShelfSpec, Shown
from syrepoe.shared.node import Node, Publisher
from syrepoe.shared.options import add_key_names
from syrepoe.shared.recording import Recording, add_args, local_sink, part_path, stream_to
from syrepoe.shared.security import Credentials, identity
from syrepoe.shared.shelves import KnowledgeBaseError, grid_shelf
from syrepoe.shared.stack import STACK, Stack

C = TypeVar("C")
log = logging.getLogger("syrepoe.service")


def service_parser(service: str, description: str | None, stack: Stack = STACK,
                   journal: str | None = None) -> argparse.ArgumentParser:
    """The options every service takes (router, robot and shelf names, shelf size, recording, the
    configuration) and those of its section of the configuration, as its entry in ``stack`` says.
    ``--shelf`` names the keys' shelf segment (the stack's place in the key space); the shelf a
    service works on is ``--rows``/``--depth``, or the one the work order names. A journaled
    service (the table's ``journaled``) takes ``--journal FILE``; ``journal`` says what it keeps (its help)."""
    entry = stack[service]
    shelf = entry.shelf
    ap = argparse.ArgumentParser(prog=entry.script or f"python -m {entry.module}", description=plain(description),
                                 formatter_class=HelpFormatter)
    ap.add_argument("--router", default=DEFAULT_ROUTER, help=f"the Zenoh router (default {DEFAULT_ROUTER})")
    ap.add_argument("--peer-listen", metavar="ENDPOINT",
                    help="run as a Zenoh peer listening here (e.g. tcp/127.0.0.1:0) and talk to the other "
                         "services directly; default: a client, everything through the router")
    add_key_names(ap, " (default shelf1); the shelf stocked is --rows/--depth or the work order's")
    if shelf:
        ap.add_argument("--rows", type=int, help="rows of the shelf (2: the real shelf); with --depth. Without "
                                                 "them the service starts without a shelf and takes it from the "
                                                 "first work order (an episode reset naming a shelf)")
        ap.add_argument("--depth", type=int, help="objects per row (3: the real shelf); with --rows")
    ap.add_argument("--tls-dir", "--tls", dest="tls", type=Path, metavar="DIR",
                    help="authenticate with mutual TLS: DIR holds ca.crt and this process's <robot>.<service>.crt "
                         "and .key (`syrepoe certs DIR`); the router must listen on a tls/ endpoint")
    ap.add_argument("--password-file", type=Path, metavar="FILE",
                    help="authenticate with user/password instead: the user is <robot>.<service>, the password "
                         "the first line of FILE")
    if entry.journaled:
        ap.add_argument("--journal", type=argtypes.file_in_a_folder, metavar="FILE",
                        help=f"{journal or 'keep the service state in FILE'}; at start, go on from what FILE holds "
                             "(a restart loses nothing); default: no journal")
    if entry.recorded:
        add_args(ap)
    settings = ap.add_argument_group("settings", "the stack's configuration (--config, --set) and this service's "
                                                 "settings; an option given here goes over the file")
    add_config_options(settings)
    if entry.settings is not None:
        add_options(settings, entry.settings)
    return ap


def serve(service: str, ap: argparse.ArgumentParser, argv: list[str] | None,
          configure: Callable[[argparse.Namespace, ShelfSpec | None, StackConfig], C],
          run: Callable[[Node, C], object], stack: Stack = STACK) -> int:
    """Parses ``argv``, checks the configuration before connecting (a bad one is a usage
    error), then calls ``run(node, config)`` with a node on a session, the stop event and the
    recording; closes both. ``configure(args, shelf, settings)`` makes the service's config from
    its options, the shelf of ``--rows``/``--depth`` and the stack's configuration. The exit
    status is what ``run`` returns if it is an int, else 0."""
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.DEBUG if getattr(args, "verbose", False) else logging.INFO,
                        format=f"%(asctime)s {service} %(levelname)s %(message)s")
    try:
        keys = Keys(args.robot, args.shelf)
        shelf = _shelf(args) if hasattr(args, "rows") else None
        settings = from_args(args)
        config = configure(args, shelf, settings)
        credentials = _credentials(args, service)
    except (ValueError, KnowledgeBaseError) as e:
        ap.error(str(e))
    stop = threading.Event()
    stop_on_signals(stop)
    try:
        session = open_client(args.router, peer_listen=args.peer_listen, give_up=stop, credentials=credentials)
    except ValueError as e:  # options that cannot work together (a tls/ router, no certificates)
        ap.error(str(e))
    except ConnectionError as e:
        if stop.is_set():
            return 0  # told to stop before the router was reached
        print(f"syrepoe-{service}: error: {e}", file=sys.stderr)
        return 1
    node = Node(service, session, keys, stop, stack=stack, settings=settings)
    try:
        node.rec = open_recording(service, args, node) if stack[service].recorded else None
        log.info("settings: %s", " ".join(f"{k}={v}" for k, v in flat(settings).items()))
        status = run(node, config)
        return status if isinstance(status, int) else 0
    except OSError as e:  # its journal or recording cannot be written (a full or read-only disk): one line
        print(f"syrepoe-{service}: error: {e.strerror or e}"
              + (f": {e.filename}" if e.filename else ""), file=sys.stderr, flush=True)
        return 1
    finally:
        if node.rec is not None:  # its last message to the recorder, before the session goes
            node.rec.flush()
        session.close()


def _shelf(args: argparse.Namespace) -> ShelfSpec | None:
    """The shelf of ``--rows``/``--depth`` (both or neither: None, the service has no shelf yet)."""
    if (args.rows is None) != (args.depth is None):
        raise ValueError("--rows and --depth go together: give both (the shelf) or neither (no shelf until a "
                         "work order names one)")
    return None if args.rows is None else grid_shelf(args.rows, args.depth)


def _credentials(args: argparse.Namespace, service: str) -> Credentials | None:
    """The process's credentials from ``--tls`` / ``--password-file`` (None: none); ValueError
    naming what is missing or wrong."""
    if args.tls is None and args.password_file is None:
        return None
    if args.peer_listen is not None:
        raise ValueError("--tls and --password-file need every message through the router (its access control "
                         "applies to what it routes): leave out --peer-listen")
    password = None
    if args.password_file is not None:
        try:
            mode = args.password_file.stat().st_mode & 0o777
        except OSError as e:
            raise ValueError(f"--password-file {args.password_file}: cannot be read ({e.strerror})") from None
        if mode & 0o077:  # as ssh does with a key: a secret others can read is no secret
            raise ValueError(f"--password-file {args.password_file}: readable by others (mode {mode:o}): "
                             f"chmod 600 {args.password_file}")
        try:
            password = args.password_file.read_text(encoding="utf-8").splitlines()[0].strip()
        except (OSError, IndexError, UnicodeDecodeError) as e:
            raise ValueError(f"--password-file {args.password_file}: no password in it ({e})") from None
    credentials = Credentials(identity(args.robot, service), args.tls, password)
    credentials.check()
    return credentials


HELD_MOST = 2000  # messages a service holds for a recorder that does not listen yet (then: dropped, counted)


class ToRecorder:
    """Sends what a service shows to the recorder; what it shows before the recorder listens (the
    legend at its start: the planner waits for the recorder before the first action, not the others
    for their start) is held, up to :data:`HELD_MOST` messages, and sent once it does (Zenoh's
    matching status: ~1 us a message)."""

    def __init__(self, publisher: Publisher) -> None:
        self.publisher = publisher
        self.held: list[Shown] = []
        self.dropped = 0

    def __call__(self, shown: Shown) -> None:
        status: Any = self.publisher.zenoh.matching_status  # a MatchingStatus (zenoh's stub says bool)
        if not status.matching:
            if len(self.held) < HELD_MOST:
                self.held.append(shown)
            else:
                if not self.dropped:  # said once: the recording misses what follows until the recorder listens
                    log.warning("no recorder listens and %d messages are held: what is shown next is dropped",
                                HELD_MOST)
                self.dropped += 1
            return
        for earlier in self.held:
            self.publisher.put(earlier)
        self.held.clear()
        self.publisher.put(shown)


def open_recording(service: str, args: argparse.Namespace, node: Node) -> Recording | None:
    """The service's recording: to the run's recorder (``--recorder``: over ``node``'s session,
    Rerun's SDK not loaded), or a part of its own (``--record-dir``, and live to ``--connect``'s
    viewer: the SDK loaded here); None when the run is neither recorded nor watched."""
    if args.recorder:
        return Recording(ToRecorder(node.publisher(node.keys.record(service), outlives=True)), service, os.getpid())
    if not args.recording_id or not (args.record_dir or args.connect):
        return None
    stream = stream_to(args.recording_id, part_path(args.record_dir, service) if args.record_dir else None,
                       args.connect or None)
    return Recording(local_sink(stream), service, os.getpid())
