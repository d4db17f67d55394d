"""The ontology and knowledge base: they parse, every individual is typed, an OWL 2 RL
closure finds no inconsistency, and the competency questions of thesis Sec. 3.2.1 are
answered by SPARQL over a world-model snapshot."""

from __future__ import annotations

import re
from pathlib import Path

import owlrl
import pytest
from rdflib import Graph, Literal, URIRef
from rdflib.namespace import OWL, RDF

from syrepoe.services.reasoner.replay import replay
from syrepoe.services.reasoner.snapshot import export_graph
from syrepoe.shared.ontology import KB, SYR, WM
from syrepoe.shared.shelves import KNOWLEDGE_BASE_FILE, ONTOLOGY_FILE, knowledge_base_shelves, load_graph

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
ERR = URIRef("http://www.daml.org/2002/03/agents/agent-ont#ErrorMessage")

TABLE_3_1 = {
    OWL.Class: ["Shelf", "Object", "ObjectType", "Pose", "Manipulability", "Detection", "DetectionMethod",
                "TimePoint"],
    OWL.ObjectProperty: ["onShelf", "containsType", "hasType", "hasPose", "hasManipulability", "hasDetection",
                         "hasDetectionMethod", "hasTimePoint"],
    OWL.DatatypeProperty: ["hasDepth", "hasWidth", "hasHeight", "hasCapacity", "hasInterRowDistance",
                           "isCurrentlyWorked", "hasBackManipulability", "hasXCoordinate", "hasYCoordinate",
                           "hasZCoordinate", "hasThetaCoordinate", "hasUnixTime"],
}


@pytest.fixture(scope="module")
def snapshot() -> Graph:
    r = replay((EXAMPLES / "real_robot_partly_full.jsonl").read_text().splitlines(), source="partly_full")
    assert r.model is not None and not r.errors
    g = export_graph(r.model)
    return g + load_graph(ONTOLOGY_FILE)


def _inconsistencies(g: Graph) -> list[str]:
    closed = Graph()
    for t in g:
        closed.add(t)
    owlrl.DeductiveClosure(owlrl.OWLRL_Semantics).expand(closed)
    messages = [str(m) for e in closed.subjects(RDF.type, ERR) for m in closed.objects(e, None)
                if isinstance(m, Literal)]
    return [m for m in messages if not _owlrl_zero_double_bug(m)]


_ZERO_DOUBLE = re.compile(r"^Lexical value of the literal '([^']*)' does not match its datatype "
                          r"\(http://www.w3.org/2001/XMLSchema#double\)$")


def _owlrl_zero_double_bug(message: str) -> bool:
    # owlrl 7.6 checks doubles with 1e-330 < |v| < 1e310 and so rejects 0.0, a valid
    # xsd:double (theta = 0 here). Only that message, for a literal that is zero, is dropped.
    m = _ZERO_DOUBLE.match(message)
    return m is not None and float(m.group(1)) == 0.0


def test_every_term_of_table_3_1_is_declared() -> None:
    g = load_graph(ONTOLOGY_FILE)
    for kind, names in TABLE_3_1.items():
        for n in names:
            assert (SYR[n], RDF.type, kind) in g, f"{n} is not an {kind}"


def test_domains_ranges_and_functional_properties() -> None:
    g = load_graph(ONTOLOGY_FILE)
    for n in TABLE_3_1[OWL.ObjectProperty] + TABLE_3_1[OWL.DatatypeProperty]:
        assert (SYR[n], URIRef("http://www.w3.org/2000/01/rdf-schema#domain"), None) in g, n
        assert (SYR[n], URIRef("http://www.w3.org/2000/01/rdf-schema#range"), None) in g, n
    assert (SYR.hasDetection, RDF.type, OWL.FunctionalProperty) not in g  # several detections per object
    assert (SYR.hasPose, RDF.type, OWL.FunctionalProperty) in g


def test_detection_methods_and_sumo_alignment() -> None:
    g = load_graph(ONTOLOGY_FILE)
    for m in ("sight", "inference", "action"):
        assert (SYR[m], RDF.type, SYR.DetectionMethod) in g
    sumo = "http://www.inf.ufrgs.br/phi-group/ontologies/sumo.owl#"
    sub = URIRef("http://www.w3.org/2000/01/rdf-schema#subClassOf")
    for cls, upper in [("Object", "Artifact"), ("ObjectType", "Artifact"), ("Pose", "QuantityAggregation"),
                       ("Manipulability", "Quantity"), ("Detection", "Attribute"),
                       ("DetectionMethod", "DeviceGroup"), ("TimePoint", "Quantity"), ("Shelf", "Region")]:
        assert (SYR[cls], sub, URIRef(sumo + upper)) in g, cls


def test_knowledge_base_has_the_papers_shelves() -> None:
    shelves = knowledge_base_shelves()
    assert (shelves["real_shelf"].capacity, shelves["real_shelf"].object_type.name) == (6, "milk_carton")
    assert (shelves["real_shelf"].rows, shelves["real_shelf"].row_capacity) == (2, 3)
    assert (shelves["simulated_shelf"].capacity, shelves["simulated_shelf"].rows) == (10, 2)


def test_every_individual_is_typed(snapshot: Graph) -> None:
    g = snapshot + load_graph(KNOWLEDGE_BASE_FILE)
    individuals = {s for s in g.subjects() if isinstance(s, URIRef) and str(s).startswith((str(KB), str(WM)))}
    assert len(individuals) > 20
    for i in individuals:
        types = set(g.objects(i, RDF.type)) - {OWL.NamedIndividual}
        assert types, f"{i} has no class"


def test_owl_rl_closure_finds_no_inconsistency(snapshot: Graph) -> None:
    g = snapshot + load_graph(KNOWLEDGE_BASE_FILE)
    assert _inconsistencies(g) == []


def test_owl_rl_closure_does_find_an_injected_inconsistency(snapshot: Graph) -> None:
    # The check can fail: an object that is also a pose violates the disjointness.
    g = snapshot + Graph()
    g.add((WM.object_1, RDF.type, SYR.Pose))
    assert _inconsistencies(g)


def _ask(g: Graph, query: str) -> list[tuple[object, ...]]:
    prefixes = f"PREFIX syr: <{SYR}>\nPREFIX kb: <{KB}>\nPREFIX wm: <{WM}>\n"
    return [tuple(v.toPython() if isinstance(v, Literal) else v for v in row)  # type: ignore[union-attr]
            for row in g.query(prefixes + query)]


def test_competency_questions(snapshot: Graph) -> None:
    g = snapshot
    # 1. What is the pose of object X?
    ((x, y),) = _ask(g, "SELECT ?x ?y WHERE { wm:object_1 syr:hasPose ?p . ?p syr:hasXCoordinate ?x ; "
                        "syr:hasYCoordinate ?y }")
    assert (x, y) == (pytest.approx(0.076, abs=5e-4), pytest.approx(0.106, abs=5e-4))
    # 2. What is the pose of shelf X?
    (pose,) = _ask(g, "SELECT ?x ?y ?z ?th WHERE { kb:real_shelf syr:hasPose ?p . ?p syr:hasXCoordinate ?x ; "
                      "syr:hasYCoordinate ?y ; syr:hasZCoordinate ?z ; syr:hasThetaCoordinate ?th }")
    assert pose == (0.45, -0.15, 0.3, 0.0)
    # 3. What shelf does object X belong to?
    assert _ask(g, "SELECT ?s WHERE { wm:object_4 syr:onShelf ?s }") == [(KB.real_shelf,)]
    # 4. What are the dimensions of object X?
    assert _ask(g, "SELECT ?w ?d ?h WHERE { wm:object_4 syr:hasType ?t . ?t syr:hasWidth ?w ; syr:hasDepth ?d ; "
                   "syr:hasHeight ?h }") == [(0.07, 0.07, 0.2)]
    # 5. What are the dimensions of shelf X?
    assert _ask(g, "SELECT ?w ?d WHERE { kb:real_shelf syr:hasWidth ?w ; syr:hasDepth ?d }") == [(0.3, 0.21)]
    # 6. How many objects should fit on shelf X?
    assert _ask(g, "SELECT ?c WHERE { kb:real_shelf syr:hasCapacity ?c }") == [(6,)]
    # 7. Can object X be moved further back?
    rows = _ask(g, "SELECT ?o ?b WHERE { ?o a syr:Object ; syr:hasManipulability ?m . "
                   "OPTIONAL { ?m syr:hasBackManipulability ?b } } ORDER BY ?o")
    assert len(rows) == 6 and all(b is False for _, b in rows)  # the shelf is full: nothing moves back
    # and which objects were inferred rather than seen:
    assert _ask(g, "SELECT ?o WHERE { ?o syr:hasDetection ?d . ?d syr:hasDetectionMethod syr:inference }") == [
        (WM.object_4,)]
