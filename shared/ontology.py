"""The ontology files and the knowledge base of shelves and object types (``ontology/``)."""

from __future__ import annotations

from pathlib import Path

from rdflib import Graph, Literal, Namespace, URIRef
from rdflib.namespace import RDF

from shared.messages import MessageError, ObjectType, ShelfSpec

ONTOLOGY_DIR = Path(__file__).resolve().parents[1] / "ontology"
ONTOLOGY_FILE = ONTOLOGY_DIR / "syrepoe.ttl"
KNOWLEDGE_BASE_FILE = ONTOLOGY_DIR / "knowledge_base.ttl"

SYR = Namespace("https://w3id.org/syrepoe/ontology#")
KB = Namespace("https://w3id.org/syrepoe/kb#")
WM = Namespace("https://w3id.org/syrepoe/world#")
SUMO = Namespace("http://www.inf.ufrgs.br/phi-group/ontologies/sumo.owl#")


class KnowledgeBaseError(ValueError):
    """The knowledge base (or a snapshot) lacks something or holds a bad value."""


def load_graph(*paths: Path) -> Graph:
    """Parses Turtle files into one graph; a syntax error names the file."""
    g = Graph()
    for p in paths:
        try:
            g.parse(p, format="turtle")
        except Exception as e:  # rdflib raises several parser-specific types
            raise KnowledgeBaseError(f"{p}: not valid Turtle: {e}") from None
    return g


def _value(g: Graph, subject: URIRef, prop: URIRef) -> object:
    values = list(g.objects(subject, prop))
    if len(values) != 1 or not isinstance(values[0], Literal):
        raise KnowledgeBaseError(f"{subject}: expected exactly one literal {prop}, found {len(values)}")
    return values[0].toPython()


def _number(g: Graph, subject: URIRef, prop: URIRef) -> float:
    v = _value(g, subject, prop)
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise KnowledgeBaseError(f"{subject}: {prop} must be a number, got {v!r}")
    return float(v)


def local_name(iri: URIRef) -> str:
    return str(iri).rsplit("#", 1)[-1]


def object_type_from_graph(g: Graph, iri: URIRef) -> ObjectType:
    """The ObjectType individual ``iri`` as a message type."""
    try:
        return ObjectType(name=local_name(iri), width=_number(g, iri, SYR.hasWidth),
                          depth=_number(g, iri, SYR.hasDepth), height=_number(g, iri, SYR.hasHeight))
    except MessageError as e:
        raise KnowledgeBaseError(f"object type {iri}: {e}") from None


def shelf_from_graph(g: Graph, iri: URIRef) -> ShelfSpec:
    """The Shelf individual ``iri`` with its object type, validated."""
    types = list(g.objects(iri, SYR.containsType))
    if len(types) != 1 or not isinstance(types[0], URIRef):
        raise KnowledgeBaseError(f"shelf {iri}: expected exactly one containsType, found {len(types)}")
    location = None
    poses = [p for p in g.objects(iri, SYR.hasPose) if isinstance(p, URIRef)]
    if len(poses) != len(list(g.objects(iri, SYR.hasPose))) or len(poses) > 1:
        raise KnowledgeBaseError(f"shelf {iri}: expected at most one hasPose individual")
    for p in poses:
        x, y, z, theta = (_number(g, p, prop) for prop in
                          (SYR.hasXCoordinate, SYR.hasYCoordinate, SYR.hasZCoordinate, SYR.hasThetaCoordinate))
        location = (x, y, z, theta)
    try:
        capacity = _value(g, iri, SYR.hasCapacity)
        if isinstance(capacity, bool) or not isinstance(capacity, int):
            raise KnowledgeBaseError(f"shelf {iri}: hasCapacity must be an integer, got {capacity!r}")
        return ShelfSpec(width=_number(g, iri, SYR.hasWidth), depth=_number(g, iri, SYR.hasDepth),
                         capacity=capacity, inter_row_distance=_number(g, iri, SYR.hasInterRowDistance),
                         object_type=object_type_from_graph(g, types[0]), name=local_name(iri),
                         location=location)
    except MessageError as e:
        raise KnowledgeBaseError(str(e)) from None


def knowledge_base_shelves(path: Path = KNOWLEDGE_BASE_FILE) -> dict[str, ShelfSpec]:
    """Every shelf of the knowledge base, by name (the IRI's local name)."""
    g = load_graph(path)
    iris = sorted(s for s in g.subjects(RDF.type, SYR.Shelf) if isinstance(s, URIRef))
    return {local_name(s): shelf_from_graph(g, s) for s in iris}


def knowledge_base_shelf(name: str, path: Path = KNOWLEDGE_BASE_FILE) -> ShelfSpec:
    """One shelf of the knowledge base; an unknown name lists the known ones."""
    shelves = knowledge_base_shelves(path)
    if name not in shelves:
        raise KnowledgeBaseError(f"no shelf {name!r} in {path}; known: {', '.join(sorted(shelves))}")
    return shelves[name]


def grid_shelf(rows: int, depth: int, path: Path = KNOWLEDGE_BASE_FILE) -> ShelfSpec:
    """A shelf of ``rows`` x ``depth`` objects: the knowledge base's shelf of that size if
    there is one (2 x 3: the real shelf, 2 x 5: the simulated one), else a shelf of the
    simulated shelf's object type and inter-row distance, named ``grid_<rows>x<depth>``."""
    if rows < 1 or depth < 1:
        raise KnowledgeBaseError(f"a shelf has at least 1 row of 1 object, not {rows} x {depth}")
    shelves = knowledge_base_shelves(path)
    for s in shelves.values():
        if (s.rows, s.row_capacity) == (rows, depth):
            return s
    sim = shelves["simulated_shelf"]
    t = sim.object_type
    return ShelfSpec(width=rows * (t.width + sim.inter_row_distance), depth=depth * t.depth, capacity=rows * depth,
                     inter_row_distance=sim.inter_row_distance, object_type=t, name=f"grid_{rows}x{depth}")
