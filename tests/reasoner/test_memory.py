"""World models that persist: saved per shelf in an Oxigraph database on disk, loaded back
exactly (also by another process: a reasoner restart loses nothing saved), and queried with
the shipped SPARQL queries. One SWI-Prolog per process holds one world model: each model is
read or saved before the next is made."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from syrepoe.services.reasoner import QUERIES
from syrepoe.services.reasoner.memory import StoreError, WorldModelStore
from syrepoe.services.reasoner.replay import replay
from syrepoe.services.reasoner.world_model import WorldModel
from syrepoe.shared.messages import PlaceResult
from syrepoe.shared.shelves import knowledge_base_shelf

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = ROOT / "examples"


def _model(log: str) -> WorldModel:
    r = replay((EXAMPLES / log).read_text().splitlines())
    assert r.model is not None and not r.errors
    return r.model


def test_a_saved_model_comes_back_exactly_and_another_process_reads_it(tmp_path: Path) -> None:
    store = WorldModelStore(tmp_path / "db")
    assert store.load("real_shelf") is None and store.shelves() == []
    store.save(_model("real_robot_empty.jsonl"), t=10.0)
    full = _model("real_robot_full.jsonl")  # the same shelf: its save replaces the first
    stored, state, shelf = full.stored_objects(), full.state().to_dict(), full.shelf
    store.save(full, t=20.0)
    assert store.shelves() == ["real_shelf"]
    back = store.load("real_shelf")
    assert back is not None and back.stored_objects() == stored
    assert back.state().to_dict() == state and back.shelf == shelf
    store.close()
    # a new process (a restarted reasoner) opens the database and finds the same model
    code = ("from pathlib import Path; from syrepoe.services.reasoner.memory import WorldModelStore; "
            f"s = WorldModelStore(Path({str(tmp_path / 'db')!r})); m = s.load('real_shelf'); "
            "print(len(m.stored_objects()), m.state().done)")
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, check=True)
    assert out.stdout.split() == [str(len(stored)), str(state["done"])]


def test_the_shipped_queries_answer_over_every_shelf(tmp_path: Path) -> None:
    assert set(QUERIES) == {"not_full", "inferred_only", "older_than"}
    store = WorldModelStore(tmp_path / "db")
    stocked = _model("real_robot_partly_full.jsonl")  # stocked to full; one carton only inferred behind
    latest = {o.state.id: max(d.t for d in o.detections) for o in stocked.stored_objects()}
    inferred = {o.state.id for o in stocked.stored_objects() if {d.method for d in o.detections} == {"inference"}}
    assert inferred, "the example infers a carton behind the front"
    store.save(stocked, t=10.0)
    sim = knowledge_base_shelf("simulated_shelf")
    two = WorldModel(sim)  # two boxes placed on a ten-place shelf
    for i in range(2):
        two.apply_action(PlaceResult(t=1.0 + i, x=sim.row_centre(i), y=sim.object_type.depth / 2))
    store.save(two, t=11.0)
    assert store.shelves() == ["real_shelf", "simulated_shelf"]
    assert [(r.values["shelf"], r.values["known"], r.values["capacity"]) for r in store.query("not_full")] == [
        ("simulated_shelf", 2, 10)]
    assert [(r.values["shelf"], r.values["inferred"]) for r in store.query("inferred_only")] == [
        ("real_shelf", len(inferred))]
    cut = sorted(latest.values())[len(latest) // 2]
    older = store.query("older_than", before=cut)
    assert {(r.values["shelf"], r.values["object"]) for r in older} == (
        {("real_shelf", oid) for oid, t in latest.items() if t < cut} | {("simulated_shelf", "object_1"),
                                                                           ("simulated_shelf", "object_2")}
        if cut > 2.0 else {("real_shelf", oid) for oid, t in latest.items() if t < cut})


def test_errors_say_what_is_wrong(tmp_path: Path) -> None:
    store = WorldModelStore(tmp_path / "db")
    with pytest.raises(StoreError, match="unknown query 'full': the queries are"):
        store.query("full")
    with pytest.raises(StoreError, match="query older_than takes before, got none"):
        store.query("older_than")
    store.close()
    (tmp_path / "file").write_text("not a folder")
    with pytest.raises(StoreError, match="cannot open the world-model database"):
        WorldModelStore(tmp_path / "file")


def test_the_queries_from_the_command_line(tmp_path: Path) -> None:
    import json

    store = WorldModelStore(tmp_path / "db")
    sim = knowledge_base_shelf("simulated_shelf")
    one = WorldModel(sim)
    one.apply_action(PlaceResult(t=3.0, x=sim.row_centre(0), y=sim.object_type.depth / 2))
    store.save(one, t=4.0)
    store.close()
    syrepoe = [str(Path(sys.executable).parent / "syrepoe"), "store", "query", str(tmp_path / "db")]
    run = subprocess.run([*syrepoe, "not_full"], capture_output=True, text=True, check=False)
    assert run.returncode == 0, run.stderr
    assert [json.loads(line) for line in run.stdout.splitlines()] == [
        {"shelf": "simulated_shelf", "capacity": 10, "known": 1}]
    run = subprocess.run([*syrepoe, "older_than", "--before", "5"], capture_output=True, text=True, check=False)
    assert [json.loads(line)["object"] for line in run.stdout.splitlines()] == ["object_1"]
    run = subprocess.run([*syrepoe, "older_than"], capture_output=True, text=True, check=False)
    assert run.returncode == 2 and "needs --before" in run.stderr
    # a database that is not there is said, not made (before: an empty one was made, exit 0)
    missing = tmp_path / "no" / "db"
    run = subprocess.run([*syrepoe[:3], str(missing), "not_full"], capture_output=True, text=True, check=False)
    assert run.returncode == 2 and f"{missing}: no world-model database there" in run.stderr
    assert not missing.exists() and not missing.parent.exists()


def test_a_corrupted_database_is_one_line(tmp_path: Path) -> None:
    # before: a RuntimeError traceback from Oxigraph, and exit 0
    db = tmp_path / "db"
    db.mkdir()
    (db / "CURRENT").write_text("garbage\n")
    syrepoe = str(Path(sys.executable).parent / "syrepoe")
    run = subprocess.run([syrepoe, "store", "query", str(db), "not_full"], capture_output=True, text=True, check=False)
    assert run.returncode == 1 and "Traceback" not in run.stderr
    assert run.stderr.strip().splitlines() == [
        f"error: {db}: cannot open the world-model database (Corruption: CURRENT file corrupted)"]
