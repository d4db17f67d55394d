"""Real processes for integration tests: a router and services on a free loopback port."""

from __future__ import annotations

import os
import subprocess
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

from syrepoe.processes import free_port
from syrepoe.supervisor import BIN, stop_processes

ROOT = Path(__file__).resolve().parents[1]
__all__ = ["ROOT", "Stack", "free_port", "router"]


@dataclass
class Stack:
    endpoint: str
    processes: dict[str, subprocess.Popen[str]] = field(default_factory=dict)

    def start(self, name: str, module: str, *args: str) -> subprocess.Popen[str]:
        """Runs ``python -m module args`` with this interpreter."""
        return self._popen(name, [sys.executable, "-m", module, *args])

    def start_command(self, name: str, argv: list[str]) -> subprocess.Popen[str]:
        """Runs a command of syrepoe.processes.commands (an installed console script, or python -m)."""
        return self._popen(name, [sys.executable if argv[0] == "python" else str(BIN / argv[0]), *argv[1:]])

    def _popen(self, name: str, argv: list[str]) -> subprocess.Popen[str]:
        p = subprocess.Popen(argv, cwd=ROOT, text=True, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                             env={**os.environ, "PYTHONUNBUFFERED": "1"})
        self.processes[name] = p
        return p

    def output(self, name: str) -> str:
        """Stops the process and returns what it printed."""
        p = self.processes[name]
        if p.poll() is None:
            p.terminate()
        out, _ = p.communicate(timeout=10)
        return out


@contextmanager
def router() -> Iterator[Stack]:
    """A router process on a free port; every process started through the stack is stopped at the end."""
    stack = Stack(f"tcp/127.0.0.1:{free_port()}")
    stack.start_command("router", ["syrepoe-router", "--listen", stack.endpoint])
    try:
        yield stack
    finally:
        stop_processes(stack.processes)
