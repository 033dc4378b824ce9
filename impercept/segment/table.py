"""The segment table: each piece of the log under one constraint, and what that constraint was."""

from __future__ import annotations

import dataclasses

import numpy as np
from numpy.typing import NDArray

from impercept.estimate.kernel import MIN_MOVING
from impercept.estimate.result import EstimationResult
from impercept.segment.batch import BatchEstimate, batch_estimate
from impercept.segment.directions import Direction, principal_directions
from impercept.segment.factor import RowBlocks

__all__ = [
    "OnlineEstimate",
    "Segment",
    "segment_label",
    "segments_from_boundaries",
    "segments_from_detections",
]


@dataclasses.dataclass(frozen=True)
class OnlineEstimate:
    """The on-line estimate at one instant: Theta_I (10, 3) and its bands (10, 3)."""

    k: int
    t_s: float
    theta_I: NDArray[np.float64]
    band: NDArray[np.float64]


@dataclasses.dataclass(frozen=True)
class Segment:
    """Samples k_start .. k_end (inclusive) between two change instants kappa(k_c)."""

    label: str
    k_start: int
    k_end: int
    t_start_s: float
    t_end_s: float
    t_detected_s: float | None
    """When the change ending this segment was detected; None for the last segment."""
    n_samples: int
    motion: float
    """Sum of du over the segment: how much forgetting-scale motion its estimates rest on."""
    end: OnlineEstimate | None
    """The last valid on-line estimate in the segment (among the rows kept, see ``every``)."""
    best: OnlineEstimate | None
    """The valid on-line estimate in the segment with the narrowest stiffness bands (sum of 9)."""
    batch: BatchEstimate | None
    """Equal-weight estimate over all the segment's moving samples."""
    directions: tuple[Direction, ...]
    """Principal directions of the batch K, stiffest first."""


def segment_label(i: int) -> str:
    """A, B, ..., Z, AA, AB, ... as on the paper's figures."""
    label = ""
    i += 1
    while i > 0:
        i, rem = divmod(i - 1, 26)
        label = chr(ord("A") + rem) + label
    return label


BATCH_MARGIN_U = 0.2
"""The batch leaves out samples within this fraction of U (forgetting scale) of each boundary:
there the placement of a change is uncertain by a few tens of ms and contacts ring. On the
simulated weighing machine this brings the spring's k_env from within 7% to within 1% of 312 N/m."""


def _inner(du: NDArray[np.float64], k0: int, k1: int, margin: float) -> tuple[int, int]:
    """k0 .. k1 shrunk by ``margin`` of forgetting distance at both ends (samples k0 .. k1-1),
    unless too few moving samples would remain."""
    cu = np.cumsum(du[k0:k1])
    if cu.size == 0:
        return k0, k1
    a = k0 + int(np.searchsorted(cu, margin, side="right"))
    b = k0 + int(np.searchsorted(cu, cu[-1] - margin, side="left"))
    if b - a < 2 * MIN_MOVING or np.count_nonzero(du[a:b]) < 2 * MIN_MOVING:
        return k0, k1
    return a, b


def _online(
    result: EstimationResult, k0: int, k1: int
) -> tuple[OnlineEstimate | None, OnlineEstimate | None]:
    """(last valid, narrowest-K-band valid) on-line estimates among the kept rows in k0 .. k1."""
    rows = result.sample_rows
    lo, hi = np.searchsorted(rows, [k0, k1 + 1])
    inside = np.arange(lo, hi)
    inside = inside[result.valid[rows[inside]]]
    if inside.size == 0:
        return None, None
    width = np.sum(result.band[inside, 1:4, :], axis=(1, 2))

    def at(j: int) -> OnlineEstimate:
        k = int(rows[j])
        return OnlineEstimate(k, float(result.time_s[k]), result.theta_I[j].copy(), result.band[j].copy())

    return at(int(inside[-1])), at(int(inside[np.argmin(width)]))


def segments_from_detections(result: EstimationResult) -> tuple[Segment, ...]:
    """The paper's segmentation: cut the log at each on-line change instant kappa(k_c)."""
    det = result.detections
    return segments_from_boundaries(result, det.kappa, det.t_detected_s)


def segments_from_boundaries(
    result: EstimationResult,
    boundaries: NDArray[np.int64],
    t_detected_s: NDArray[np.float64] | None = None,
    *,
    blocks: RowBlocks | None = None,
) -> tuple[Segment, ...]:
    """Cut the log at sample indices ``boundaries`` (B,), sorted; segment i runs from
    boundaries[i-1] (0 for the first) to boundaries[i] (the last sample for the last), both
    included as on the paper's figures. t_detected_s (B,): when the change ending each segment
    was detected (NaN: it was not, on-line)."""
    n = result.n_samples
    blocks = blocks or RowBlocks(result.p_m, result.f_N, result.du, result.p_r_m[0])
    bounds = [int(b) for b in boundaries]
    starts = [0, *bounds]
    ends = [*bounds, n - 1]
    prm = result.params
    p0 = result.p_r_m[0]
    out = []
    for i, (k0, k1) in enumerate(zip(starts, ends, strict=True)):
        end, best = _online(result, k0, k1)
        a, b = _inner(result.du, k0, k1 + 1, prm.U * BATCH_MARGIN_U)
        a = max(a, k0 + 2)  # rows k0, k0+1 would reach back across the boundary
        u, n_rows = blocks.factor(a, b)
        batch = batch_estimate(u, n_rows, period_s=result.period_s, p0_m=p0, a_param=prm.A, s0_N=prm.S0)
        dirs = (
            ()
            if batch is None
            else principal_directions(batch.theta_I, batch.s_eff, batch.g, kv=prm.Kv, a_param=prm.A)
        )
        t_det = None
        if i < len(bounds) and t_detected_s is not None and np.isfinite(t_detected_s[i]):
            t_det = float(t_detected_s[i])
        out.append(
            Segment(
                label=segment_label(i),
                k_start=int(k0),
                k_end=int(k1),
                t_start_s=float(result.time_s[k0]),
                t_end_s=float(result.time_s[k1]),
                t_detected_s=t_det,
                n_samples=int(k1 - k0 + 1),
                motion=float(np.sum(result.du[k0 : k1 + 1])),
                end=end,
                best=best,
                batch=batch,
                directions=dirs,
            )
        )
    return tuple(out)
