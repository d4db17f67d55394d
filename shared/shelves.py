"""The shelves and object types of the knowledge base (``ontology/knowledge_base.ttl``) as
:class:`~syrepoe.shared.messages.ShelfSpec` messages.

Every process of the stack reads its shelf from the knowledge base when it starts, but only
the reasoner needs rdflib for anything else (importing it costs ~0.15 s). So the shelves read
from a knowledge base file are kept in a cache, ``$XDG_CACHE_HOME/syrepoe/`` (default
``~/.cache/syrepoe/``), under the SHA-256 of the file's bytes: an edited knowledge base is read
afresh, a cache that cannot be read or written is ignored (``SYREPOE_NO_CACHE=1``: never used).
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import tempfile
from pathlib import Path
from typing import TYPE_CHECKING

import msgspec

from syrepoe.shared.messages import MessageError, ObjectType, ShelfSpec

if TYPE_CHECKING:  # rdflib is imported when a graph is read
    from rdflib import Graph, URIRef

# syrepoe/ontology: in a checkout a link to ontology/, installed a copy (the package data)
ONTOLOGY_DIR = Path(__file__).parents[1] / "ontology"
ONTOLOGY_FILE = ONTOLOGY_DIR / "syrepoe.ttl"
KNOWLEDGE_BASE_FILE = ONTOLOGY_DIR / "knowledge_base.ttl"
SYR_IRI = "https://w3id.org/syrepoe/ontology#"
CACHE_VERSION = b"shelves 1"  # part of the cache key: a change to ShelfSpec or to the reading bumps it


class KnowledgeBaseError(ValueError):
    """The knowledge base (or a snapshot) lacks something or holds a bad value."""


def load_graph(*paths: Path) -> Graph:
    """Parses Turtle files into one graph; a syntax error names the file."""
    from rdflib import Graph

    g = Graph()
    for p in paths:
        if not p.is_file():  # said as such, not as a parse error ("not valid Turtle: No such file")
            raise KnowledgeBaseError(f"{p}: {'is a folder' if p.is_dir() else 'no such file'}")
        try:
            g.parse(p, format="turtle")
        except Exception as e:  # rdflib raises several parser-specific types
            raise KnowledgeBaseError(f"{p}: not valid Turtle: {e}") from None
    return g


def local_name(iri: URIRef) -> str:
    """The part of ``iri`` after its ``#``."""
    return str(iri).rsplit("#", 1)[-1]


def _syr(name: str) -> URIRef:
    from rdflib import URIRef

    return URIRef(SYR_IRI + name)


def _value(g: Graph, subject: URIRef, prop: str) -> object:
    from rdflib import Literal

    values = list(g.objects(subject, _syr(prop)))
    if len(values) != 1 or not isinstance(values[0], Literal):
        raise KnowledgeBaseError(f"{subject}: expected exactly one literal {_syr(prop)}, found {len(values)}")
    return values[0].toPython()


def _number(g: Graph, subject: URIRef, prop: str) -> float:
    v = _value(g, subject, prop)
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise KnowledgeBaseError(f"{subject}: {_syr(prop)} must be a number, got {v!r}")
    return float(v)


def object_type_from_graph(g: Graph, iri: URIRef) -> ObjectType:
    """The ObjectType individual ``iri`` as a message type."""
    try:
        return ObjectType(name=local_name(iri), width=_number(g, iri, "hasWidth"),
                          depth=_number(g, iri, "hasDepth"), height=_number(g, iri, "hasHeight"))
    except MessageError as e:
        raise KnowledgeBaseError(f"object type {iri}: {e}") from None


def shelf_from_graph(g: Graph, iri: URIRef) -> ShelfSpec:
    """The Shelf individual ``iri`` with its object type, validated."""
    from rdflib import URIRef

    types = list(g.objects(iri, _syr("containsType")))
    if len(types) != 1 or not isinstance(types[0], URIRef):
        raise KnowledgeBaseError(f"shelf {iri}: expected exactly one containsType, found {len(types)}")
    location = None
    poses = [p for p in g.objects(iri, _syr("hasPose")) if isinstance(p, URIRef)]
    if len(poses) != len(list(g.objects(iri, _syr("hasPose")))) or len(poses) > 1:
        raise KnowledgeBaseError(f"shelf {iri}: expected at most one hasPose individual")
    for p in poses:
        x, y, z, theta = (_number(g, p, prop) for prop in
                          ("hasXCoordinate", "hasYCoordinate", "hasZCoordinate", "hasThetaCoordinate"))
        location = (x, y, z, theta)
    try:
        capacity = _value(g, iri, "hasCapacity")
        if isinstance(capacity, bool) or not isinstance(capacity, int):
            raise KnowledgeBaseError(f"shelf {iri}: hasCapacity must be an integer, got {capacity!r}")
        return ShelfSpec(width=_number(g, iri, "hasWidth"), depth=_number(g, iri, "hasDepth"),
                         capacity=capacity, inter_row_distance=_number(g, iri, "hasInterRowDistance"),
                         object_type=object_type_from_graph(g, types[0]), name=local_name(iri),
                         location=location)
    except MessageError as e:
        raise KnowledgeBaseError(str(e)) from None


def _read_shelves(path: Path) -> dict[str, ShelfSpec]:
    from rdflib import URIRef
    from rdflib.namespace import RDF

    g = load_graph(path)
    iris = sorted(s for s in g.subjects(RDF.type, _syr("Shelf")) if isinstance(s, URIRef))
    return {local_name(s): shelf_from_graph(g, s) for s in iris}


def cache_dir() -> Path:
    """Where read knowledge bases are kept (see the module docstring)."""
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "syrepoe"


def knowledge_base_shelves(path: Path = KNOWLEDGE_BASE_FILE) -> dict[str, ShelfSpec]:
    """Every shelf of the knowledge base, by name (the IRI's local name)."""
    try:
        key = hashlib.sha256(CACHE_VERSION + path.read_bytes()).hexdigest()[:32]
    except OSError:
        return _read_shelves(path)  # which says what is wrong with the file
    cached = cache_dir() / f"shelves-{key}.json"
    use_cache = os.environ.get("SYREPOE_NO_CACHE", "") in ("", "0")
    if use_cache:
        with contextlib.suppress(OSError, msgspec.DecodeError):
            return msgspec.json.decode(cached.read_bytes(), type=dict[str, ShelfSpec])
    shelves = _read_shelves(path)
    if use_cache:
        with contextlib.suppress(OSError):  # a cache that cannot be written is no error
            cached.parent.mkdir(parents=True, exist_ok=True)
            fd, tmp = tempfile.mkstemp(dir=cached.parent, prefix=".shelves-")
            with os.fdopen(fd, "wb") as f:
                f.write(msgspec.json.encode(shelves))
            os.replace(tmp, cached)  # whole or not at all: a reader never sees half a file
    return shelves


def knowledge_base_shelf(name: str, path: Path = KNOWLEDGE_BASE_FILE) -> ShelfSpec:
    """One shelf of the knowledge base; an unknown name lists the known ones."""
    shelves = knowledge_base_shelves(path)
    if name not in shelves:
        raise KnowledgeBaseError(f"no shelf {name!r} in {path}; known: {', '.join(sorted(shelves))}")
    return shelves[name]


MOST_GRID = 64  # rows, and objects per row, of a shelf given by its size on the command line


def grid_shelf(rows: int, depth: int, path: Path = KNOWLEDGE_BASE_FILE) -> ShelfSpec:
    """A shelf of ``rows`` x ``depth`` objects: the knowledge base's shelf of that size if
    there is one (2 x 3: the real shelf, 2 x 5: the simulated one), else a shelf of the
    simulated shelf's object type and inter-row distance, named ``grid_<rows>x<depth>``."""
    if rows < 1 or depth < 1:
        raise KnowledgeBaseError(f"a shelf has at least 1 row of 1 object, not {rows} x {depth}")
    if rows > MOST_GRID or depth > MOST_GRID:  # --depth 100000 once took 4.1 GB before anything was said
        raise KnowledgeBaseError(f"a shelf of {rows} x {depth}: at most {MOST_GRID} rows of {MOST_GRID} objects "
                                 "(a store's shelf of another size: a planogram, `syrepoe store import`)")
    shelves = knowledge_base_shelves(path)
    for s in shelves.values():
        if (s.rows, s.row_capacity) == (rows, depth):
            return s
    sim = shelves["simulated_shelf"]
    t = sim.object_type
    return ShelfSpec(width=rows * (t.width + sim.inter_row_distance), depth=depth * t.depth, capacity=rows * depth,
                     inter_row_distance=sim.inter_row_distance, object_type=t, name=f"grid_{rows}x{depth}")
