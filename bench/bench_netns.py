"""Benchmark: the stack across three "hosts" on a bad network, with Linux network namespaces
(root only). ``syr-router`` holds the secure router; ``syr-robot`` the arm and haptics (the
robot); ``syr-server`` perception, the reasoner and the planner; veth pairs join the robot and
the server to the router's namespace, and nothing else (the namespaces are this script's own,
removed at the end). Mutual TLS and the access control are on. Conditions: a clean link, and
the robot's link with 5% random loss each way (nftables in the robot's namespace) and +20 ms
each way (a relay in the router's namespace that holds every chunk 20 ms: there is no netem on
these machines). Reported per condition: success, decision latency (p50, p99), wall time per
episode, and for the pushes the simulated contact-to-stop (max): the arm waits for every
verdict before it moves on, so a slow link costs time, not overshoot.

    .venv/bin/python -m bench.bench_netns [--episodes 10] [--rows 2 --depth 3]
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import platform
import shutil
import subprocess
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

from bench.stats import ROOT, percentile, run_main
from syrepoe.processes import Wiring, commands
from syrepoe.shared.security import create_certificates
from syrepoe.supervisor import BIN, stop_processes

NS = ("syr-router", "syr-robot", "syr-server")
ROBOT_LINK, SERVER_LINK = ("10.77.1.1", "10.77.1.2"), ("10.77.2.1", "10.77.2.2")
PORT, RELAY_PORT = 7447, 7448


def _ip(*args: str) -> None:
    subprocess.run(["ip", *args], check=True, capture_output=True, text=True)


@contextmanager
def namespaces() -> Iterator[None]:
    """The three namespaces and their two links, removed whatever happens."""
    try:
        for ns in NS:
            subprocess.run(["ip", "netns", "del", ns], capture_output=True, check=False)  # a crashed run's
            _ip("netns", "add", ns)
            _ip("-n", ns, "link", "set", "lo", "up")
        for peer, (near, far), dev in (("syr-robot", ROBOT_LINK, "vrobot"), ("syr-server", SERVER_LINK, "vserver")):
            _ip("link", "add", f"{dev}0", "netns", "syr-router", "type", "veth", "peer", "name", f"{dev}1",
                "netns", peer)
            _ip("-n", "syr-router", "addr", "add", f"{near}/24", "dev", f"{dev}0")
            _ip("-n", peer, "addr", "add", f"{far}/24", "dev", f"{dev}1")
            _ip("-n", "syr-router", "link", "set", f"{dev}0", "up")
            _ip("-n", peer, "link", "set", f"{dev}1", "up")
        yield
    finally:
        for ns in NS:
            subprocess.run(["ip", "netns", "del", ns], capture_output=True, check=False)


def lossy(percent: int) -> None:
    """``percent`` % of the robot's packets dropped, each way (nftables in its namespace)."""
    rules = "\n".join([
        "table inet syrloss {",
        f'  chain inbound {{ type filter hook input priority 0; iifname "vrobot1" numgen random mod 100 < {percent} '
        "drop; }",
        f'  chain outbound {{ type filter hook output priority 0; oifname "vrobot1" numgen random mod 100 < {percent} '
        "drop; }",
        "}", ""])
    subprocess.run(["ip", "netns", "exec", "syr-robot", "nft", "-f", "-"], input=rules, check=True, text=True,
                   capture_output=True)


async def _relay(listen: str, port: int, target: tuple[str, int], delay: float) -> None:
    async def pipe(reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        try:
            while chunk := await reader.read(65536):
                await asyncio.sleep(delay)  # the link's delay, this way (chunks keep their order)
                writer.write(chunk)
                await writer.drain()
        finally:
            writer.close()

    async def on_client(reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        # said in its log (what the test checks: the robot's links go through the delay)
        print(f"relaying {writer.get_extra_info('peername')} to {target}, each chunk held {delay * 1000:g} ms",
              flush=True)
        up_reader, up_writer = await asyncio.open_connection(*target)
        await asyncio.gather(pipe(reader, up_writer), pipe(up_reader, writer), return_exceptions=True)

    server = await asyncio.start_server(on_client, listen, port)
    async with server:
        await server.serve_forever()


def relay_main(argv: list[str]) -> None:
    """``python -m bench.bench_netns --relay LISTEN PORT TARGET_PORT DELAY_S`` (in the router's namespace)."""
    listen, port, target, delay = argv[0], int(argv[1]), int(argv[2]), float(argv[3])
    asyncio.run(_relay(listen, port, ("127.0.0.1", target), delay))


@dataclass(frozen=True)
class Condition:
    """One condition's figures."""

    name: str
    success: int
    episodes: int
    p50: float                  # decision latency, ms
    p99: float
    wall_per_episode: float     # s
    pushes: int                 # blocked pushes (they have a contact-to-stop)
    contact_to_stop_max: float  # ms, simulated


def run_condition(name: str, episodes: int, rows: int, depth: int, tls: Path, logs: Path,
                  delay: float | None) -> Condition:
    """One condition's episodes: the stack across the namespaces; the planner's reports summed up."""
    logs.mkdir(parents=True, exist_ok=True)
    procs: dict[str, subprocess.Popen[str]] = {}  # by log name

    def spawn(ns: str, argv: list[str], log: str, capture: bool = False) -> subprocess.Popen[str]:
        out = (logs / log).open("w", encoding="utf-8")
        p = subprocess.Popen(["ip", "netns", "exec", ns, *argv], stdout=subprocess.PIPE if capture else out,
                             stderr=out, text=True, start_new_session=True,
                             env={**os.environ, "PYTHONUNBUFFERED": "1"})
        procs[log] = p
        return p

    robot_router = f"tls/{ROBOT_LINK[0]}:{RELAY_PORT if delay else PORT}"
    server_router = f"tls/{SERVER_LINK[0]}:{PORT}"
    try:
        robot = commands(Wiring(robot_router, listen="tls/0.0.0.0:7447", rows=rows, depth=depth, tls=tls),
                         {"arm": ["--seed", "0"]})
        server = commands(Wiring(server_router, rows=rows, depth=depth, tls=tls))
        spawn("syr-router", [str(BIN / robot["router"][0]), *robot["router"][1:]], "router.log")
        if delay:
            spawn("syr-router", [sys.executable, "-m", "bench.bench_netns", "--relay", ROBOT_LINK[0], str(RELAY_PORT),
                                 str(PORT), str(delay)], "relay.log")
        for svc in ("haptics", "arm"):
            spawn("syr-robot", [str(BIN / robot[svc][0]), *robot[svc][1:]], f"{svc}.log")
        for svc in ("perception", "reasoner"):
            spawn("syr-server", [str(BIN / server[svc][0]), *server[svc][1:]], f"{svc}.log")
        planner = spawn("syr-server", [str(BIN / server["planner"][0]), *server["planner"][1:], "--episodes",
                                       str(episodes), "--seed", "0", "--step-timeout", "60"], "planner.log",
                        capture=True)
        out, _ = planner.communicate(timeout=120 + 60 * episodes)
    finally:
        stop_processes(procs)
    reports = [json.loads(line) for line in out.splitlines() if line.startswith("{")]
    ms = [float(d) for r in reports for d in r["decision_ms"]]
    stops = [p["contact_to_stop_ms"] for r in reports for p in r["simulation"].get("pushes", [])
             if p.get("contact_to_stop_ms") is not None]
    return Condition(name, sum(bool(r["success"]) for r in reports), episodes, percentile(ms, 0.5),
                     percentile(ms, 0.99), sum(r["episode_seconds"] for r in reports) / max(1, len(reports)),
                     len(stops), max(stops, default=float("nan")))


def main(argv: list[str] | None = None) -> int:
    if argv is None and sys.argv[1:2] == ["--relay"]:
        relay_main(sys.argv[2:])
        return 0
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--episodes", type=int, default=10, help="episodes (default 10)")
    ap.add_argument("--rows", type=int, default=2, help="rows of the shelf (default 2)")
    ap.add_argument("--depth", type=int, default=3, help="objects per row (default 3)")
    args = ap.parse_args(argv)
    if os.geteuid() != 0 or shutil.which("nft") is None:
        print("error: needs root (network namespaces) and nftables (apt-get install nftables)", file=sys.stderr)
        return 2
    logs = ROOT / "out" / "bench-netns"
    tls = logs / "tls"
    create_certificates(tls, ["robot1"], hosts=(ROBOT_LINK[0], SERVER_LINK[0], "127.0.0.1"))
    rows = []
    with namespaces():
        rows.append(run_condition("clean", args.episodes, args.rows, args.depth, tls, logs / "clean", None))
        lossy(5)
        rows.append(run_condition("5% loss, +20 ms each way", args.episodes, args.rows, args.depth, tls,
                                  logs / "lossy", 0.020))
    print(f"# across namespaces (router | robot: arm, haptics | server: perception, reasoner, planner), mTLS + ACL; "
          f"{args.episodes} episodes on {args.rows}x{args.depth}; {platform.node()}, {os.cpu_count()} cores, "
          f"{time.strftime('%Y-%m-%d')}")
    print("| robot's link | success | decision p50 (ms) | decision p99 (ms) | wall per episode (s) | pushes | "
          "contact-to-stop max (ms, simulated) |")
    print("|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r.name} | {r.success}/{r.episodes} | {r.p50:.1f} | {r.p99:.1f} | {r.wall_per_episode:.2f} | "
              f"{r.pushes} | {r.contact_to_stop_max:.1f} |")
    return 0 if all(r.success == r.episodes for r in rows) else 1


if __name__ == "__main__":
    raise SystemExit(run_main(main))
