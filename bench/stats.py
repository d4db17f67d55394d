"""What the benchmark scripts share."""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
import threading
from collections.abc import Callable
from pathlib import Path

from tqdm import tqdm

ROOT = Path(__file__).resolve().parents[1]


def percentile(xs: list[float], q: float) -> float:
    """The ``q`` quantile (0..1) of ``xs`` by the nearest rank; NaN for no values."""
    s = sorted(xs)
    return s[min(len(s) - 1, round(q * (len(s) - 1)))] if s else float("nan")


def run_episodes(rows: int, depth: int, seeds: range, logs: Path, *extra: str,
                 timeout_per_episode: float) -> tuple[list[dict[str, object]], str]:
    """``syrepoe episode --random --episodes N`` for ``seeds`` on one stack (``extra``: more
    options); the reports, also kept in ``logs/reports.jsonl``, and what it wrote on stderr."""
    cmd = [str(ROOT / ".venv/bin/syrepoe"), "episode", "--rows", str(rows), "--depth", str(depth), "--random",
           "--seed", str(seeds.start), "--episodes", str(len(seeds)), "--json", "--no-record", "--log-dir",
           str(logs), "--max-actions", str(8 * rows * depth + 10), *extra]
    logs.mkdir(parents=True, exist_ok=True)
    lines: list[str] = []
    with tempfile.TemporaryFile("w+", encoding="utf-8") as err, \
            tqdm(total=len(seeds), unit="episode", desc=f"{rows}x{depth}", file=sys.stderr, disable=None) as bar:
        p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=err, text=True)
        timer = threading.Timer(timeout_per_episode * len(seeds), p.kill)  # the run's bound
        timer.start()
        try:
            assert p.stdout is not None
            for line in p.stdout:  # one report per episode, as it ends
                lines.append(line)
                bar.update(1)
            p.wait()
        finally:
            timer.cancel()
        err.seek(0)
        stderr = err.read()
    out = "".join(lines)
    (logs / "reports.jsonl").write_text(out, encoding="utf-8")  # every episode's report, to look into
    return [json.loads(line) for line in out.splitlines() if line.strip()], stderr


def run_main(main: Callable[[], int | None]) -> int:
    """A benchmark's ``main()``; Ctrl-C ends it with one line and status 130, not a traceback (the
    stacks it started stop with it: each launcher stops its processes on the signal)."""
    try:
        return main() or 0
    except KeyboardInterrupt:
        print("\ninterrupted (Ctrl-C): the figures so far are above", file=sys.stderr)
        return 130
