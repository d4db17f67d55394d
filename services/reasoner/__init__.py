"""The reasoner service: the world model of the shelf and the Prolog rules of SyRePOE.

The live world model is Prolog facts in the embedded SWI-Prolog (janus), analysed by the
rules in ``rules/*.pl``; ``world_model.py`` validates input and converts messages. OWL
(the ontology of ``ontology/``) is the snapshot format: ``snapshot.py`` writes and reads it.
"""

DEFAULT_POSE_MARGIN = 0.2
"""Pose error margin as a fraction of the object dimensions (thesis Sec. 3.3: 20% in simulation)."""
