"""What every service's ``main()`` does: common options, logging, the Zenoh session, the stop
signal and the Rerun recording, and the service's :class:`~shared.node.Node` built from them,
around the service's own ``run(node, config)``."""

from __future__ import annotations

import argparse
import logging
import sys
import threading
from collections.abc import Callable
from pathlib import Path
from typing import TypeVar

from shared.bus import DEFAULT_ROUTER, open_client, stop_on_signals
from shared.helptext import HelpFormatter, plain
from shared.keys import Keys
from shared.messages import ShelfSpec
from shared.node import Node
from shared.recording import add_args, open_recording
from shared.security import Credentials, identity
from shared.shelves import KnowledgeBaseError, grid_shelf

C = TypeVar("C")


def service_parser(service: str, description: str | None, shelf: bool = True) -> argparse.ArgumentParser:
    """The options every service takes (router, robot and shelf names, shelf size, recording).
    ``--shelf`` names the keys' shelf segment (the stack's place in the key space); the shelf a
    service works on is ``--rows``/``--depth``, or the one the work order names."""
    ap = argparse.ArgumentParser(prog=f"syrepoe-{service}", description=plain(description),
                                 formatter_class=HelpFormatter)
    ap.add_argument("--router", default=DEFAULT_ROUTER, help=f"the Zenoh router (default {DEFAULT_ROUTER})")
    ap.add_argument("--peer-listen", metavar="ENDPOINT",
                    help="run as a Zenoh peer listening here (e.g. tcp/127.0.0.1:0) and talk to the other "
                         "services directly; default: a client, everything through the router")
    ap.add_argument("--robot", default="robot1", help="robot name in the key expressions")
    ap.add_argument("--shelf", default="shelf1", help="the shelf segment of the key expressions (default shelf1); "
                                                      "the shelf stocked is --rows/--depth or the work order's")
    if shelf:
        ap.add_argument("--rows", type=int, help="rows of the shelf (2: the real shelf); with --depth. Without "
                                                 "them the service starts without a shelf and takes it from the "
                                                 "first work order (an episode reset naming a shelf)")
        ap.add_argument("--depth", type=int, help="objects per row (3: the real shelf); with --rows")
    ap.add_argument("--tls", type=Path, metavar="DIR",
                    help="authenticate with mutual TLS: DIR holds ca.crt and this process's <robot>.<service>.crt "
                         "and .key (`syrepoe certs DIR`); the router must listen on a tls/ endpoint")
    ap.add_argument("--password-file", type=Path, metavar="FILE",
                    help="authenticate with user/password instead: the user is <robot>.<service>, the password "
                         "the first line of FILE")
    add_args(ap)
    return ap


def serve(service: str, ap: argparse.ArgumentParser, argv: list[str] | None,
          configure: Callable[[argparse.Namespace, ShelfSpec | None], C],
          run: Callable[[Node, C], object]) -> int:
    """Parses ``argv``, checks the configuration before connecting (a bad one is a usage
    error), then calls ``run(node, config)`` with a node on a session, the stop event and the
    recording; closes both. The exit status is what ``run`` returns if it is an int, else 0."""
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.DEBUG if getattr(args, "verbose", False) else logging.INFO,
                        format=f"%(asctime)s {service} %(levelname)s %(message)s")
    try:
        keys = Keys(args.robot, args.shelf)
        shelf = _shelf(args) if hasattr(args, "rows") else None
        config = configure(args, shelf)
        credentials = _credentials(args, service)
    except (ValueError, KnowledgeBaseError) as e:
        ap.error(str(e))
    stop = threading.Event()
    stop_on_signals(stop)
    try:
        session = open_client(args.router, peer_listen=args.peer_listen, give_up=stop, credentials=credentials)
    except ConnectionError as e:
        if stop.is_set():
            return 0  # told to stop before the router was reached
        print(f"syrepoe-{service}: error: {e}", file=sys.stderr)
        return 1
    rec = open_recording(service, args)
    try:
        status = run(Node(service, session, keys, stop, rec), config)
        return status if isinstance(status, int) else 0
    finally:
        session.close()
        if rec is not None:
            rec.flush()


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
            password = args.password_file.read_text(encoding="utf-8").splitlines()[0].strip()
        except (OSError, IndexError, UnicodeDecodeError) as e:
            raise ValueError(f"--password-file {args.password_file}: no password in it ({e})") from None
    credentials = Credentials(identity(args.robot, service), args.tls, password)
    credentials.check()
    return credentials
