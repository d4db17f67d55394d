"""The ontology's namespaces, and the shelf and object type as individuals, for what reads or
writes RDF (the reasoner's snapshots and stored world models, the planogram import, the tests
of the ontology). The ontology files and the knowledge base's shelves (which most processes
read without rdflib) are in :mod:`syrepoe.shared.shelves`."""

from __future__ import annotations

from typing import Any

from rdflib import Graph, Literal, Namespace, URIRef
from rdflib.namespace import OWL, RDF, XSD

from syrepoe.shared.messages import ShelfSpec
from syrepoe.shared.shelves import SYR_IRI

SYR = Namespace(SYR_IRI)
KB = Namespace("https://w3id.org/syrepoe/kb#")
WM = Namespace("https://w3id.org/syrepoe/world#")
SUMO = Namespace("http://www.inf.ufrgs.br/phi-group/ontologies/sumo.owl#")


class _ExactDouble(Literal):
    """An xsd:double that Turtle writes as its exact lexical form.

    rdflib 7.6 writes doubles in the short form f"{v:e}" (six significant digits),
    which does not read back as the same float; a snapshot must restore the model
    exactly, so these are written quoted: "0.17400000000000002"^^xsd:double.
    """

    def _literal_n3(self, use_plain: bool = False, qname_callback: Any = None) -> str:
        return super()._literal_n3(False, qname_callback)


def exact_double(v: float) -> Literal:
    """An xsd:double literal that reads back as exactly ``v`` (repr: the shortest such text)."""
    return _ExactDouble(repr(float(v)), datatype=XSD.double)


def shelf_graph(g: Graph, shelf: ShelfSpec, currently_worked: bool) -> URIRef:
    """Adds the shelf and object type individuals to ``g``; returns the shelf's IRI."""
    s, t = KB[shelf.name], KB[shelf.object_type.name]
    ot = shelf.object_type
    g.add((t, RDF.type, OWL.NamedIndividual))
    g.add((t, RDF.type, SYR.ObjectType))
    for prop, v in ((SYR.hasWidth, ot.width), (SYR.hasDepth, ot.depth), (SYR.hasHeight, ot.height)):
        g.add((t, prop, exact_double(v)))
    g.add((s, RDF.type, OWL.NamedIndividual))
    g.add((s, RDF.type, SYR.Shelf))
    g.add((s, SYR.containsType, t))
    g.add((s, SYR.hasWidth, exact_double(shelf.width)))
    g.add((s, SYR.hasDepth, exact_double(shelf.depth)))
    g.add((s, SYR.hasCapacity, Literal(shelf.capacity, datatype=XSD.nonNegativeInteger)))
    g.add((s, SYR.hasInterRowDistance, exact_double(shelf.inter_row_distance)))
    g.add((s, SYR.isCurrentlyWorked, Literal(currently_worked)))
    if shelf.location is not None:
        pose = KB[f"{shelf.name}_pose"]
        g.add((s, SYR.hasPose, pose))
        g.add((pose, RDF.type, OWL.NamedIndividual))
        g.add((pose, RDF.type, SYR.Pose))
        for prop, v in zip((SYR.hasXCoordinate, SYR.hasYCoordinate, SYR.hasZCoordinate, SYR.hasThetaCoordinate),
                           shelf.location, strict=True):
            g.add((pose, prop, exact_double(v)))
    return s
