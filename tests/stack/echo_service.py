"""A service added to the stack by one entry of the table: it hears the arm's results and says
how many it has heard on its own topic (``echo/heard``). Only the tests start it
(tests/stack/test_new_service.py); ``--try-forbidden`` makes it also try to command the arm,
which its row does not allow: the secure router must drop that."""

from __future__ import annotations

import argparse
import sys

from syrepoe.shared.config import StackConfig
from syrepoe.shared.messages import ArmCommand, ArmResult, ServiceStats, ShelfSpec
from syrepoe.shared.node import Node, Received
from syrepoe.shared.service import serve, service_parser
from syrepoe.shared.stack import STACK, Service, Topic
from syrepoe.shared.wire import encode

# the one entry: the service, and the topic it adds
ECHO = Service("echo", "tests.stack.echo_service", "counts the arm's results", publishes=("echo/heard",),
               subscribes=("arm/result",), work_order=False, shelf=False, recorded=False, required=False)
ECHO_STACK = STACK.plus(ECHO, Topic("echo/heard", (ServiceStats,), "how many results echo heard, echo -> anyone"))


class Echo:
    """Its state: the results heard."""

    def __init__(self, node: Node) -> None:
        self.node, self.count = node, 0
        self.results = node.subscribe(node.keys.result, ArmResult)
        self.heard = node.publisher(node.keys.topic("echo/heard"))

    def handle(self, _: Received[ArmResult]) -> None:
        self.count += 1
        self.heard.put(ServiceStats("echo", {"arm/result": self.count}, {}))


def run(node: Node, try_forbidden: bool) -> int:
    """Publishes the count of results heard after each one, until the node's stop."""
    echo = Echo(node)
    node.ready()
    if try_forbidden:  # past the node's own check (it would refuse), straight to the router
        node.session.put(node.keys.command, encode(ArmCommand(99, "observe")))
    with node:
        node.run(echo.results, echo.handle)
    return 0


def main(argv: list[str] | None = None) -> int:
    ap = service_parser("echo", __doc__, stack=ECHO_STACK)
    ap.add_argument("--try-forbidden", action="store_true", help="also put a command on arm/command (denied)")

    def configure(args: argparse.Namespace, _: ShelfSpec | None, __: StackConfig) -> bool:
        return bool(args.try_forbidden)

    return serve("echo", ap, argv, configure, run, stack=ECHO_STACK)


if __name__ == "__main__":
    sys.exit(main())
