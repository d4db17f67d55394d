"""Bad input to the reasoner, each the case a new user ran into: refused with what is wrong and
where, and the world model unchanged (an event is applied whole or not at all)."""

from __future__ import annotations

import io
import json
import subprocess
import sys
from pathlib import Path

import pytest

from syrepoe.services.reasoner.replay import replay_stream
from syrepoe.services.reasoner.world_model import InputLimits, ReasonerError, WorldModel
from syrepoe.shared.messages import Observation, ShelfSpec
from tests.conftest import seen, slot

ROOT = Path(__file__).resolve().parents[2]
SHELF = '{"type": "shelf", "name": "real_shelf"}'
SEEN = '{"type": "observation", "t": 1.0, "poses": [[0.075, 0.035]]}'
LATER = '{"type": "observation", "t": 2.0, "poses": [[0.075, 0.035], [0.225, 0.035]]}'


def _stream(*lines: bytes | str) -> io.BytesIO:
    return io.BytesIO(b"".join((ln.encode() if isinstance(ln, str) else ln) + b"\n" for ln in lines))


def test_an_event_that_fails_inside_the_rules_changes_nothing(real_shelf: ShelfSpec) -> None:
    m = WorldModel(real_shelf)
    seen(m, 1.0, slot(real_shelf, 0, 0))
    before = m.stored_objects()
    # the first pose is new (it would be added), the second raises a type error in the rules
    with pytest.raises(ReasonerError):
        m._call("reasoner:apply_observation(P, T)", P=[list(slot(real_shelf, 1, 0)), [0.1, "oops"]], T=2.0)
    assert m.stored_objects() == before


def test_an_observation_with_too_many_poses_is_refused_at_once(real_shelf: ShelfSpec,
                                                              monkeypatch: pytest.MonkeyPatch) -> None:
    m = WorldModel(real_shelf)
    seen(m, 1.0, slot(real_shelf, 0, 0))
    before = m.stored_objects()
    many = tuple((0.01 + 0.28 * i / 10_000, 0.1) for i in range(10_000))

    def rules(goal: str, **_: object) -> dict[str, object]:
        raise AssertionError(f"the rules were called ({goal}): the size is checked before them")

    with monkeypatch.context() as patch:  # "at once": refused before any Prolog call
        patch.setattr(m, "_call", rules)
        with pytest.raises(ReasonerError, match="10000 poses, more than the 64"):
            m.observe(Observation(2.0, many))
    assert m.stored_objects() == before
    wide = WorldModel(real_shelf, limits=InputLimits(max_poses=2))  # configurable
    with pytest.raises(ReasonerError, match="more than the 2"):
        wide.observe(Observation(1.0, (slot(real_shelf, 0, 0),) * 3))


def test_an_absurd_time_is_refused_and_does_not_poison_the_rest() -> None:
    absurd = '{"type": "observation", "t": 1e308, "poses": [[0.075, 0.035]]}'
    r = replay_stream(_stream(SHELF, SEEN, absurd, LATER), source="log")
    assert r.errors == ["log:3: observation: t=1e+308 is outside 0..1e+09 s"]
    assert r.model is not None and len(r.model.objects()) == 2  # the line after it was applied


def test_binary_deeply_nested_and_overlong_lines_are_errors_of_their_own() -> None:
    r = replay_stream(_stream(SHELF, b"\xff\xfe\x00binary", "[" * 100_000, b"[" * 3_000_000, SEEN), source="log",
                      limits=InputLimits(max_line=1_000_000))
    assert r.errors == ["log:2: not UTF-8 text (byte 1 of the line)", "log:3: JSON nested too deeply",
                        "log:4: longer than 1000000 bytes (the limit of a line, --max-line)"]
    assert r.model is not None and len(r.model.objects()) == 1  # line 5 (after the long one) was applied


def test_the_command_line_streams_a_log_and_names_bad_lines(tmp_path: Path) -> None:
    log = tmp_path / "events.jsonl"
    with log.open("wb") as f:
        f.write((SHELF + "\n").encode())
        for i in range(20_000):  # ~1.3 MB of observations, read a line at a time
            f.write(json.dumps({"type": "observation", "t": 1.0 + i, "poses": [[0.075, 0.035]]}).encode() + b"\n")
        f.write(b"\xff\xfe\n")
    p = subprocess.run([sys.executable, "-m", "syrepoe.cli", "reasoner", "replay", "--json", str(log)], cwd=ROOT,
                       capture_output=True, text=True, timeout=300, check=False)
    assert p.returncode == 1 and "Traceback" not in p.stderr
    assert p.stderr.strip() == f"error: {log}:20002: not UTF-8 text (byte 1 of the line)"
    assert len(json.loads(p.stdout)["objects"]) == 1
