"""The SWI-Prolog check: one clear message when janus is missing or SWI-Prolog too old."""

from __future__ import annotations

import importlib
import subprocess
import sys
import types
from pathlib import Path

import pytest

from syrepoe.shared import prolog

ROOT = Path(__file__).resolve().parents[2]


def test_real_janus_is_new_enough() -> None:
    j = prolog.janus()
    assert j.query_once("current_prolog_flag(version, V)")["V"] >= 90112


def test_missing_janus_says_how_to_fix(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(prolog, "_janus", None)

    def fail(name: str) -> types.ModuleType:
        raise ImportError("libswipl.so.9: cannot open shared object file")

    monkeypatch.setattr(importlib, "import_module", fail)
    with pytest.raises(prolog.PrologUnavailable, match=r"janus_swi does not load .*scripts/setup.sh"):
        prolog.janus()


def test_old_swipl_says_how_to_fix(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(prolog, "_janus", None)
    old = types.SimpleNamespace(query_once=lambda q: {"truth": True, "V": 90004})
    monkeypatch.setattr(importlib, "import_module", lambda name: old)
    with pytest.raises(prolog.PrologUnavailable, match=r"SWI-Prolog 9.0.4 is too old: syrepoe needs >= 9.1.12"):
        prolog.janus()


def test_cli_prints_one_line_not_a_traceback(tmp_path: Path) -> None:
    # A janus_swi that does not load, first on the path: the command says what to do.
    fake = tmp_path / "janus_swi"
    fake.mkdir()
    (fake / "__init__.py").write_text("raise ImportError('libswipl.so.9: cannot open shared object file')\n")
    p = subprocess.run([sys.executable, "-m", "syrepoe.cli", "demo"], cwd=ROOT, capture_output=True, text=True,
                       env={"PYTHONPATH": f"{tmp_path}:{ROOT}", "PATH": "/usr/bin:/bin"}, check=False)
    assert p.returncode == 3
    assert "Traceback" not in p.stderr
    assert "error: SWI-Prolog >= 9.1.12 with janus is required" in p.stderr and "scripts/setup.sh" in p.stderr
