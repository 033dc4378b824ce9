"""Simulate: the paper's experiments as synthetic logs with ground truth."""
