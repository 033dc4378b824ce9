"""Segments of a log between the paper's detected changes, with the estimate of each."""

from __future__ import annotations

import dataclasses

import numpy as np
from numpy.typing import NDArray

from impercept.estimate.result import EstimationResult

__all__ = ["Segment", "segment_label", "segments_from_detections"]


@dataclasses.dataclass(frozen=True)
class Segment:
    """One piece of the log under one constraint: samples k_start .. k_end (inclusive).

    The estimate reported is the last valid one of the estimator's run for this segment (between
    the reset that started it and the change that ends it); NaN where there is none.
    """

    label: str
    k_start: int
    k_end: int
    t_start_s: float
    t_end_s: float
    t_detected_s: float | None
    """When the change ending this segment was detected; None for the last segment."""
    k_estimate: int | None
    t_estimate_s: float | None
    """Sample and time of the reported estimate; None where the segment has no valid estimate."""
    theta_I: NDArray[np.float64]
    """(10, 3) Theta_I of the reported estimate (base frame)."""
    band: NDArray[np.float64]
    """(10, 3) its bands."""
    n_samples: int
    motion: float
    """Sum of du over the segment: how much forgetting-scale motion the estimate rests on."""


def segment_label(i: int) -> str:
    """A, B, ..., Z, AA, AB, ... as on the paper's figures."""
    label = ""
    i += 1
    while i > 0:
        i, rem = divmod(i - 1, 26)
        label = chr(ord("A") + rem) + label
    return label


def segments_from_detections(result: EstimationResult) -> tuple[Segment, ...]:
    """Cut the log at each kappa(k_c); segment i ends at the i-th change instant."""
    n = result.n_samples
    det = result.detections
    starts = [0, *det.kappa.tolist()]
    ends = [*det.kappa.tolist(), n - 1]
    runs_from = [0, *det.k_c.tolist()]  # the estimator restarts at each k_c
    out = []
    for i, (k0, k1) in enumerate(zip(starts, ends, strict=True)):
        lo = runs_from[i]
        valid = np.flatnonzero(result.valid[lo : k1 + 1])
        k_est = int(lo + valid[-1]) if valid.size else None
        theta = result.theta_I[k_est] if k_est is not None else np.full((10, 3), np.nan)
        band = result.band[k_est] if k_est is not None else np.full((10, 3), np.nan)
        out.append(
            Segment(
                label=segment_label(i),
                k_start=int(k0),
                k_end=int(k1),
                t_start_s=float(result.time_s[k0]),
                t_end_s=float(result.time_s[k1]),
                t_detected_s=float(det.t_detected_s[i]) if i < len(det) else None,
                k_estimate=k_est,
                t_estimate_s=None if k_est is None else float(result.time_s[k_est]),
                theta_I=theta.copy(),
                band=band.copy(),
                n_samples=int(k1 - k0 + 1),
                motion=float(np.sum(result.du[k0 : k1 + 1])),
            )
        )
    return tuple(out)
