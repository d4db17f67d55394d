"""The stack on one host: the router and the five services as processes.

:func:`commands` is the one place that says how each process is started: ``syrepoe
episode`` (:func:`run_episode`) and ``syrepoe up`` (:func:`run_up`) spawn, supervise
and stop them here, and compose.yaml is generated from them (:mod:`syrepoe.compose`).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import re
import signal
import socket
import subprocess
import sys
import threading
import time
import uuid
from collections.abc import Callable, Iterable
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from shared import argtypes, jsonout
from shared.helptext import HelpFormatter
from shared.messages import ShelfSpec

BIN = Path(sys.executable).parent
ORDER = ("router", "haptics", "perception", "reasoner", "arm", "planner")


RECORDED = ("haptics", "perception", "reasoner", "planner", "arm")
JOURNALED = ("reasoner", "arm", "planner")  # the processes with a state to keep across a restart


def commands(router: str, robot: str, shelf: str, rows: int | None, depth: int | None, initial: str | None, seed: int,
             listen: str | None = None, vision_only: bool = False,
             recording: tuple[str, Path | None] | None = None, peer_listen: str | None = None,
             world: str = "kinematic", connect: str | None = None,
             journal_dir: Path | None = None, tls: Path | None = None) -> dict[str, list[str]]:
    """The command line of every process of the stack, by name; ``recording``: (id, folder of the parts,
    or None for no parts); ``connect``: a live viewer's gRPC URL the services also stream to;
    ``peer_listen``: the services run as Zenoh peers listening there (one host: ``tcp/127.0.0.1:0``);
    ``journal_dir``: where the reasoner, the arm and the planner keep their journals (a restarted
    one goes on from it; see :class:`Supervisor`); ``tls``: the certificates of a secure
    deployment (mutual TLS, the router's access control; ``router`` is then a tls/ endpoint and
    the services are its clients). ``rows``/``depth`` None: the services start without a shelf (a
    store run: the planner's work orders name the shelves)."""
    if tls is not None and peer_listen is not None:
        raise ValueError("a secure stack has every message go through the router: no peers")
    common = ["--router", router, "--robot", robot, "--shelf", shelf] + ([] if tls is None else ["--tls", str(tls)])
    if peer_listen is not None:
        common += ["--peer-listen", peer_listen]
    typed = [*common] + ([] if rows is None or depth is None else ["--rows", str(rows), "--depth", str(depth)])
    arm = [*typed, "--seed", str(seed)] + (["--initial", initial] if initial is not None else [])
    if world != "kinematic":
        arm += ["--world", world]
    cmds = {
        "router": ["syrepoe-router", "--listen", listen or router, "--robot", robot, "--shelf", shelf]
        + ([] if tls is None else ["--tls", str(tls)]),
        "haptics": ["syrepoe-haptics", *common],
        "perception": ["syrepoe-perception", *typed],
        "reasoner": ["syrepoe-reasoner", *typed] + (["--vision-only"] if vision_only else []),
        "arm": ["syrepoe-arm", *arm],
        "planner": ["syrepoe-planner", *typed],
    }
    if recording is not None:
        for name in RECORDED:
            cmds[name] += ["--recording-id", recording[0]]
            if recording[1] is not None:
                cmds[name] += ["--record-dir", str(recording[1])]
            if connect is not None:
                cmds[name] += ["--connect", connect]
    if journal_dir is not None:
        for name in JOURNALED:
            cmds[name] += ["--journal", str(journal_dir / f"{name}.journal")]
    return cmds


def stop_processes(procs: Iterable[subprocess.Popen[str]], grace: float = 10.0) -> None:
    """Asks every process that still runs to stop (SIGTERM), then kills those that outlast ``grace``."""
    procs = list(procs)
    for p in procs:
        if p.poll() is None:
            p.terminate()
    for p in procs:
        try:
            p.wait(timeout=grace)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()


@dataclass(frozen=True)
class Restart:
    """A crashed process started again: which, its exit status, when (s since the run began)."""

    process: str
    exit: int
    at: float


class Supervisor:
    """The processes of a run (:func:`commands`), each restarted when it crashes.

    A process that exits while the run goes on is started again after a back-off (0.1 s,
    doubling to 2 s); one that crashes more than ``max_restarts`` times within ``window``
    s, or exits with 2 (a usage error: it would fail the same way again), is given up on:
    :attr:`gave_up` names it and ``on_give_up`` is called (the run then ends). The reasoner,
    the arm and the planner keep journals (``--journal`` in the log folder), so a restarted
    one goes on where it was. ``watched``: the processes whose exits a thread watches here;
    the caller watches the others (the planner of ``syrepoe episode``), reads their standard
    output (a pipe) and calls :meth:`restart` itself. The watched ones' output goes to their
    log, but the planner's to ``on_output(name, line)`` if given (``syrepoe up`` prints its reports).
    """

    def __init__(self, cmds: dict[str, list[str]], log_dir: Path, watched: Iterable[str],
                 on_give_up: Callable[[], None], max_restarts: int = 5, window: float = 60.0,
                 on_restart: Callable[[Restart], None] | None = None,
                 on_output: Callable[[str, str], None] | None = None) -> None:
        self.cmds, self.log_dir, self.watched = cmds, log_dir, set(watched)
        self.on_give_up, self.on_restart, self.on_output = on_give_up, on_restart, on_output
        self.max_restarts, self.window = max_restarts, window
        self.procs: dict[str, subprocess.Popen[str]] = {}
        self.restarts: list[Restart] = []
        self.gave_up: tuple[str, int, str] | None = None  # process, exit status, why
        self.ended = threading.Event()
        self._began = time.monotonic()
        self._crashes: dict[str, list[float]] = {}
        self._lock = threading.Lock()

    def start(self) -> None:
        """Starts every process, in :data:`ORDER` (the journals of an earlier run go). The log
        folder's ``pids.json`` says which process is which (rewritten on every restart)."""
        for name in ORDER:
            (self.log_dir / f"{name}.journal").unlink(missing_ok=True)
        for name in ORDER:
            self._start(name, first=True)

    def _start(self, name: str, first: bool) -> None:
        with self._lock:
            if self.ended.is_set():
                return
            self.procs[name] = _spawn(self.cmds[name], self.log_dir, name, append=not first,
                                      capture=name not in self.watched or (name == "planner" and
                                                                            self.on_output is not None))
            # which process is which, now (a restart changes it): for people and fault tests alike
            pids = self.log_dir / "pids.json"
            pids.with_suffix(".tmp").write_text(json.dumps({n: p.pid for n, p in self.procs.items()}))
            pids.with_suffix(".tmp").replace(pids)
        if name in self.watched:
            threading.Thread(target=self._watch, args=(name, self.procs[name]), daemon=True).start()

    def _watch(self, name: str, p: subprocess.Popen[str]) -> None:
        if p.stdout is not None and self.on_output is not None:
            for line in p.stdout:
                self.on_output(name, line)
        code = p.wait()
        if not self.ended.is_set():
            self.restart(name, code)

    def restart(self, name: str, code: int) -> bool:
        """``name`` exited with ``code`` while the run goes on: starts it again after the back-off
        (True), or gives up (False; see the class docstring)."""
        now = time.monotonic()
        crashes = [t for t in self._crashes.get(name, []) if now - t < self.window] + [now]
        self._crashes[name] = crashes
        why = ("a usage error: not restarted, it would fail again" if code == 2 else
               f"it crashed {len(crashes)} times within {self.window:g} s" if len(crashes) > self.max_restarts else "")
        if why:
            with self._lock:
                if self.gave_up is None:
                    self.gave_up = (name, code, why)
            self.on_give_up()
            return False
        if self.ended.wait(min(2.0, 0.1 * 2 ** (len(crashes) - 1))):
            return False
        restart = Restart(name, code, round(now - self._began, 3))
        self.restarts.append(restart)
        self._start(name, first=False)
        if self.on_restart is not None:
            self.on_restart(restart)
        return True

    def stop(self) -> None:
        """Stops every process (no restart from now on)."""
        with self._lock:
            self.ended.set()
        stop_processes(self.procs.values())


def check_port_free(number: int) -> None:
    """ValueError (saying so) if something listens on 127.0.0.1:``number`` already (say, another
    ``syrepoe up``): the router could not, and the run would fail later with a vaguer reason."""
    with socket.socket() as s:
        try:
            s.bind(("127.0.0.1", number))
        except OSError as e:
            raise ValueError(f"port {number} on 127.0.0.1 is in use ({e.strerror}): stop what holds it or pick "
                             "another with --port") from None


def make_log_dir(path: Path) -> Path:
    """``path`` as a folder for the processes' logs (made if missing); ValueError saying why not."""
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise ValueError(f"--log-dir {path}: cannot be a folder of logs ({e.strerror})") from None
    return path


def check_record_path(path: Path) -> None:
    """ValueError unless ``path`` can be the merged recording: a file in a folder that exists (it is
    not made: a typo should not grow a folder tree)."""
    if path.is_dir():
        raise ValueError(f"--record {path}: is a folder; give the recording's file, e.g. {path / 'episode.rrd'}")
    if not path.parent.is_dir():
        raise ValueError(f"--record {path}: the folder {path.parent} does not exist")


def free_port() -> int:
    """A TCP port on 127.0.0.1 that is free now."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _spawn(argv: list[str], log_dir: Path, name: str, append: bool = False,
           capture: bool = False) -> subprocess.Popen[str]:
    from shared.bus import PARENT_ENV  # shared.bus loads Zenoh: not at `syrepoe plan`'s start

    exe = BIN / argv[0]
    log = open(log_dir / f"{name}.log", "a" if append else "w", encoding="utf-8")  # a restart's log follows
    # the child stops when this process dies, even by SIGKILL (see shared.bus.stop_on_signals):
    # spawned from the main thread, whose end is what Linux's parent-death signal watches
    # its own session: a Ctrl-C at the terminal reaches the launcher only, which stops the rest in order
    return subprocess.Popen([str(exe), *argv[1:]], stdout=subprocess.PIPE if capture else log,
                            stderr=log, text=True, start_new_session=True,
                            env={**os.environ, "PYTHONUNBUFFERED": "1", PARENT_ENV: str(os.getpid())})


def _reports_with_progress(sup: Supervisor, episodes: int, timeout: float,
                           stop: threading.Event | None = None) -> str | None:
    """What the planner prints (a JSON line per episode), across its restarts, with a progress bar
    on a terminal's standard error for more than one episode; None if it did not end within
    ``timeout`` s. It ends early when the supervisor gives up on a process (see :func:`_run_episodes`)."""
    from tqdm import tqdm

    expired = threading.Event()

    def expire() -> None:
        expired.set()
        sup.procs["planner"].kill()

    timer = threading.Timer(timeout, expire)
    timer.start()
    lines: list[str] = []
    ok = reports = 0
    try:
        with tqdm(total=episodes, unit="episode", file=sys.stderr, disable=None if episodes > 1 else True,
                  dynamic_ncols=True) as bar:
            while True:
                planner = sup.procs["planner"]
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
                if not sup.restart("planner", code):  # it crashed: it goes on from its journal
                    break
    finally:
        timer.cancel()
    return None if expired.is_set() else "".join(lines)


def run_episode(args: argparse.Namespace) -> int:
    """``syrepoe episode``: one complete episode through the real services."""
    from services.arm.worlds.geometry import from_spec
    from shared.shelves import grid_shelf

    try:
        if args.episodes < 1:
            raise ValueError(f"--episodes must be at least 1, got {args.episodes}")
        shelf = grid_shelf(args.rows, args.depth)
        if not args.random:
            from_spec(shelf, args.initial)  # the arm checks the rest (its robot's reach) when it starts
        if args.port is not None:
            check_port_free(args.port)
        if args.record is not None:
            check_record_path(Path(args.record))
        log_dir = make_log_dir(Path(args.log_dir))
    except ValueError as e:  # KnowledgeBaseError is one
        print(f"error: {e}", file=sys.stderr)
        return 2
    viewer = None
    connect = args.connect
    if args.spawn:
        try:
            viewer, page, connect = spawn_viewer()
        except RuntimeError as e:
            print(f"error: {e}", file=sys.stderr)
            return 1
        print(f"live viewer: {page}  (open it in a browser on this machine)", file=sys.stderr, flush=True)
    try:
        return _run_episodes(args, shelf, log_dir, connect)
    finally:
        if viewer is not None:
            if sys.stdin.isatty():  # someone is watching: leave the viewer up until they are done
                print("the live viewer keeps running: Ctrl-C to stop it", file=sys.stderr, flush=True)
                with contextlib.suppress(KeyboardInterrupt, SystemExit):
                    signal.pause()
            stop_viewer(viewer)


def prepare_tls(folder: Path, robot: str = "robot1") -> Path:
    """``folder`` with the certificates of a secure stack on this host (made if missing: a local
    CA, the router's and one per role; see :mod:`shared.security`); ValueError saying why not."""
    from shared.security import create_certificates

    try:
        create_certificates(folder, [robot])
    except (RuntimeError, OSError) as e:
        raise ValueError(f"--tls-dir {folder}: cannot make the certificates ({e})") from None
    return folder


def _run_episodes(args: argparse.Namespace, shelf: ShelfSpec, log_dir: Path, connect: str | None) -> int:
    """The episodes of ``syrepoe episode`` on one stack (see :func:`run_episode`)."""
    try:
        tls = prepare_tls(Path(args.tls_dir)) if args.secure else None
    except ValueError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    router = f"{'tls' if tls else 'tcp'}/127.0.0.1:{args.port or free_port()}"
    record = None if args.no_record else Path(args.record or log_dir / "episode.rrd")
    parts = fresh_parts(log_dir)
    recording_id = f"syrepoe-{uuid.uuid4()}"
    if connect is not None:
        from shared.recording import send_blueprint

        send_blueprint(connect, recording_id, scene=args.world == "pybullet")
    watched = record is not None or connect is not None
    cmds = commands(router, "robot1", "shelf1", shelf.rows, shelf.row_capacity, None if args.random else args.initial,
                    args.seed, vision_only=args.vision_only,
                    recording=(recording_id, None if record is None else parts) if watched else None,
                    peer_listen=None if args.via_router or tls else "tcp/127.0.0.1:0", world=args.world,
                    connect=connect, journal_dir=log_dir, tls=tls)
    cmds["planner"] += ["--max-actions", str(args.max_actions)]
    if args.episodes != 1:
        cmds["planner"] += ["--episodes", str(args.episodes), "--seed", str(args.seed)]
        if not args.random:
            cmds["planner"] += ["--initial", args.initial]
    ran = drive(cmds, log_dir, args.episodes, args.timeout * args.episodes, record, parts, recording_id, args.world)
    if isinstance(ran, int):
        return ran
    reports, recording, problem, seconds, restarts = ran
    for i, report in enumerate(reports):
        report["recording"] = recording
        report["seed"] = args.seed + i
        report["seconds"] = seconds  # the whole run, processes' start-up included
        report["restarts"] = restarts  # the run's, on every report of it
        if args.json:
            print(jsonout.dumps(report))
        else:
            print(f"{'success' if report['success'] else 'FAILED'}: {len(report['actions'])} actions, "
                  f"{report['objects_known']}/{report['objects_present']} objects known, rows "
                  f"{[r['count'] for r in report['world_model'].get('rows', [])]} (truth "
                  f"{[r['count'] for r in report['ground_truth'].get('rows', [])]})"
                  + (f"; error: {report['error']}" if report["error"] else ""))
    if recording and not args.json:
        print(f"recording: {recording}  (open it with: .venv/bin/rerun {recording}; on a machine without a "
              f"screen, serve it to a browser: BROWSER=true .venv/bin/rerun --web-viewer --bind 127.0.0.1 "
              f"--port 9876 --web-viewer-port 9090 {recording})")
    return 0 if all(r["success"] for r in reports) and problem is None else 1


def fresh_parts(log_dir: Path) -> Path:
    """``<log-dir>/rrd-parts``, without an earlier run's parts (a restarted service's part goes
    beside its first: see ``shared.recording.part_path``)."""
    parts = log_dir / "rrd-parts"
    if parts.is_dir():
        for old in parts.glob("*.rrd"):
            old.unlink()
    return parts


def drive(cmds: dict[str, list[str]], log_dir: Path, episodes: int, timeout: float, record: Path | None,
          parts: Path, recording_id: str, world: str, shelves: list[str] | None = None
          ) -> tuple[list[dict[str, Any]], str | None, str | None, float, list[dict[str, Any]]] | int:
    """Runs the stack of ``cmds`` until the planner has reported ``episodes`` episodes (or ``timeout``
    s pass), restarting what crashes; stops every process, also on Ctrl-C or SIGTERM; merges the
    recording into ``record``. Returns (the reports, the recording, what went wrong merging it,
    the run's seconds, the restarts), or the exit status after saying on standard error why the
    run failed (the planner gave no report, a process was given up on, time ran out, a signal)."""
    start = time.monotonic()
    signalled = threading.Event()  # Ctrl-C or SIGTERM: the run ends, every process stopped below
    caught: list[int] = []

    def on_signal(signum: int) -> None:
        caught.append(signum)
        with contextlib.suppress(KeyError):
            sup.procs["planner"].kill()  # the wait for its reports ends

    from shared.bus import set_on_signals

    set_on_signals(signalled, on_signal=on_signal)

    def give_up() -> None:  # the run cannot go on without it: end it now, with the reason
        with contextlib.suppress(KeyError):
            sup.procs["planner"].kill()

    sup = Supervisor(cmds, log_dir, watched=ORDER[:-1], on_give_up=give_up,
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
                  + ("" if code == 2 else f" ({why})") + f": {_last_line(log_dir, name)}",
                  file=sys.stderr)
            return 2 if code == 2 else 1
        elif out is None:
            print(f"error: the episodes did not end within {timeout:g} s (logs in {log_dir})",
                  file=sys.stderr)
            return 1
    finally:
        sup.stop()
    if interrupted is not None:
        recording, problem = (None, None) if record is None else _merge(parts, recording_id, record, world, shelves)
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
        print(f"error: the planner gave no report (exit {sup.procs['planner'].returncode}): "
              f"{_last_line(log_dir, 'planner')}",
              file=sys.stderr)
        return 1
    recording, problem = (None, None) if record is None else _merge(parts, recording_id, record, world, shelves)
    if problem is not None:
        reports[-1]["error"] = (reports[-1].get("error") or "") + f" (the recording could not be merged: {problem})"
        print(f"error: the recording could not be merged: {problem}", file=sys.stderr)
    seconds = round(time.monotonic() - start, 3)
    if len(reports) < episodes:
        reports[-1]["error"] = (reports[-1].get("error") or "") + (
            f" (only {len(reports)} of {episodes} episodes ran)")
        reports[-1]["success"] = False
    return reports, recording, problem, seconds, [asdict(r) for r in sup.restarts]


def _merge(parts: Path, recording_id: str, record: Path, world: str,
           shelves: list[str] | None = None) -> tuple[str | None, str | None]:
    """The services' recordings merged into ``record`` (``shelves``: a store run's): (its path, None),
    or (None, what went wrong)."""
    from shared.recording import merge

    try:
        return str(merge(sorted(parts.glob("*.rrd")), recording_id, record, scene=world == "pybullet",
                         shelves=shelves)), None
    except (OSError, subprocess.SubprocessError) as e:
        return None, str(e)


def _last_line(log_dir: Path, name: str) -> str:
    """What a process said last (its error, when it failed), and where the rest is."""
    try:
        lines = [ln.strip() for ln in (log_dir / f"{name}.log").read_text(encoding="utf-8", errors="replace")
                 .splitlines() if ln.strip()]
    except OSError:
        lines = []
    last = re.sub(r"^syrepoe-\w+: error: ", "", lines[-1]) if lines else "(nothing logged)"
    return f"{last} (log: {log_dir / f'{name}.log'})"


def spawn_viewer(rrd: Path | None = None) -> tuple[subprocess.Popen[str], str, str]:
    """Rerun's web viewer on 127.0.0.1 (a machine without a screen shows it in a browser), serving
    the recording ``rrd`` if given: the process, the page to open, and the gRPC URL to stream to."""
    grpc, web = free_port(), free_port()
    env = {**os.environ, "BROWSER": "true", "RERUN_TELEMETRY_ENABLED": "false"}
    proc = subprocess.Popen([str(BIN / "rerun"), "--web-viewer", "--bind", "127.0.0.1", "--port", str(grpc),
                             "--web-viewer-port", str(web), *([str(rrd)] if rrd is not None else [])], env=env,
                            text=True, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, start_new_session=True)
    assert proc.stdout is not None
    for line in proc.stdout:  # it prints the page once it serves
        m = re.search(r"connect at (http://127\.0\.0\.1:\d+\S*)", re.sub(r"\x1b\[[0-9;]*m", "", line))
        if m:
            # the page asks for the gRPC server as localhost: give it the address it listens on
            return proc, m.group(1).replace("localhost", "127.0.0.1"), f"rerun+http://127.0.0.1:{grpc}/proxy"
    stop_viewer(proc)
    raise RuntimeError(f"the Rerun web viewer ended before it served (exit {proc.returncode})")


def stop_viewer(proc: subprocess.Popen[str]) -> None:
    """Stops the viewer (the rerun command wraps a binary: its whole process group)."""
    if proc.poll() is None:
        os.killpg(proc.pid, signal.SIGINT)
        try:
            proc.wait(10)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()


def run_up(args: argparse.Namespace) -> int:
    """``syrepoe up``: the stack as local processes until Ctrl-C. It prints JSON lines: ``up`` once
    every process is alive, ``report`` with the planner's report of the episode, ``restarted``
    when a crashed process was started again (one that keeps crashing stops the stack: see
    :class:`Supervisor`), and ``up: false`` when it stopped."""
    from shared.bus import open_client, set_on_signals, wait_alive
    from shared.keys import Keys
    from shared.security import Credentials, identity
    from shared.shelves import grid_shelf

    try:
        shelf = grid_shelf(args.rows, args.depth)
        check_port_free(args.port)
        log_dir = make_log_dir(Path(args.log_dir))
        tls = None if args.insecure else prepare_tls(Path(args.tls_dir))
    except ValueError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    router = f"{'tls' if tls else 'tcp'}/127.0.0.1:{args.port}"
    cmds = commands(router, "robot1", "shelf1", shelf.rows, shelf.row_capacity, None if args.random else args.initial,
                    args.seed, world=args.world, journal_dir=log_dir, tls=tls)
    credentials = None if tls is None else Credentials(identity("robot1", "observer"), tls)
    cmds["planner"].append("--stay")
    stop = threading.Event()
    set_on_signals(stop)
    starting = threading.Event()  # set when the wait for the stack to come up should end

    def give_up() -> None:
        stop.set()
        starting.set()

    def restarted(r: Restart) -> None:
        print(json.dumps({"restarted": r.process, "exit": r.exit, "at": r.at, "pid": sup.procs[r.process].pid}),
              flush=True)

    said_up = False  # the "up" line comes first: a report that comes before it waits
    waiting: list[str] = []
    lock = threading.Lock()

    def reported(_name: str, line: str) -> None:  # the planner's report of the episode: said on stdout too
        with contextlib.suppress(json.JSONDecodeError):
            text = json.dumps({"report": json.loads(line)})
            with lock:
                if said_up:
                    print(text, flush=True)
                else:
                    waiting.append(text)

    sup = Supervisor(cmds, log_dir, watched=ORDER, on_give_up=give_up, on_restart=restarted, on_output=reported)
    failed_to_start: str | None = None
    try:
        sup.start()
        session = open_client(router, give_up=starting, credentials=credentials)
        try:
            wait_alive(session, Keys(), ORDER, timeout=60, give_up=starting)
        finally:
            session.close()
        with lock:
            print(json.dumps({"up": True, "router": router, "logs": str(log_dir),
                              "pids": {n: p.pid for n, p in sup.procs.items()}}), flush=True)
            said_up = True
            for text in waiting:
                print(text, flush=True)
        stop.wait()
    except (TimeoutError, ConnectionError) as e:
        if sup.gave_up is None:  # else a process failed while the others came up: that is the reason
            failed_to_start = str(e)
    finally:
        sup.stop()
    if sup.gave_up is not None:
        name, code, why = sup.gave_up
        print(f"error: {name} exited with {code}" + ("" if code == 2 else f" ({why})")
              + f": {_last_line(log_dir, name)}; the stack was stopped",
              file=sys.stderr)
        return 2 if code == 2 else 1
    if failed_to_start is not None:
        print(f"error: the stack did not come up: {failed_to_start} (logs in {log_dir})", file=sys.stderr)
        return 1
    print(json.dumps({"up": False, "stopped": True}), flush=True)
    return 0


def add_parser(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    """Adds ``episode`` and ``up``."""
    u = sub.add_parser("up", help="start the router and every service locally, restart any that crashes, until "
                                  "Ctrl-C",
                       formatter_class=HelpFormatter)
    u.add_argument("--rows", type=int, default=2, help="rows of the shelf")
    u.add_argument("--depth", type=int, default=3, help="objects per row")
    ug = u.add_mutually_exclusive_group()
    ug.add_argument("--initial", default=".xx,x..", help="SPEC of the kinematic world (default: the paper's "
                    "partly full shelf)")
    ug.add_argument("--random", action="store_true", help="the thesis generator")
    u.add_argument("--seed", type=argtypes.seed, default=0, help="the seed of the arm's world")
    u.add_argument("--world", choices=["kinematic", "pybullet"], default="kinematic", help="the arm's world")
    u.add_argument("--port", type=argtypes.port, default=7447, help="the router's port on 127.0.0.1")
    u.add_argument("--log-dir", default="out/up", help="where the processes' logs go")
    u.add_argument("--insecure", action="store_true",
                   help="no authentication and no access control (default: mutual TLS with a certificate per "
                        "process, and the router allows each only its own keys)")
    u.add_argument("--tls-dir", default="out/tls", help="the certificates (made if missing: a local CA and one per "
                                                        "process; `syrepoe certs` makes them too)")
    u.set_defaults(func=run_up)
    p = sub.add_parser("episode", help="run one complete episode through the real services, then exit",
                       formatter_class=HelpFormatter)
    p.add_argument("--world", choices=["kinematic", "pybullet"], default="kinematic",
                   help="the arm's world: the kinematic one (fast) or PyBullet with a Franka Panda")
    p.add_argument("--rows", type=int, default=2, help="rows of the shelf (default 2)")
    p.add_argument("--depth", type=int, default=3,
                   help="objects per row (default 3; 2 x 3 is the paper's real shelf, 2 x 5 its simulated one)")
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument("--initial", help="SPEC: rows left to right, comma-separated, slots front to back, x or .")
    g.add_argument("--random", action="store_true", help="the thesis generator (Sec. 4.3.3)")
    p.add_argument("--seed", type=argtypes.seed, default=0, help="the seed of the (first) episode's world")
    p.add_argument("--json", action="store_true", help="print each episode's report as a JSON line")
    p.add_argument("--episodes", type=int, default=1,
                   help="run N episodes on one stack (seeds --seed, --seed + 1, ...; the arm and the reasoner "
                        "are reset between them); prints one report (JSON line) per episode")
    p.add_argument("--port", type=argtypes.port, help="router port on 127.0.0.1 (default: a free one)")
    p.add_argument("--timeout", type=argtypes.seconds, default=300.0, help="seconds per episode (default 300)")
    p.add_argument("--log-dir", default="out/episode", help="where the services' logs go")
    p.add_argument("--max-actions", type=int, default=200, help="the episode fails after this many (default 200)")
    p.add_argument("--record", help="the merged Rerun recording (default <log-dir>/episode.rrd)")
    p.add_argument("--no-record", action="store_true", help="record nothing (faster; the benchmark uses it)")
    live = p.add_mutually_exclusive_group()
    live.add_argument("--connect", metavar="URL",
                      help="also stream the recording live to a Rerun viewer's gRPC server at URL "
                           "(e.g. rerun+http://127.0.0.1:9876/proxy)")
    live.add_argument("--spawn", action="store_true",
                      help="start Rerun's web viewer on 127.0.0.1 and stream to it live (open the printed page in "
                           "a browser); on a terminal it stays up after the run until Ctrl-C")
    p.add_argument("--secure", action="store_true",
                   help="mutual TLS with a certificate per process and the router's access control (every message "
                        "through the router; see BENCHMARKS.md for what it costs)")
    p.add_argument("--tls-dir", default="out/tls", help="with --secure: the certificates (made if missing)")
    p.add_argument("--vision-only", action="store_true",
                   help="baseline: the reasoner ignores the haptic result of pushes (no inference of hidden objects)")
    p.add_argument("--via-router", action="store_true",
                   help="services as Zenoh clients, every message through the router (default: peers on "
                        "127.0.0.1 that the router introduces to each other, one hop per message)")
    p.set_defaults(func=run_episode)
