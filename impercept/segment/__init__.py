"""Segment: cut a log where the constraint changes, and say what it was in each piece."""

from impercept.segment.table import Segment, segment_label, segments_from_detections

__all__ = ["Segment", "segment_label", "segments_from_detections"]
