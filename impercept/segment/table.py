"""The segment table: each piece of the log under one constraint, and what that constraint was."""

from __future__ import annotations

import dataclasses

import numpy as np
from numpy.typing import NDArray

from impercept.estimate.kernel import MIN_MOVING
from impercept.estimate.regressors import regressors
from impercept.estimate.result import EstimationResult
from impercept.segment.batch import BatchEstimate, batch_estimate
from impercept.segment.directions import Direction, principal_directions

__all__ = ["OnlineEstimate", "Segment", "segment_label", "segments_from_detections"]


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
    """The last valid on-line estimate of the estimator's run for this segment."""
    best: OnlineEstimate | None
    """The on-line estimate of that run with the narrowest stiffness bands (sum of the 9)."""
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


def _batch_rows(du: NDArray[np.float64], k0: int, k1: int, margin: float) -> NDArray[np.int64]:
    """Moving samples of k0+2 .. k1 more than ``margin`` of forgetting scale from both ends."""
    rows = np.arange(max(k0 + 2, 2), k1 + 1)
    if rows.size == 0:
        return rows
    from_start = np.cumsum(du[rows])
    to_end = np.cumsum(du[rows][::-1])[::-1]
    inner = rows[(from_start > margin) & (to_end > margin) & (du[rows] > 0)]
    moving = rows[du[rows] > 0]
    return inner if inner.size >= 2 * MIN_MOVING else moving


def _online(result: EstimationResult, k: int) -> OnlineEstimate:
    return OnlineEstimate(k, float(result.time_s[k]), result.theta_I[k].copy(), result.band[k].copy())


def segments_from_detections(result: EstimationResult) -> tuple[Segment, ...]:
    """Cut the log at each kappa(k_c); segment i ends at the i-th change instant."""
    n = result.n_samples
    det = result.detections
    starts = [0, *det.kappa.tolist()]
    ends = [*det.kappa.tolist(), n - 1]
    runs_from = [0, *det.k_c.tolist()]  # the estimator restarts at each k_c
    psi, phi = regressors(result.p_r_m, result.p_m - result.p_r_m, result.f_N, result.p_r_m[0])
    prm = result.params
    out = []
    for i, (k0, k1) in enumerate(zip(starts, ends, strict=True)):
        lo = runs_from[i]
        valid = lo + np.flatnonzero(result.valid[lo : k1 + 1])
        end = _online(result, int(valid[-1])) if valid.size else None
        best = None
        if valid.size:
            width = np.sum(result.band[valid, 1:4, :], axis=(1, 2))
            best = _online(result, int(valid[np.argmin(width)]))
        rows = _batch_rows(result.du, k0, k1, prm.U * BATCH_MARGIN_U)
        batch = batch_estimate(
            psi[rows], phi[rows], period_s=result.period_s, p0_m=result.p_r_m[0], a_param=prm.A, s0_N=prm.S0
        )
        dirs = (
            ()
            if batch is None
            else principal_directions(batch.theta_I, batch.s_eff, batch.g, kv=prm.Kv, a_param=prm.A)
        )
        out.append(
            Segment(
                label=segment_label(i),
                k_start=int(k0),
                k_end=int(k1),
                t_start_s=float(result.time_s[k0]),
                t_end_s=float(result.time_s[k1]),
                t_detected_s=float(det.t_detected_s[i]) if i < len(det) else None,
                n_samples=int(k1 - k0 + 1),
                motion=float(np.sum(result.du[k0 : k1 + 1])),
                end=end,
                best=best,
                batch=batch,
                directions=dirs,
            )
        )
    return tuple(out)
