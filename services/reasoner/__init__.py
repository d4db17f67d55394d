"""The reasoner service: the OWL world model and the Prolog rules of SyRePOE."""

DEFAULT_POSE_MARGIN = 0.2
"""Pose error margin as a fraction of the object dimensions (thesis Sec. 3.3: 20% in simulation)."""
