"""One run of the stack on this host: the processes started from the table, supervised, until
the planner has reported its episodes (or store visits); what every run command shares
(``syrepoe episode`` and ``syrepoe store run``: their options, the configuration file every
process reads, the reports)."""

from __future__ import annotations

import argparse
import contextlib
import json
import re
import signal
import sys
import threading
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from syrepoe.shared import argtypes
from syrepoe.shared.config import StackConfig, add_config_options, add_options, write
from syrepoe.shared.stack import STACK
from syrepoe.supervisor import Supervisor
from syrepoe.viewer import merge_parts


@dataclass
class RunResult:
    """What a run gave: the planner's reports (one per episode or visit), the merged recording
    (or what went wrong merging it), the run's seconds and the processes restarted."""

    reports: list[dict[str, Any]]
    recording: str | None = None
    problem: str | None = None
    seconds: float = 0.0
    restarts: list[dict[str, Any]] = field(default_factory=list)


def add_run_options(ap: argparse.ArgumentParser, log_dir: str, record: str, unit: str) -> None:
    """The options of a run command: its settings (``--config``, ``--set`` and the few that are
    asked for most), the router's port, where logs and the recording go, the time per ``unit``."""
    settings = ap.add_argument_group("settings", "the stack's configuration, handed to every process (see "
                                                 "examples/stack.toml and `syrepoe config`)")
    add_config_options(settings)
    add_options(settings, "arm", only=("world",))
    add_options(settings, "planner", only=("max_actions",))
    ap.add_argument("--json", action="store_true", help=f"one JSON line per {unit}")
    ap.add_argument("--port", type=argtypes.port, help="the router's port on 127.0.0.1 (default: a free one)")
    ap.add_argument("--log-dir", default=log_dir, help=f"where the processes' logs go (default {log_dir})")
    ap.add_argument("--record", help=f"the merged Rerun recording (default <log-dir>/{record})")
    ap.add_argument("--no-record", action="store_true", help="record nothing (faster; the benchmarks use it)")
    ap.add_argument("--timeout", type=argtypes.seconds, default=300.0, help=f"seconds per {unit} (default 300)")


def write_settings(settings: StackConfig, log_dir: Path) -> Path:
    """The run's configuration as ``<log-dir>/stack.toml``: the one file every process reads."""
    return write(settings, log_dir / "stack.toml")


def _reports_with_progress(sup: Supervisor, episodes: int, timeout: float,
                           stop: threading.Event | None = None) -> str | None:
    """What the planner prints (a JSON line per episode), across its restarts, with a progress bar
    on a terminal's standard error for more than one episode; None if it did not end within
    ``timeout`` s. It ends early when the supervisor gives up on a process (see :func:`drive`)."""
    from tqdm import tqdm

    expired = threading.Event()

    def expire() -> None:
        expired.set()
        sup.procs[sup.driver].kill()

    timer = threading.Timer(timeout, expire)
    timer.start()
    lines: list[str] = []
    ok = reports = 0
    try:
        with tqdm(total=episodes, unit="episode", file=sys.stderr, disable=None if episodes > 1 else True,
                  dynamic_ncols=True) as bar:
            while True:
                planner = sup.procs[sup.driver]
                assert planner.stdout is not None
                for line in planner.stdout:
                    lines.append(line)
                    if line.startswith("{"):
                        reports += 1
                        ok += '"success": true' in line
                        bar.update(1)
                        bar.set_postfix_str(f"{ok} succeeded")
                code = planner.wait()
                if expired.is_set() or sup.gave_up is not None or reports >= episodes or (stop and stop.is_set()):
                    break
                if not sup.restart(sup.driver, code):  # it crashed: it goes on from its journal
                    break
    finally:
        timer.cancel()
    return None if expired.is_set() else "".join(lines)


def drive(cmds: dict[str, list[str]], log_dir: Path, episodes: int, timeout: float, record: Path | None,
          parts: Path, recording_id: str, world: str, shelves: list[str] | None = None,
          driver: str = STACK.driver.name) -> RunResult | int:
    """Runs the stack of ``cmds`` until the planner has reported ``episodes`` episodes (or ``timeout``
    s pass), restarting what crashes; stops every process, also on Ctrl-C or SIGTERM; merges the
    recording into ``record``. Returns what the run gave, or the exit status after saying on
    standard error why the run failed (the planner gave no report, a process was given up on,
    time ran out, a signal). ``driver``: the process whose reports end the run (the planner)."""
    start = time.monotonic()
    signalled = threading.Event()  # Ctrl-C or SIGTERM: the run ends, every process stopped below
    caught: list[int] = []

    def on_signal(signum: int) -> None:
        caught.append(signum)
        with contextlib.suppress(KeyError):
            sup.procs[driver].kill()  # the wait for its reports ends

    from syrepoe.shared.bus import set_on_signals

    set_on_signals(signalled, on_signal=on_signal)

    def give_up() -> None:  # the run cannot go on without it: end it now, with the reason
        with contextlib.suppress(KeyError):
            sup.procs[driver].kill()

    sup = Supervisor(cmds, log_dir, watched=[n for n in cmds if n != driver], on_give_up=give_up, driver=driver,
                     on_restart=lambda r: print(f"warning: {r.process} exited with {r.exit} and was restarted "
                                                f"({r.at:.2f} s into the run)", file=sys.stderr, flush=True))
    interrupted: str | None = None
    out: str | None = None
    try:
        sup.start()
        out = _reports_with_progress(sup, episodes, timeout, signalled)
        sup.ended.set()
        if caught:
            interrupted = "Ctrl-C" if caught[0] == signal.SIGINT else "SIGTERM"
        elif sup.gave_up is not None:
            name, code, why = sup.gave_up
            print(f"error: {name} exited with {code} before the episodes ended"
                  + ("" if code == 2 else f" ({why})") + f": {last_line(log_dir, name)}",
                  file=sys.stderr)
            return 2 if code == 2 else 1
        elif out is None:
            print(f"error: the episodes did not end within {timeout:g} s (logs in {log_dir})",
                  file=sys.stderr)
            return 1
    finally:
        sup.stop()
    if interrupted is not None:
        recording, problem = (None, None) if record is None else merge_parts(parts, recording_id, record, world,
                                                                             shelves)
        print(f"error: stopped by {interrupted}; every process of the run was stopped"
              + (f"; the recording so far: {recording}" if recording else "")
              + (f"; the recording could not be merged: {problem}" if problem else ""), file=sys.stderr)
        return 130 if interrupted == "Ctrl-C" else 143
    reports = []
    for line in (out or "").strip().splitlines():
        try:
            reports.append(json.loads(line))
        except json.JSONDecodeError:
            continue
    if not reports:
        print(f"error: the {driver} gave no report (exit {sup.procs[driver].returncode}): "
              f"{last_line(log_dir, driver)}",
              file=sys.stderr)
        return 1
    recording, problem = (None, None) if record is None else merge_parts(parts, recording_id, record, world, shelves)
    if problem is not None:
        reports[-1]["error"] = (reports[-1].get("error") or "") + f" (the recording could not be merged: {problem})"
        print(f"error: the recording could not be merged: {problem}", file=sys.stderr)
    seconds = round(time.monotonic() - start, 3)
    if len(reports) < episodes:
        reports[-1]["error"] = (reports[-1].get("error") or "") + (
            f" (only {len(reports)} of {episodes} episodes ran)")
        reports[-1]["success"] = False
    return RunResult(reports, recording, problem, seconds, [asdict(r) for r in sup.restarts])


def last_line(log_dir: Path, name: str) -> str:
    """What a process said last (its error, when it failed), and where the rest is."""
    try:
        lines = [ln.strip() for ln in (log_dir / f"{name}.log").read_text(encoding="utf-8", errors="replace")
                 .splitlines() if ln.strip()]
    except OSError:
        lines = []
    last = re.sub(r"^syrepoe-\w+: error: ", "", lines[-1]) if lines else "(nothing logged)"
    return f"{last} (log: {log_dir / f'{name}.log'})"


