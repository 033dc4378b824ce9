"""Segment: cut a log where the constraint changes, and say what it was in each piece."""

from impercept.estimate.result import EstimationResult
from impercept.segment.factor import RowBlocks
from impercept.segment.phase_cuts import phase_cut_boundaries
from impercept.segment.refine import RangeMemo, Refinement, refine_boundaries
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


def segment_log(
    result: EstimationResult, *, threads: int = 1
) -> tuple[tuple[Segment, ...], Refinement | None]:
    """The final segments of an estimated log and the refinement behind them (None when
    ``params.refine`` is false: the paper's on-line segmentation); with
    ``refinement.PHASE_CUTS`` the refined segments are cut at the contact phases' edges too
    (segment/phase_cuts.py; the refinement's own boundaries stay in ``Refinement``): the table is
    estimated once, from the last boundaries.

    threads: 2 lets the large compiled kernels (block factors, the placements' two sides) use
    a second thread (factor.RowBlocks); the same segments and numbers as 1, the default (as
    when several logs are analysed at once, one per core)."""
    if not result.params.refine:
        return segments_from_detections(result), None
    blocks = RowBlocks(result.p_m, result.f_N, result.du, result.p_r_m[0], threads)
    memo = RangeMemo(result, blocks)  # what the refinement computes, kept for the merge within contacts
    ref = refine_boundaries(result, blocks=blocks, memo=memo)
    bounds, t_det = ref.boundaries, ref.t_detected_s
    if result.params.refinement.PHASE_CUTS:  # no segment straddles a contact's onset or release
        bounds, t_det = phase_cut_boundaries(result, bounds, t_det, blocks=blocks, memo=memo)
    return segments_from_boundaries(result, bounds, t_det, blocks=blocks), ref
