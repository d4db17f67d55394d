"""Snapshots: the world model as OWL individuals in Turtle; export -> import is the identity."""

from __future__ import annotations

from pathlib import Path

import pytest
from rdflib import Graph

from syrepoe.services.reasoner.replay import replay
from syrepoe.services.reasoner.snapshot import export_turtle, import_turtle
from syrepoe.services.reasoner.world_model import StoredObject, WorldModel
from syrepoe.shared.messages import PlaceResult
from syrepoe.shared.ontology import SYR
from syrepoe.shared.shelves import KnowledgeBaseError

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


def _snapshot_of(log: str) -> tuple[WorldModel, list[StoredObject], dict[str, object]]:
    r = replay((EXAMPLES / log).read_text().splitlines())
    assert r.model is not None and not r.errors
    return r.model, r.model.stored_objects(), r.model.state().to_dict()


@pytest.mark.parametrize("log", ["real_robot_partly_full.jsonl", "real_robot_full.jsonl",
                                 "real_robot_empty.jsonl"])
def test_export_then_import_gives_the_same_world_model(log: str, tmp_path: Path) -> None:
    model, stored, state = _snapshot_of(log)
    path = tmp_path / "snapshot.ttl"
    path.write_text(export_turtle(model))
    restored = import_turtle(path)
    assert restored.stored_objects() == stored
    assert restored.state().to_dict() == state
    assert restored.shelf == model.shelf
    # and it carries on: new objects get new identities
    restored.apply_action(PlaceResult(t=100.0, x=0.5 * model.shelf.width, y=0.5 * model.shelf.depth))
    assert len({o.id for o in restored.objects()}) == len(restored.objects())


def test_snapshot_is_owl_individuals_that_rdflib_loads(tmp_path: Path) -> None:
    model, stored, _ = _snapshot_of("real_robot_partly_full.jsonl")
    g = Graph().parse(data=export_turtle(model), format="turtle")
    objects = set(g.subjects(predicate=None, object=SYR.Object))
    assert len(objects) == len(stored) == 6
    inferred = [d for d in g.subjects(SYR.hasDetectionMethod, SYR.inference)]
    assert len(inferred) == 1


def test_bad_snapshot_is_reported(tmp_path: Path) -> None:
    model, _, _ = _snapshot_of("real_robot_partly_full.jsonl")
    text = export_turtle(model)
    p = tmp_path / "broken.ttl"
    p.write_text(text.replace("syr:hasXCoordinate", "syr:hasWrongCoordinate", 1))
    with pytest.raises(KnowledgeBaseError, match="hasXCoordinate"):
        import_turtle(p)
    p.write_text(text[: text.index(" ;", len(text) // 2)] + " ; syr:")  # cut inside a statement
    with pytest.raises(KnowledgeBaseError, match="not valid Turtle"):
        import_turtle(p)
