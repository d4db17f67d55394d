"""The merged Rerun recording of an episode, read back."""

from __future__ import annotations

from pathlib import Path

from rerun.chunk import RrdReader

from shared.recording import BORDER_BLOCKED, FILL
from tests.stack.test_episode import episode


def _rgba(c: tuple[int, int, int]) -> int:
    return (c[0] << 24) | (c[1] << 16) | (c[2] << 8) | 0xFF


def test_episode_leaves_one_merged_recording(tmp_path: Path) -> None:
    out = tmp_path / "run.rrd"
    r = episode(tmp_path, "--initial", ".xx,x..", "--seed", "1", "--record", str(out))
    assert r["success"] and r["recording"] == str(out)
    reader = RrdReader(out)
    assert len(reader.recordings()) == 1, "every service records into the same recording id"
    assert len(reader.blueprints()) == 1
    timelines: dict[str, set[str]] = {}
    last: dict[str, object] = {}
    for ch in reader.stream().to_chunks():
        path = str(ch.entity_path)
        timelines.setdefault(path, set()).update(ch.timeline_names)
        last[path] = ch.to_record_batch()
    for path in ("/camera/image", "/camera/markers", "/world_model/objects/fill", "/world_model/objects/border",
                 "/world_model/shelf", "/haptics/effort", "/haptics/filtered", "/haptics/threshold", "/log"):
        assert path in timelines, f"nothing logged on {path}"
        assert "action" in timelines[path]
    assert "sample" in timelines["/haptics/filtered"]
    # the end: the shelf is full, every object blocked (red border); the hidden one was inferred (blue)
    border = last["/world_model/objects/border"]
    fill = last["/world_model/objects/fill"]
    assert border.column("Boxes2D:colors").to_pylist()[-1] == [_rgba(BORDER_BLOCKED)] * 6  # type: ignore[attr-defined]
    assert _rgba(FILL["inference"]) in fill.column("Boxes2D:colors").to_pylist()[-1]  # type: ignore[attr-defined]


def test_pybullet_episode_stocks_the_shelf_and_records_the_scene(tmp_path: Path) -> None:
    # the paper's partly full shelf in PyBullet: a Panda, rendered markers, real joint torques
    out = tmp_path / "pybullet.rrd"
    r = episode(tmp_path, "--world", "pybullet", "--initial", ".xx,x..", "--seed", "1", "--record", str(out))
    assert r["success"] and r["done_reported"], r["error"]
    assert r["world_model"] == r["ground_truth"] == {"rows": [{"count": 3}, {"count": 3}]}
    pushes = r["simulation"]["pushes"]
    assert pushes and all(p["should_block"] in (None, p["blocked"]) for p in pushes), pushes  # no false or missed block
    assert r["simulation"]["sim_time"] > 0
    paths = {str(ch.entity_path) for ch in RrdReader(out).stream().to_chunks()}
    assert {"/scene/panda", "/scene/objects", "/scene/shelf", "/scene/target", "/camera/image"} <= paths
