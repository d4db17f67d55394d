"""World-model snapshots as OWL individuals in Turtle (rdflib).

A snapshot holds the shelf (its individual from the knowledge base, marked
isCurrentlyWorked), its object type, and every object with its Pose,
Manipulability and Detections, as in paper Fig. 3. Importing a snapshot restores
the same world model.
"""

from __future__ import annotations

from pathlib import Path

from rdflib import Graph, Literal, URIRef
from rdflib.namespace import OWL, RDF

from syrepoe.services.reasoner import DEFAULT_POSE_MARGIN
from syrepoe.services.reasoner.world_model import StoredObject, WorldModel
from syrepoe.shared.messages import DETECTION_METHODS, Detection, ObjectState
from syrepoe.shared.ontology import KB, SYR, WM, exact_double, shelf_graph
from syrepoe.shared.shelves import KnowledgeBaseError, load_graph, local_name, shelf_from_graph

SNAPSHOT_IRI = URIRef("https://w3id.org/syrepoe/world")


def export_graph(model: WorldModel) -> Graph:
    """The world model as an rdflib graph of OWL individuals."""
    g = Graph()
    g.bind("syr", SYR)
    g.bind("kb", KB)
    g.bind("wm", WM)
    g.bind("owl", OWL)
    g.add((SNAPSHOT_IRI, RDF.type, OWL.Ontology))
    g.add((SNAPSHOT_IRI, OWL.imports, URIRef("https://w3id.org/syrepoe/ontology")))
    shelf = shelf_graph(g, model.shelf, currently_worked=True)
    object_type = KB[model.shelf.object_type.name]
    z = model.shelf.object_type.height / 2
    for stored in model.stored_objects():
        st = stored.state
        o = WM[st.id]
        pose, manip = WM[f"{st.id}_pose"], WM[f"{st.id}_manipulability"]
        g.add((o, RDF.type, OWL.NamedIndividual))
        g.add((o, RDF.type, SYR.Object))
        g.add((o, SYR.onShelf, shelf))
        g.add((o, SYR.hasType, object_type))
        g.add((o, SYR.hasPose, pose))
        g.add((pose, RDF.type, SYR.Pose))
        g.add((pose, SYR.hasXCoordinate, exact_double(st.x)))
        g.add((pose, SYR.hasYCoordinate, exact_double(st.y)))
        g.add((pose, SYR.hasZCoordinate, exact_double(z)))
        g.add((pose, SYR.hasThetaCoordinate, exact_double(0.0)))
        if st.sigma is not None:
            g.add((pose, SYR.hasXStandardDeviation, exact_double(st.sigma[0])))
            g.add((pose, SYR.hasYStandardDeviation, exact_double(st.sigma[1])))
        g.add((o, SYR.hasExistenceProbability, exact_double(st.existence)))
        g.add((o, SYR.hasManipulability, manip))
        g.add((manip, RDF.type, SYR.Manipulability))
        if st.manipulable is not None:
            g.add((manip, SYR.hasBackManipulability, Literal(st.manipulable)))
        if stored.asserted_manipulability is not None:
            g.add((manip, SYR.hasPushEvidence, Literal(stored.asserted_manipulability)))
        for d in stored.detections:
            det, tp = WM[f"{st.id}_{d.method}"], WM[f"{st.id}_{d.method}_time"]
            g.add((o, SYR.hasDetection, det))
            g.add((det, RDF.type, SYR.Detection))
            g.add((det, SYR.hasDetectionMethod, SYR[d.method]))
            g.add((det, SYR.hasTimePoint, tp))
            g.add((tp, RDF.type, SYR.TimePoint))
            g.add((tp, SYR.hasUnixTime, exact_double(d.t)))
    return g


def export_turtle(model: WorldModel) -> str:
    """The world model as Turtle text."""
    return export_graph(model).serialize(format="turtle")


def _one(g: Graph, s: URIRef, p: URIRef, what: str) -> object:
    values = list(g.objects(s, p))
    if len(values) != 1:
        raise KnowledgeBaseError(f"snapshot: {what} {local_name(s)} needs exactly one {local_name(p)}, "
                                 f"found {len(values)}")
    return values[0]


def _one_iri(g: Graph, s: URIRef, p: URIRef, what: str) -> URIRef:
    v = _one(g, s, p, what)
    if not isinstance(v, URIRef):
        raise KnowledgeBaseError(f"snapshot: {what} {local_name(s)} {local_name(p)} must be an IRI, got {v!r}")
    return v


def _bool(g: Graph, s: URIRef, p: URIRef) -> bool | None:
    values = list(g.objects(s, p))
    if not values:
        return None
    v = values[0]
    if len(values) > 1 or not isinstance(v, Literal) or not isinstance(v.toPython(), bool):
        raise KnowledgeBaseError(f"snapshot: {local_name(s)} {local_name(p)} must be one boolean")
    return bool(v.toPython())


def _float(node: object, what: str) -> float:
    if not isinstance(node, Literal) or not isinstance(node.toPython(), (int, float)):
        raise KnowledgeBaseError(f"snapshot: {what} must be a number, got {node!r}")
    return float(node.toPython())


def import_graph(g: Graph, pose_margin: float = DEFAULT_POSE_MARGIN) -> WorldModel:
    """Builds a world model from a snapshot graph (errors name what is missing or wrong)."""
    shelves = [s for s in g.subjects(SYR.isCurrentlyWorked, Literal(True)) if isinstance(s, URIRef)]
    if len(shelves) != 1:
        raise KnowledgeBaseError(f"snapshot: expected one shelf with isCurrentlyWorked true, found {len(shelves)}")
    model = WorldModel(shelf_from_graph(g, shelves[0]), pose_margin)
    objects: list[StoredObject] = []
    for o in sorted(s for s in g.subjects(RDF.type, SYR.Object) if isinstance(s, URIRef)):
        oid = local_name(o)
        pose = _one_iri(g, o, SYR.hasPose, "object")
        manip = _one_iri(g, o, SYR.hasManipulability, "object")
        x = _float(_one(g, pose, SYR.hasXCoordinate, "pose"), f"{oid} x")
        y = _float(_one(g, pose, SYR.hasYCoordinate, "pose"), f"{oid} y")
        detections = []
        for det in g.objects(o, SYR.hasDetection):
            if not isinstance(det, URIRef):
                raise KnowledgeBaseError(f"snapshot: object {oid} hasDetection must be an IRI, got {det!r}")
            method = local_name(_one_iri(g, det, SYR.hasDetectionMethod, "detection"))
            if method not in DETECTION_METHODS:
                raise KnowledgeBaseError(f"snapshot: {oid} has unknown detection method {method!r}")
            tp = _one_iri(g, det, SYR.hasTimePoint, "detection")
            t = _float(_one(g, tp, SYR.hasUnixTime, "time point"), f"{oid} time")
            detections.append(Detection(method, t))
        if not detections:
            raise KnowledgeBaseError(f"snapshot: object {oid} has no detection")
        latest = max(detections, key=lambda d: (d.t, ("inference", "action", "sight").index(d.method)))
        sx, sy, p = (g.value(pose, SYR.hasXStandardDeviation), g.value(pose, SYR.hasYStandardDeviation),
                     g.value(o, SYR.hasExistenceProbability))
        sigma = None if sx is None or sy is None else (_float(sx, f"{oid} x standard deviation"),
                                                       _float(sy, f"{oid} y standard deviation"))
        existence = 1.0 if p is None else _float(p, f"{oid} existence probability")
        if (sigma is not None and min(sigma) < 0) or not 0.0 <= existence <= 1.0:
            raise KnowledgeBaseError(f"snapshot: {oid}: a standard deviation below 0 or an existence probability "
                                     f"outside 0..1 ({sigma}, {existence})")
        state = ObjectState(id=oid, x=x, y=y, manipulable=_bool(g, manip, SYR.hasBackManipulability),
                            detection=latest.method, t=latest.t, sigma=sigma, existence=existence)
        objects.append(StoredObject(state=state, asserted_manipulability=_bool(g, manip, SYR.hasPushEvidence),
                                    detections=tuple(sorted(detections, key=lambda d: (d.t, d.method)))))
    model.load_objects(objects)
    return model


def import_turtle(path: Path, pose_margin: float = DEFAULT_POSE_MARGIN) -> WorldModel:
    """Reads a Turtle snapshot file into a new world model."""
    return import_graph(load_graph(path), pose_margin)
