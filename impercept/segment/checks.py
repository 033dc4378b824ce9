"""Checks of a finished segmentation that say what the user should look at: a force whose sign
looks reversed, a force sensor that was not zeroed. They never change a number; each returns
warnings (one line each) for report.json and stderr.

A reversed force (the reaction on the tool where ALGORITHM.md wants the force the tip applies)
makes every contact look like a negative spring: pushing into a surface, the force measured
grows against the motion. Along the segment's direction of motion d (the principal axis of the
tip's positions there), the apparent stiffness and its band are

    k_d = d^T K d,   band_d = sqrt(A (d^T S d)(d^T G_KK d))     (as in directions.py)

and a contact segment (one whose K is told from zero in some direction) with k_d < -band_d is
"negative beyond its band along the motion". When most contact segments are, the force is most
likely reversed. A force sensor not zeroed shows as a force that stays away from zero while the
tip moves freely (every direction labelled free).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from impercept.segment.table import Segment

__all__ = ["CheckParams", "check_segments", "force_offset", "force_reversed"]


@dataclasses.dataclass(frozen=True)
class CheckParams:
    """When the checks speak up."""

    reversed_share: float = 0.5
    """A reversed force is reported when more than this share of the contact segments are
    negative beyond their band along the motion ..."""
    reversed_min: int = 2
    """... and at least this many."""
    offset_N: float = 0.5
    """A free-motion force whose mean exceeds this [N] ..."""
    offset_noise: float = 3.0
    """... and this many standard deviations of the force there, is reported as an offset."""


def _motion_axis(p: NDArray[np.float64]) -> NDArray[np.float64] | None:
    """The principal axis (3,) of positions (n, 3): the direction the tip moved most in."""
    if p.shape[0] < 3:
        return None
    d = p - p.mean(axis=0)
    vals, vecs = np.linalg.eigh(d.T @ d)
    if not vals[-1] > 0.0:
        return None
    axis: NDArray[np.float64] = vecs[:, -1]
    return axis


def _along(seg: Segment, d: NDArray[np.float64], a_param: float) -> tuple[float, float] | None:
    """(k_d, band_d) of the segment's batch K along d; None without a batch estimate."""
    b = seg.batch
    if b is None:
        return None
    k = b.theta_I[1:4, :].T  # K[a, b] = theta_I[1 + b, a]
    if not np.all(np.isfinite(k)):
        return None
    k_d = float(d @ k @ d)
    band = math.sqrt(max(0.0, a_param * float(d @ b.s_eff @ d) * float(d @ b.g[1:4, 1:4] @ d)))
    return k_d, band


def _is_contact(seg: Segment) -> bool:
    return any(x.label in ("soft", "rigid") or abs(x.k_N_per_m) > x.band_N_per_m for x in seg.directions)


def force_reversed(
    segments: Sequence[Segment], p_r_m: NDArray[np.float64], a_param: float, params: CheckParams | None = None
) -> list[str]:
    """A warning when most contact segments push back against the motion (K negative beyond
    its band along the direction of motion), as a reversed force sign makes them."""
    cfg = params or CheckParams()
    contact, negative = [], []
    for seg in segments:
        if not _is_contact(seg):
            continue
        d = _motion_axis(p_r_m[seg.k_start : seg.k_end + 1])
        along = _along(seg, d, a_param) if d is not None else None
        if along is None:
            continue
        contact.append(seg.label)
        if along[0] < -along[1]:
            negative.append(seg.label)
    if len(negative) < cfg.reversed_min or len(negative) <= cfg.reversed_share * len(contact):
        return []
    names = ", ".join(negative[:8]) + (", ..." if len(negative) > 8 else "")
    return [
        f"the force looks reversed: in {len(negative)} of {len(contact)} contact segments ({names}) the "
        "stiffness along the motion is negative beyond its band (pushing in, the force falls); "
        "impercept wants the force the tip applies to the environment, and a sensor measures the "
        "reaction on the tool: check the sign (ROS: [ros] force_sign = 1 or -1; CSV: [csv.scale] "
        "fx_N = -1, fy_N = -1, fz_N = -1)"
    ]


def force_offset(
    segments: Sequence[Segment], f_N: NDArray[np.float64], params: CheckParams | None = None
) -> list[str]:
    """A warning when the force stays away from zero in free motion (no direction constrained:
    each free, or unknown where the motion did not explore it, and at least one free)."""
    cfg = params or CheckParams()
    free = [
        s for s in segments
        if any(x.label == "free" for x in s.directions)
        and all(x.label in ("free", "unknown") for x in s.directions)
    ]  # fmt: skip
    if not free:
        return []
    rows = np.concatenate([np.arange(s.k_start, s.k_end + 1) for s in free])
    f = f_N[rows]
    mean = f.mean(axis=0)
    spread = float(np.sqrt(np.mean(np.sum((f - mean) ** 2, axis=1))))
    size = float(np.linalg.norm(mean))
    if size <= cfg.offset_N or size <= cfg.offset_noise * spread:
        return []
    fx, fy, fz = mean.tolist()
    labels = ", ".join(s.label for s in free[:8]) + (", ..." if len(free) > 8 else "")
    return [
        f"the force sensor looks not zeroed: in free motion (segments {labels}) the force averages "
        f"({fx:.3g}, {fy:.3g}, {fz:.3g}) N, {size:.3g} N against a spread of {spread:.2g} N; the offset "
        "goes into c, not K, but check the sensor's zero (tare it before recording)"
    ]


def check_segments(
    segments: Sequence[Segment],
    p_r_m: NDArray[np.float64],
    f_N: NDArray[np.float64],
    a_param: float,
    params: CheckParams | None = None,
) -> list[str]:
    """Every check's warnings, in order."""
    return [*force_reversed(segments, p_r_m, a_param, params), *force_offset(segments, f_N, params)]
