"""What tells two neighbouring segments apart: their stiffness, and the force at their boundary.

Pure functions on two BatchEstimates (segment/batch.py), used by the refinement's merging
(segment/refine.py). A boundary stays when either measure exceeds 1:

- ``stiffness_contrast``: along some principal direction the stiffness differs by more than
  both sides' standard errors AND the environment's own stiffness changes by more than
  ``RELATIVE_CHANGE`` (a contact gained or lost, a spring bottoming out);
- ``force_jump`` / (``FORCE_JUMP`` x the log's force scale): the two models disagree about
  the force at the boundary itself (a contact pressed at constant force changes the force
  offset c, not the stiffness).

A side's standard error grows with how far its fit is from a passive environment
(``passivity_defect``): an environment stores energy, so its stiffness is positive
semi-definite; a clearly negative principal stiffness is the signature of forces that are not
the environment's (a hand modulating its push stroke by stroke, Coulomb friction along a
curved stroke, which is collinear with position on an ellipse), and the fitted K is then
not known better than that.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from impercept.segment.batch import BatchEstimate

__all__ = [
    "FORCE_JUMP",
    "MOTION_POWER",
    "PASSIVITY",
    "RELATIVE_CHANGE",
    "boundary_contrast",
    "boundary_state",
    "force_jump",
    "force_scale",
    "passivity_defect",
    "stiffness_contrast",
]

RELATIVE_CHANGE = 0.5
"""A different constraint changes the environment's stiffness along some direction by more
than this fraction of the stiffer value (free -> soft and soft -> rigid: 1)."""
MOTION_POWER = 1.0
"""The significance of a stiffness difference counts each segment's motion (forgetting-scale
distance, in half-lives) as that many independent windows: SE = band / sqrt(motion)."""
PASSIVITY = 2.0
"""A side's standard error is at least this many times its passivity defect. Chosen on the
suite and on six real demonstrations (contact edges labelled from the force, 0.5 s; README):
false boundaries / edges found / suite F1 (weighing machine, mousepad-sponge): 0: 78 / 14 of 24 /
0.990, 0.968; 1: 67 / 15 / 0.990, 0.968; 2: 46 / 13 / 0.990, 0.962; 3 and 4 lose edges (10 and 9
of 24) for few fewer false boundaries (44, 38)."""
FORCE_JUMP = 0.3
"""Two models that disagree about the force at their boundary by more than this fraction of the
log's force scale (``force_scale``) are different constraints. Chosen on the suite: it keeps
sponge contacts whose stiffness is barely seen (with two merge rounds, mousepad-sponge F1 0.945
without it, 0.962 with it; 0.2 and 0.5 did no better), while a spring cut anywhere gives two
models that agree at the cut."""
FORCE_SCALE_PERCENTILE = 98.0
"""The log's force scale: this percentile of |f - median f| over its samples [N]."""


def _k_env(k: float, kv: float) -> float:
    """The environment's own stiffness behind an apparent one seen through Kv (inf: rigid)."""
    if not math.isfinite(kv):
        return k
    if k >= kv:
        return math.inf
    return k * kv / (kv - k) if k > 0 else k


def _relative(k1: float, k2: float) -> float:
    """|k1 - k2| / max(|k1|, |k2|) of two environment stiffnesses (inf: rigid)."""
    if math.isinf(k1) and math.isinf(k2):
        return 0.0
    if math.isinf(k1) or math.isinf(k2):
        return 1.0
    top = max(abs(k1), abs(k2))
    return abs(k1 - k2) / top if top > 0 else 0.0


def _band(est: BatchEstimate, rows: slice, v: NDArray[np.float64], a_param: float) -> float:
    """Half-width sqrt(A (v^T S v)(v^T G_rows v)) of v^T X v for X = K (rows 1:4) or B (4:7)."""
    return math.sqrt(max(0.0, a_param * float(v @ est.s_eff @ v) * float(v @ est.g[rows, rows] @ v)))


def passivity_defect(est: BatchEstimate, a_param: float) -> float:
    """How far the softest principal stiffness of sym(K) lies below zero beyond its band [N/m].

    0 for any fit consistent with a passive spring (K positive semi-definite within its
    uncertainty); max(0, -lambda_min - band(v_min)) otherwise.
    """
    k = est.theta_I[1:4, :].T
    lam, vec = np.linalg.eigh(0.5 * (k + k.T))
    return max(0.0, -float(lam[0]) - _band(est, slice(1, 4), vec[:, 0], a_param))


def stiffness_contrast(
    a: BatchEstimate,
    b: BatchEstimate,
    a_param: float,
    kv: float,
    motion_a: float = 1.0,
    motion_b: float = 1.0,
) -> float:
    """How clearly two estimates differ in stiffness: > 1 means a different constraint.

    Along each principal direction v of either estimate's sym(K), the apparent stiffnesses
    k_i = v^T K_i v (bands b_i, segment/directions.py) must differ by more than both standard
    errors together, se_i = max(b_i / sqrt(motion_i), PASSIVITY * defect_i), AND the
    environment's own stiffnesses k_env = k Kv / (Kv - k) by more than ``RELATIVE_CHANGE`` of
    the stiffer: a contact gained or lost, a spring bottoming out, change the environment's
    stiffness several-fold (a rigid stop is infinitely stiff), while a hand changing its grip,
    or friction changing sign with the stroke, moves K by less than its own spread. Returns
    the max over v of min(|dk| / (se_1 + se_2), relative change of k_env / RELATIVE_CHANGE).
    """
    out = 0.0
    ka, kb = a.theta_I[1:4, :].T, b.theta_I[1:4, :].T
    if not (np.all(np.isfinite(ka)) and np.all(np.isfinite(kb))):
        return math.inf
    floor_a = PASSIVITY * passivity_defect(a, a_param)
    floor_b = PASSIVITY * passivity_defect(b, a_param)
    axes = [np.linalg.eigh(0.5 * (k + k.T))[1] for k in (ka, kb)]
    for v in np.concatenate(axes, axis=1).T:
        k1, k2 = float(v @ ka @ v), float(v @ kb @ v)
        b1, b2 = _band(a, slice(1, 4), v, a_param), _band(b, slice(1, 4), v, a_param)
        se1 = max(b1 / max(motion_a, 1.0) ** (MOTION_POWER / 2), floor_a)
        se2 = max(b2 / max(motion_b, 1.0) ** (MOTION_POWER / 2), floor_b)
        significance = abs(k1 - k2) / max(se1 + se2, 1e-300)
        # a value within its band of Kv is rigid; within its band of 0, free
        e1 = _k_env(k1 + b1 if k1 >= kv - b1 else k1, kv)
        e2 = _k_env(k2 + b2 if k2 >= kv - b2 else k2, kv)
        out = max(out, min(significance, _relative(e1, e2) / RELATIVE_CHANGE))
    return out


def boundary_contrast(
    a: BatchEstimate,
    b: BatchEstimate,
    a_param: float,
    kv: float,
    motion: tuple[float, float],
    x: NDArray[np.float64],
    scale_N: float,
) -> float:
    """> 1: a and b are different constraints. The larger of ``stiffness_contrast`` (motion:
    each side's forgetting distance, in half-lives) and the force jump at the boundary state
    x (10,) (``boundary_state``) over FORCE_JUMP x the log's force scale [N]."""
    out = stiffness_contrast(a, b, a_param, kv, *motion)
    if scale_N > 0 and FORCE_JUMP > 0:
        out = max(out, force_jump(a, b, x) / (FORCE_JUMP * scale_N))
    return out


def boundary_state(p_m: NDArray[np.float64], period_s: float, k: int) -> NDArray[np.float64]:
    """x (10,) = [1, p, v, a] at sample k (k >= 2) from the virtual positions p_m (N, 3) [m],
    as the regressors see it (eq. (8)-(13)): Theta_I^T x is a model's force there [N]."""
    t = period_s
    q0, q1, q2 = p_m[k], p_m[k - 1], p_m[k - 2]
    p, v, a = 0.25 * (q0 + q2) + 0.5 * q1, (q0 - q2) / (2.0 * t), (q0 - 2.0 * q1 + q2) / t**2
    return np.concatenate(([1.0], p, v, a))


def force_jump(a: BatchEstimate, b: BatchEstimate, x: NDArray[np.float64]) -> float:
    """|Theta_a^T x - Theta_b^T x|: how much two models disagree about the force in state x [N]."""
    return float(np.linalg.norm(x @ a.theta_I - x @ b.theta_I))


def force_scale(f_N: NDArray[np.float64]) -> float:
    """The log's force scale: the FORCE_SCALE_PERCENTILE of |f - median f| over (N, 3) forces [N]
    (at most 10^6 samples of it, evenly spaced)."""
    step = max(1, f_N.shape[0] // 1_000_000)
    f = f_N[::step]
    dev = np.linalg.norm(f - np.median(f, axis=0), axis=1)
    return float(np.percentile(dev, FORCE_SCALE_PERCENTILE)) if dev.size else 0.0
