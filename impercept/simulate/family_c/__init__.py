"""Simulator family C: the two experiments with physics written apart from families A and B."""
