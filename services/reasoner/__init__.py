"""The reasoner service: the world model of the shelf and the Prolog rules of SyRePOE.

The live world model is Prolog facts in the embedded SWI-Prolog (janus), analysed by the
rules in ``rules/*.pl``; ``world_model.py`` validates input and converts messages. OWL
(the ontology of ``ontology/``) is the snapshot format: ``snapshot.py`` writes and reads it,
and ``memory.py`` keeps the models of a store's shelves in an RDF database, queried with the
SPARQL queries of ``queries/*.rq``.
"""

from pathlib import Path

from syrepoe.shared.config import DEFAULTS

QUERY_DIR = Path(__file__).with_name("queries")
QUERIES = {p.stem: p for p in sorted(QUERY_DIR.glob("*.rq"))}
"""The shipped SPARQL queries over the stored world models: name -> file."""
QUERY_PARAMETERS = {"older_than": ("before",)}
"""The numbers a query needs from its caller."""

DEFAULT_POSE_MARGIN = DEFAULTS.reasoner.pose_margin
"""Pose error margin as a fraction of the object dimensions (thesis Sec. 3.3: 20% in simulation)."""
