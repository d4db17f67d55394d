"""Benchmark: what security costs ``syrepoe episode`` on loopback. The same seeded episodes
(``--random``, the kinematic world, one stack for all) run as peers (the default: one hop per
message), as clients through the router (``--via-router``: what access control needs, since it
applies to what the router routes), and secure (``--secure``: clients with mutual TLS and the
router's access control). Reported: success, episodes per second (start-up included), and the
decision latency across the processes (p50, p99).

    .venv/bin/python -m bench.bench_security [--episodes 200] [--rows 2 --depth 5] [--repeats 2]
"""

from __future__ import annotations

import argparse
import os
import platform
import time

from bench.stats import ROOT, percentile, run_episodes, run_main
from syrepoe.processes import prepare_tls

MODES = {"peers": (), "via router": ("--via-router",), "secure (mTLS + ACL)": ("--secure",)}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--episodes", type=int, default=200, help="episodes per mode (default 200)")
    ap.add_argument("--rows", type=int, default=2, help="rows of the shelf (default 2)")
    ap.add_argument("--depth", type=int, default=5, help="objects per row (default 5)")
    ap.add_argument("--repeats", type=int, default=2, help="runs per mode, interleaved (the machine's speed drifts)")
    args = ap.parse_args(argv)
    logs = ROOT / "out" / "bench-security"
    tls = prepare_tls(logs / "tls")
    print(f"# security cost: {args.episodes} episodes on {args.rows}x{args.depth}, {platform.node()}, "
          f"{os.cpu_count()} cores, {time.strftime('%Y-%m-%d')}")
    print("| mode | run | success | episodes/s | decision p50 (ms) | decision p99 (ms) |")
    print("|---|---|---|---|---|---|")
    for run in range(args.repeats):
        for mode, extra in MODES.items():
            start = time.monotonic()
            reports, _ = run_episodes(args.rows, args.depth, range(args.episodes), logs / mode.split()[0],
                                      *extra, "--tls-dir", str(tls), timeout_per_episode=30)
            seconds = time.monotonic() - start
            ok = sum(bool(r["success"]) for r in reports)
            ms = [float(d) for r in reports for d in r["decision_ms"]]  # type: ignore[attr-defined]
            print(f"| {mode} | {run + 1} | {ok}/{args.episodes} | {len(reports) / seconds:.2f} | "
                  f"{percentile(ms, 0.5):.2f} | {percentile(ms, 0.99):.2f} |", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(run_main(main))
