"""The segment table: each piece of the log under one constraint, and what that constraint was.

Per segment (``Segment``) the batch estimate over its samples, the on-line estimates at its end
and where their bands were narrowest, and the environment's stiffness where a user looks for it
(``EnvStiffness``; segments.csv columns in brackets):

- per axis, from the diagonal of K: k_aa = K_aa [``K_xx`` ...] and the environment's own
  k_env,aa = k Kv / (Kv - k) with its band [``k_env_xx_N_per_m``, ``k_env_xx_band_N_per_m``, ..];
- along the contact normal n [``normal_x`` .. ``normal_z``] (unit, signed like the mean force
  applied by the tip): the left eigenvector of K nearest the direction of the segment's mean
  force (segment/directions.py ``contact_normal``: friction tilts the mean force off the normal,
  and along the tilt the tangent's stick adds to the spring) where the stiffness along it is
  soft, else the mean force's direction: k_n = n^T K n with its band
  sqrt(A (n^T S n)(n^T G_KK n)) [``k_normal_N_per_m``, ``k_normal_band_N_per_m``] and k_env,n
  [``k_env_normal_N_per_m``, ``k_env_normal_band_N_per_m``];
- the principal directions of sym(K) [``dir1_..``], each labelled free / soft / rigid /
  non-passive / unknown (segment/directions.py).

A k_env is given only where its direction is "soft" (positive beyond its band, below Kv beyond
it); rigid gives inf, free / non-passive / unknown give none (empty). k_env's band is first order:
band Kv^2 / (Kv - k)^2. Grouping segments into contact phases should use ``k_env_normal`` with
its band (and ``normal``), not a principal direction (tilted by friction).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from numpy.typing import NDArray

from impercept.estimate.kernel import MIN_MOVING
from impercept.estimate.result import EstimationResult
from impercept.segment.batch import BatchEstimate, batch_estimate
from impercept.segment.directions import (
    Direction,
    along_many,
    contact_normal,
    k_env_band,
    k_env_from_apparent,
    principal_directions,
)
from impercept.segment.factor import RowBlocks

__all__ = [
    "EnvStiffness",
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
class EnvStiffness:
    """The environment's stiffness of one segment per axis and along its contact normal (module doc)."""

    k_env_axes: tuple[float | None, float | None, float | None]
    """k_env of K_xx, K_yy, K_zz [N/m] (None unless soft; inf: rigid)."""
    k_env_axes_band: tuple[float | None, float | None, float | None]
    axis_labels: tuple[str, str, str]
    normal: NDArray[np.float64] | None
    """(3,) unit contact normal (module doc): where soft, the left eigenvector of K nearest the
    mean force, else the mean force's direction; None without force."""
    normal_dir: Direction | None
    """k_normal, its band, label and k_env along ``normal``."""
    k_env_normal_band: float | None


def _env(k: float, band: float, label: str, kv: float) -> tuple[float | None, float | None]:
    if label == "soft":
        return k_env_from_apparent(k, kv), k_env_band(k, band, kv)
    if label == "rigid":
        return math.inf, None
    return None, None


def env_stiffness(
    batch: BatchEstimate, mean_force_N: NDArray[np.float64], *, kv: float, a_param: float
) -> EnvStiffness:
    """``EnvStiffness`` of a batch estimate and its segment's mean force (3,) [N]."""
    norm = float(np.linalg.norm(mean_force_N))
    normal = mean_force_N / norm if norm > 0 and math.isfinite(norm) else None
    eigen = None if normal is None else contact_normal(batch.theta_I, normal)
    vecs = np.column_stack([np.eye(3), *(v for v in (normal, eigen) if v is not None)])
    dirs = along_many(batch.theta_I, batch.s_eff, batch.g, vecs, kv=kv, a_param=a_param)
    axes = dirs[:3]
    nd = None if normal is None else dirs[3]
    if eigen is not None and dirs[4].label == "soft":  # the normal behind friction's tilt
        normal, nd = eigen, dirs[4]
    envs = [_env(d.k_N_per_m, d.band_N_per_m, d.label, kv) for d in axes]
    ne = (None, None) if nd is None else _env(nd.k_N_per_m, nd.band_N_per_m, nd.label, kv)
    return EnvStiffness(
        k_env_axes=(envs[0][0], envs[1][0], envs[2][0]),
        k_env_axes_band=(envs[0][1], envs[1][1], envs[2][1]),
        axis_labels=(axes[0].label, axes[1].label, axes[2].label),
        normal=normal,
        normal_dir=nd,
        k_env_normal_band=ne[1],
    )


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
    env: EnvStiffness | None = None
    """The environment's stiffness per axis and along the contact normal (module doc)."""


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


def band_widths(result: EstimationResult) -> NDArray[np.float64]:
    """The sum of the 9 stiffness bands of every kept row (rows,): ``_online``'s measure (each
    row's 9 values are contiguous, so numpy sums them the same way whether the rows are
    gathered first or not: the same numbers, made once per table)."""
    width: NDArray[np.float64] = np.sum(result.band[:, 1:4, :], axis=(1, 2))
    return width


def _online(
    result: EstimationResult, k0: int, k1: int, widths: NDArray[np.float64] | None = None
) -> tuple[OnlineEstimate | None, OnlineEstimate | None]:
    """(last valid, narrowest-K-band valid) on-line estimates among the kept rows in k0 .. k1
    (``widths``: ``band_widths(result)``, if made)."""
    if result.rows is None:  # every sample kept: row j is sample j
        lo, hi = k0, k1 + 1
        inside = lo + np.flatnonzero(result.valid[lo:hi])
        rows = None
    else:
        rows = result.rows
        lo, hi = (int(j) for j in np.searchsorted(rows, [k0, k1 + 1]))
        inside = lo + np.flatnonzero(result.valid[rows[lo:hi]])
    if inside.size == 0:
        return None, None
    width = np.sum(result.band[inside, 1:4, :], axis=(1, 2)) if widths is None else widths[inside]

    def at(j: int) -> OnlineEstimate:
        k = j if rows is None else int(rows[j])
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
    widths = band_widths(result)
    out = []
    for i, (k0, k1) in enumerate(zip(starts, ends, strict=True)):
        t_det = None
        if i < len(bounds) and t_detected_s is not None and np.isfinite(t_detected_s[i]):
            t_det = float(t_detected_s[i])
        end, best = _online(result, k0, k1, widths)
        a, b = _inner(result.du, k0, k1 + 1, prm.U * BATCH_MARGIN_U)
        a = max(a, k0 + 2)  # rows k0, k0+1 would reach back across the boundary
        u, n_rows = blocks.factor(a, b)
        batch = batch_estimate(u, n_rows, period_s=result.period_s, p0_m=p0, a_param=prm.A, s0_N=prm.S0)
        dirs = (
            ()
            if batch is None
            else principal_directions(batch.theta_I, batch.s_eff, batch.g, kv=prm.Kv, a_param=prm.A)
        )
        env = (
            None
            if batch is None
            else env_stiffness(batch, np.mean(result.f_N[a:b], axis=0), kv=prm.Kv, a_param=prm.A)
        )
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
                env=env,
            )
        )
    return tuple(out)
