"""Benchmark: episodes that survive a crash. Each episode (``syrepoe episode``, the kinematic
world, a random shelf from the thesis' generator) has one of its six processes killed with
SIGKILL at a seeded moment: after a seeded number of the arm's results, plus a seeded offset of
up to 50 ms. The launcher restarts it; the reasoner, the arm and the planner go on from their
journals. Each episode is checked: success, the world model exactly the ground truth, and
every action executed once: the arm's journal (the world's own log) holds each action id
once, in order, and the report's actions are exactly those. Reported: success rate, and the
recovery time (p50, max) per process: from the kill to the result of the second action after
the last one whose result had come (the one in flight at the kill may end anyway, so the next
one is the first the stack decided and carried out whole after the crash).

``--boundary``: the kill comes at an episode boundary instead. Each run is ``syrepoe episode
--episodes 2``; the process is killed a seeded 0-150 ms after the reasoner reports the first
episode's shelf done, the time in which the planner takes the report (ground truth, settings)
and resets the services for the second. Both episodes must succeed with exact models.

    .venv/bin/python -m bench.bench_faults [--episodes 100] [--rows 5 --depth 10] [--boundary]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import queue
import random
import signal
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from bench.stats import ROOT, percentile, run_main
from syrepoe.processes import free_port, prepare_tls
from syrepoe.services.arm.journal import ArmJournal
from syrepoe.shared.bus import open_client
from syrepoe.shared.keys import Keys
from syrepoe.shared.messages import ArmResult, ReasonerState
from syrepoe.shared.security import Credentials
from syrepoe.shared.stack import SERVICES as ORDER
from syrepoe.shared.wire import decode

LOGS = ROOT / "out" / "bench-faults"


@dataclass
class FaultRun:
    """One episode with one kill: what was killed and when, how it ended, and what is wrong (none: all good)."""

    process: str
    seed: int
    after_results: int
    report: dict[str, object]
    recovery_s: float | None  # from the kill to the first result of an action decided after it
    problems: list[str]


def run_with_kill(process: str, seed: int, log_dir: Path, rows: int = 5, depth: int = 10,
                  timeout: float = 120.0, up: bool = False, world: str = "kinematic",
                  extra: tuple[str, ...] = ()) -> FaultRun:
    """An episode of ``syrepoe episode --random --seed SEED`` (``up``: of ``syrepoe up``, stopped
    with Ctrl-C once the planner has reported) whose ``process`` is killed (SIGKILL) at a moment
    drawn from ``seed``; the run checked as the module docstring says. ``extra``: more options of
    the command (say ``--via-router``)."""
    rng = random.Random(f"{process}-{seed}")
    after, offset = rng.randint(1, 2 * rows), rng.uniform(0.0, 0.05)
    port = free_port()
    tls = log_dir.parent / f"{log_dir.name}-tls" if up else None  # up is secure by default
    router = f"{'tls' if tls else 'tcp'}/127.0.0.1:{port}"
    cmd = [str(ROOT / ".venv/bin/syrepoe"), "up" if up else "episode", "--rows", str(rows), "--depth", str(depth),
           "--random", "--seed", str(seed), "--log-dir", str(log_dir), "--port", str(port), "--world", world]
    if tls is not None:
        cmd += ["--tls-dir", str(prepare_tls(tls))]  # made here, so that the observer below has its own
    else:
        cmd += ["--json", "--no-record", "--timeout", str(timeout)]
    cmd += extra
    launcher = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                start_new_session=True)
    results: queue.Queue[tuple[float, int]] = queue.Queue()
    killed_at: float | None = None
    recovery: float | None = None
    problems: list[str] = []
    up_report: list[dict[str, object]] = []
    up_restarts: list[dict[str, object]] = []  # up's lines {"restarted": process, "exit": code, ...}
    session = None
    try:
        # an observer beside the stack: a peer, so that the router's death does not blind it (a
        # secure stack has no peers: then a client with the observer's certificate)
        session = open_client(router, timeout=60.0, peer_listen=None if tls else "tcp/127.0.0.1:0",
                              credentials=None if tls is None else Credentials("robot1.observer", tls))
        session.declare_subscriber(Keys().result, lambda s: results.put(
            (time.monotonic(), decode(s.payload.to_bytes(), ArmResult).action_id)))
        seen = 0
        while seen < after:
            _, action_id = results.get(timeout=timeout)
            seen = max(seen, action_id)
        time.sleep(offset)  # the seeded moment within the next action (a deliberate delay, not a wait)
        pids = json.loads((log_dir / "pids.json").read_text(encoding="utf-8"))
        os.kill(pids[process], signal.SIGKILL)
        killed_at = time.monotonic()
        last = seen
        deadline = killed_at + timeout
        while recovery is None and time.monotonic() < deadline:
            try:
                t, action_id = results.get(timeout=max(0.0, deadline - time.monotonic()))
            except queue.Empty:
                break
            if t < killed_at:  # came before the kill
                last = max(last, action_id)
            elif action_id >= last + 2:  # the action in flight at the kill may have ended anyway
                recovery = t - killed_at
        if up:  # up prints the planner's report as a line of its own (and each restart): then stop it
            assert launcher.stdout is not None
            for line in launcher.stdout:
                if line.startswith('{"restarted"'):
                    up_restarts.append(json.loads(line))
                if line.startswith('{"report"'):
                    up_report.append(json.loads(line)["report"])
                    break
            launcher.send_signal(signal.SIGINT)
    except (queue.Empty, TimeoutError) as e:
        problems.append(f"no result of action {after} within {timeout:g} s" if isinstance(e, queue.Empty) else str(e))
    finally:
        if session is not None:
            session.close()
    try:
        out, err = launcher.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        os.killpg(launcher.pid, signal.SIGKILL)
        out, err = launcher.communicate()
        problems.append("the run did not end")
    reports = up_report if up else [json.loads(line) for line in out.splitlines() if line.startswith("{")]
    report: dict[str, object] = reports[-1] if reports else {}
    if up and report:  # the restarts as an episode's report lists them (those after the report too)
        up_restarts += [json.loads(line) for line in out.splitlines() if line.startswith('{"restarted"')]
        report = {**report, "restarts": [{"process": r["restarted"], "exit": r["exit"]} for r in up_restarts]}
    if not reports:
        problems.append(f"no report (exit {launcher.returncode}): {err.strip().splitlines()[-1:] or ''}")
    else:
        problems += check_run(report, log_dir)
    if killed_at is not None and recovery is None and report.get("done_reported") is not True:
        problems.append("no action after the kill")
    return FaultRun(process, seed, after, report, recovery, problems)


def run_with_boundary_kill(process: str, seed: int, log_dir: Path, rows: int = 5, depth: int = 10,
                           timeout: float = 120.0) -> FaultRun:
    """Two episodes of ``syrepoe episode --episodes 2 --random --seed SEED`` whose ``process`` is
    killed (SIGKILL) a moment drawn from ``seed`` after the first episode's shelf is reported done
    (the boundary: its report, the second episode's reset); both must succeed with exact models."""
    rng = random.Random(f"boundary-{process}-{seed}")
    offset = rng.uniform(0.0, 0.15)
    port = free_port()
    router = f"tcp/127.0.0.1:{port}"
    cmd = [str(ROOT / ".venv/bin/syrepoe"), "episode", "--episodes", "2", "--rows", str(rows), "--depth", str(depth),
           "--random", "--seed", str(seed), "--log-dir", str(log_dir), "--port", str(port), "--world", "kinematic",
           "--json", "--no-record", "--timeout", str(timeout)]
    launcher = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                start_new_session=True)
    done: queue.Queue[float] = queue.Queue()
    problems: list[str] = []
    killed_at: float | None = None
    session = None
    try:
        session = open_client(router, timeout=60.0, peer_listen="tcp/127.0.0.1:0")

        def on_state(sample: object) -> None:
            state = decode(sample.payload.to_bytes(), ReasonerState)  # type: ignore[attr-defined]
            if state.state.done:
                done.put(time.monotonic())

        session.declare_subscriber(Keys().reasoner_state, on_state)
        done.get(timeout=timeout)
        time.sleep(offset)  # the seeded moment within the boundary (a deliberate delay, not a wait)
        pids = json.loads((log_dir / "pids.json").read_text(encoding="utf-8"))
        os.kill(pids[process], signal.SIGKILL)
        killed_at = time.monotonic()
    except queue.Empty:
        problems.append(f"the first episode was not done within {timeout:g} s")
    except ConnectionError as e:
        problems.append(f"the stack did not come up: {e}")
    finally:
        if session is not None:
            session.close()
    try:
        out, err = launcher.communicate(timeout=2 * timeout)
    except subprocess.TimeoutExpired:
        os.killpg(launcher.pid, signal.SIGKILL)
        out, err = launcher.communicate()
        problems.append("the run did not end")
    ended = time.monotonic()
    reports = [json.loads(line) for line in out.splitlines() if line.startswith("{")]
    if len(reports) != 2:
        problems.append(f"{len(reports)} reports of 2 (exit {launcher.returncode}): "
                        f"{err.strip().splitlines()[-1:] or ''}")
    for i, report in enumerate(reports):
        if not report.get("success"):
            problems.append(f"episode {i} failed: {report.get('error')}")
        elif not report.get("model_exact"):
            problems.append(f"episode {i}: world model {report.get('world_model')} is not the truth "
                            f"{report.get('ground_truth')}")
    # recovery: from the kill to the end of the run, less what the second episode took itself
    # (from its first command to its report): the wait for the restarted process and its reset
    recovery = None
    if killed_at is not None and len(reports) == 2 and not problems:
        recovery = max(0.0, ended - killed_at - float(reports[1]["episode_seconds"]))
    return FaultRun(process, seed, -1, reports[-1] if reports else {}, recovery, problems)


def check_run(report: dict[str, object], log_dir: Path) -> list[str]:
    """What is wrong with a run that should have succeeded: its success, its world model against
    the ground truth, and each action executed exactly once (the arm's journal against the report)."""
    problems = []
    if not report.get("success"):
        problems.append(f"failed: {report.get('error')}")
    if not report.get("model_exact"):
        problems.append(f"world model {report.get('world_model')} is not the truth {report.get('ground_truth')}")
    logged = ArmJournal(log_dir / "arm.journal").read()
    if logged is None:
        return [*problems, "no arm journal"]
    ids = [e.command.action_id for e in logged[1]]
    if ids != list(range(len(ids))):
        problems.append(f"the arm executed actions {ids}: not each once, in order")
    executed = [(e.command.action, e.command.row) for e in logged[1] if e.command.action != "observe"]
    reported = [(a["action"], a["row"]) for a in report.get("actions", [])]  # type: ignore[union-attr]
    if executed != reported:
        problems.append(f"the report's {len(reported)} actions are not the {len(executed)} the arm executed")
    return problems


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--episodes", type=int, default=100, help="episodes, one kill each (the processes in turn)")
    ap.add_argument("--rows", type=int, default=5, help="rows of the shelf (default 5)")
    ap.add_argument("--depth", type=int, default=10, help="objects per row (default 10)")
    ap.add_argument("--seed", type=int, default=0, help="the first episode's seed")
    ap.add_argument("--boundary", action="store_true",
                    help="kill at an episode boundary (two episodes a run, see the module docstring)")
    args = ap.parse_args(argv)
    runs: list[FaultRun] = []
    started = time.monotonic()
    for i in range(args.episodes):
        process = ORDER[i % len(ORDER)]
        where = LOGS / f"{'boundary-' if args.boundary else ''}{i:03d}-{process}"
        run = (run_with_boundary_kill(process, args.seed + i, where, args.rows, args.depth) if args.boundary
               else run_with_kill(process, args.seed + i, where, args.rows, args.depth))
        runs.append(run)
        status = "ok" if not run.problems else "; ".join(run.problems)
        when = "at the boundary" if run.after_results < 0 else f"after result {run.after_results:2d}"
        print(f"{i + 1:3d}/{args.episodes} kill {process:<10} {when}: "
              f"recovery {'-' if run.recovery_s is None else f'{run.recovery_s * 1000:.0f} ms'}: {status}",
              file=sys.stderr, flush=True)
    ok = [r for r in runs if not r.problems]
    what = (f"{args.episodes} runs of 2 episodes on {args.rows}x{args.depth}, one SIGKILL each at the boundary"
            if args.boundary else f"{args.episodes} episodes on {args.rows}x{args.depth}, one SIGKILL each")
    print(f"# fault benchmark: {what}; {platform.node()}, {os.cpu_count()} cores, {time.strftime('%Y-%m-%d')}, "
          f"{time.monotonic() - started:.0f} s")
    ok_means = ("both episodes succeeded with exact models" if args.boundary else
                "success with exact model and every action once")
    print(f"{ok_means}: {len(ok)}/{len(runs)} ({100 * len(ok) / len(runs):.0f}%)")
    print("| killed | episodes | ok | recovery p50 (ms) | recovery max (ms) |")
    print("|---|---|---|---|---|")
    for process in ORDER:
        mine = [r for r in runs if r.process == process]
        times = [r.recovery_s * 1000 for r in mine if r.recovery_s is not None]
        if not mine:
            continue
        print(f"| {process} | {len(mine)} | {sum(not r.problems for r in mine)} | "
              f"{percentile(times, 0.5):.0f} | {max(times, default=float('nan')):.0f} |" if times else
              f"| {process} | {len(mine)} | {sum(not r.problems for r in mine)} | - | - |")
    every = [r.recovery_s * 1000 for r in runs if r.recovery_s is not None]
    if every:
        print(f"| all | {len(runs)} | {len(ok)} | {percentile(every, 0.5):.0f} | {max(every):.0f} |")
    for r in runs:
        if r.problems:
            print(f"seed {r.seed} kill {r.process}: {'; '.join(r.problems)}")
    return 0 if len(ok) == len(runs) else 1


if __name__ == "__main__":
    raise SystemExit(run_main(main))
