"""World models that persist: one per shelf, as OWL individuals in an RDF database on disk.

The store is Oxigraph (pyoxigraph, embedded, through rdflib's oxrdflib store): each shelf's
world model is the named graph ``https://w3id.org/syrepoe/world/<shelf>``, holding what a
snapshot holds (:mod:`syrepoe.services.reasoner.snapshot`: the shelf, its objects with their poses,
manipulability, detections and times) and when it was saved. :meth:`WorldModelStore.save`
replaces a shelf's graph in one transaction; :meth:`WorldModelStore.load` gives the model back
exactly. The store's state is queryable with SPARQL: the queries shipped in ``queries/``
(:data:`QUERIES`) answer which shelves are not full, how many objects are only inferred, and
which knowledge is older than a given time.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

from rdflib import Dataset, Literal, URIRef
from rdflib.namespace import XSD
from rdflib.query import ResultRow

from syrepoe.services.reasoner import DEFAULT_POSE_MARGIN, QUERIES, QUERY_PARAMETERS
from syrepoe.services.reasoner.snapshot import export_graph, import_graph
from syrepoe.services.reasoner.world_model import WorldModel
from syrepoe.shared.ontology import SYR

WORLD = "https://w3id.org/syrepoe/world/"
SAVED_AT = SYR.savedAt  # the graph's own triple: <graph> syr:savedAt t


class StoreError(RuntimeError):
    """The database cannot be opened, or a query is unknown or malformed; the message says which."""


@dataclass(frozen=True)
class Row:
    """One answer of a query: its variables' values (numbers as numbers, IRIs as their names)."""

    values: dict[str, object]


class WorldModelStore:
    """The world models of a store's shelves in an Oxigraph database at ``path`` (a folder)."""

    def __init__(self, path: Path) -> None:
        self.path = path
        try:
            path.mkdir(parents=True, exist_ok=True)
            self._ds = Dataset(store="Oxigraph")
            self._ds.open(str(path))
        except (OSError, ValueError, RuntimeError) as e:  # pyoxigraph: OSError locked, RuntimeError corrupt
            raise StoreError(f"{path}: cannot open the world-model database ({e})") from None

    def graph_iri(self, shelf: str) -> URIRef:
        """The named graph of ``shelf``'s world model."""
        return URIRef(WORLD + shelf)

    def save(self, model: WorldModel, t: float) -> None:
        """Replaces the shelf's stored model with ``model``, saved at time ``t`` (s)."""
        iri = self.graph_iri(model.shelf.name)
        g = self._ds.graph(iri)
        g.remove((None, None, None))
        for triple in export_graph(model):
            g.add(triple)
        g.add((iri, SAVED_AT, Literal(repr(float(t)), datatype=XSD.double)))
        self._ds.commit()

    def load(self, shelf: str, pose_margin: float = DEFAULT_POSE_MARGIN) -> WorldModel | None:
        """The shelf's stored model, or None if none was saved."""
        g = self._ds.graph(self.graph_iri(shelf))
        if not len(g):
            return None
        return import_graph(g, pose_margin)

    def shelves(self) -> list[str]:
        """The shelves with a stored model."""
        return sorted(str(c.identifier).removeprefix(WORLD) for c in self._ds.graphs()
                      if str(c.identifier).startswith(WORLD) and len(c))

    def query(self, name: str, **numbers: float) -> list[Row]:
        """Runs the shipped query ``name`` (a file of ``queries/``) with ``numbers`` for its
        parameters (``older_than`` takes ``before``, a time in s). A parameter ``?p`` in the
        file is replaced by the number's literal (Oxigraph takes no bindings for variables that
        are not projected)."""
        if name not in QUERIES:
            raise StoreError(f"unknown query {name!r}: the queries are {', '.join(QUERIES)}")
        wanted = QUERY_PARAMETERS.get(name, ())
        if set(numbers) != set(wanted):
            raise StoreError(f"query {name} takes {', '.join(wanted) or 'no parameter'}, got "
                             f"{', '.join(numbers) or 'none'}")
        text = QUERIES[name].read_text(encoding="utf-8")
        for k, v in numbers.items():
            text = re.sub(rf"\?{k}\b", Literal(repr(float(v)), datatype=XSD.double).n3(), text)
        try:
            result = self._ds.query(text)
        except Exception as e:  # rdflib raises pyparsing's and its own errors for a bad query
            raise StoreError(f"{QUERIES[name]}: {e}") from None
        rows = []
        for r in result:
            assert isinstance(r, ResultRow)  # a SELECT query's answers
            rows.append(Row({k: node.toPython() if isinstance(node, Literal) else str(node).rsplit("#", 1)[-1]
                             for k, node in r.asdict().items()}))
        return rows

    def close(self) -> None:
        """Closes the database (what was saved stays)."""
        self._ds.close()
