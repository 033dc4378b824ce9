"""Segment: cut a log where the constraint changes, and say what it was in each piece."""

from impercept.estimate.result import EstimationResult
from impercept.segment.factor import RowBlocks
from impercept.segment.refine import Refinement, refine_boundaries
from impercept.segment.table import Segment, segment_label, segments_from_boundaries, segments_from_detections

__all__ = [
    "Refinement",
    "Segment",
    "refine_boundaries",
    "segment_label",
    "segment_log",
    "segments_from_boundaries",
    "segments_from_detections",
]


def segment_log(result: EstimationResult) -> tuple[tuple[Segment, ...], Refinement | None]:
    """The final segments of an estimated log and the refinement behind them (None when
    ``params.refine`` is false: the paper's on-line segmentation)."""
    if not result.params.refine:
        return segments_from_detections(result), None
    blocks = RowBlocks(result.p_m, result.f_N, result.du, result.p_r_m[0])
    ref = refine_boundaries(result, blocks=blocks)
    return segments_from_boundaries(result, ref.boundaries, ref.t_detected_s, blocks=blocks), ref
