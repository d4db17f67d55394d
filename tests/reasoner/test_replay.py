"""``syrepoe reasoner replay``: the example logs, bad lines, the command line."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from syrepoe.services.reasoner.replay import replay

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = ROOT / "examples"
SYREPOE = [sys.executable, "-m", "syrepoe.cli"]


def _run(*args: str, stdin: str | None = None) -> subprocess.CompletedProcess[str]:
    return subprocess.run([*SYREPOE, *args], cwd=ROOT, input=stdin, capture_output=True, text=True, check=False)


@pytest.mark.parametrize(("log", "inferred"), [("real_robot_empty.jsonl", 0), ("real_robot_full.jsonl", 4),
                                               ("real_robot_partly_full.jsonl", 1)])
def test_paper_scenarios_end_full_and_done(log: str, inferred: int) -> None:
    r = replay((EXAMPLES / log).read_text().splitlines())
    assert r.errors == [] and r.model is not None
    s = r.model.state()
    assert s.done
    assert [row.count for row in s.rows] == [3, 3]
    assert sum(o.detection == "inference" for o in s.objects) == inferred


def test_cli_json_has_the_documented_shape() -> None:
    p = _run("reasoner", "replay", "--json", str(EXAMPLES / "real_robot_partly_full.jsonl"))
    assert p.returncode == 0, p.stderr
    d = json.loads(p.stdout)
    assert set(d) == {"objects", "rows", "done", "suggestions"}
    assert set(d["objects"][0]) == {"id", "x", "y", "manipulable", "detection", "t", "sigma", "existence"}
    assert set(d["rows"][0]) == {"index", "x", "count", "capacity", "front_occupied", "front_blocked"}
    assert [r["index"] for r in d["rows"]] == [0, 1] and d["done"] is True


def test_replaying_twice_gives_the_same_json() -> None:
    a = _run("reasoner", "replay", "--json", str(EXAMPLES / "real_robot_full.jsonl"))
    b = _run("reasoner", "replay", "--json", str(EXAMPLES / "real_robot_full.jsonl"))
    assert a.stdout == b.stdout and a.returncode == b.returncode == 0


def test_bad_lines_are_reported_and_the_rest_still_processed(tmp_path: Path) -> None:
    lines = (EXAMPLES / "real_robot_partly_full.jsonl").read_text().splitlines()
    bad = [lines[0],
           '{"type":"observation","t":1.5,"poses":[[NaN,0.1]]}',          # 2: NaN
           'not json',                                                    # 3
           '{"type":"observation","t":1.6,"poses":[[0.1,0.9]]}',          # 4: outside the shelf
           '{"type":"action","t":1.7,"action":"jump","x":0.1,"y":0.1}',   # 5: unknown action
           '{"type":"observation","t":1.8,"poses":[[0.1,0.1]],"schema_version":7}',  # 6: version
           '{"type":"action","t":1.9,"action":"push","x":0.1,"y":0.1,"distance":0.07}',  # 7: no success
           *lines[1:]]
    f = tmp_path / "bad.jsonl"
    f.write_text("\n".join(bad) + "\n")
    p = _run("reasoner", "replay", "--json", str(f))
    assert p.returncode == 1
    errors = [e for e in p.stderr.splitlines() if e.startswith("error:")]
    assert [e.split(":")[2] for e in errors] == ["2", "3", "4", "5", "6", "7"]
    assert "finite" in errors[0] and "not JSON" in errors[1] and "outside the shelf" in errors[2]
    assert "'push', 'place' or 'push_sideways'" in errors[3] and "schema_version 7" in errors[4]
    assert "success" in errors[5]
    good = _run("reasoner", "replay", "--json", str(EXAMPLES / "real_robot_partly_full.jsonl"))
    assert json.loads(p.stdout) == json.loads(good.stdout)  # the bad lines changed nothing


def test_events_before_the_shelf_and_missing_file() -> None:
    p = _run("reasoner", "replay", "-", stdin='{"type":"observation","t":1,"poses":[]}\n')
    assert p.returncode == 2 and "must start with a shelf" in p.stderr
    p = _run("reasoner", "replay", "/nonexistent.jsonl")
    assert p.returncode == 2 and "cannot read /nonexistent.jsonl" in p.stderr


def test_shelf_by_knowledge_base_name_and_readable_table() -> None:
    log = '{"type":"shelf","name":"simulated_shelf"}\n{"type":"observation","t":1,"poses":[[0.075,0.03]]}\n'
    p = _run("reasoner", "replay", "-", stdin=log)
    assert p.returncode == 0, p.stderr
    assert "shelf simulated_shelf: 2 rows x 5, capacity 10" in p.stdout and "object_1" in p.stdout
    p = _run("reasoner", "replay", "-", stdin='{"type":"shelf","name":"nope"}\n')
    assert p.returncode == 2 and "no shelf 'nope'" in p.stderr and "real_shelf" in p.stderr


def test_snapshot_option_writes_turtle(tmp_path: Path) -> None:
    out = tmp_path / "wm.ttl"
    p = _run("reasoner", "replay", str(EXAMPLES / "real_robot_full.jsonl"), "--snapshot", str(out))
    assert p.returncode == 0 and "syr:Object" in out.read_text()


def test_demo_is_the_main_job() -> None:
    p = _run("demo", "--json")
    assert p.returncode == 0, p.stderr
    assert json.loads(p.stdout)["done"] is True
