"""The ontology's namespaces, for what reads or writes RDF (the reasoner's world model and
snapshots, the tests of the ontology). The ontology files and the knowledge base's shelves
(which most processes read without rdflib) are in :mod:`shared.shelves`."""

from __future__ import annotations

from rdflib import Namespace

from shared.shelves import SYR_IRI

SYR = Namespace(SYR_IRI)
KB = Namespace("https://w3id.org/syrepoe/kb#")
WM = Namespace("https://w3id.org/syrepoe/world#")
SUMO = Namespace("http://www.inf.ufrgs.br/phi-group/ontologies/sumo.owl#")
