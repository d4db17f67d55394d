"""The reasoner service: the OWL world model and the Prolog rules of SyRePOE."""
