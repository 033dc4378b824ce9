"""Simulator family B: the two experiments with physics written apart from family A."""
