"""What constrains each principal direction: free, soft, rigid, non-passive or unknown, from K and
its band; and the environment's stiffness along any direction (``along``)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from numpy.typing import NDArray

__all__ = ["UNKNOWN_BAND_FRACTION", "Direction", "along", "along_many", "k_env_band", "principal_directions"]

UNKNOWN_BAND_FRACTION = 0.5
"""A band wider than this fraction of Kv cannot tell free from rigid: the direction is unknown."""


@dataclasses.dataclass(frozen=True)
class Direction:
    """One principal direction of the symmetric part of K."""

    axis: NDArray[np.float64]
    """Unit vector (3,) in the base frame, sign chosen so its largest component is positive."""
    k_N_per_m: float
    """Apparent stiffness along it, v^T K v [N/m]."""
    band_N_per_m: float
    """Half-width of its band: sqrt(A (v^T S v) (v^T G_KK v)) [N/m]."""
    label: str
    """free (indistinguishable from 0), rigid (from Kv), soft (positive beyond its band and below
    Kv beyond it), non-passive (negative beyond its band: forces that are not an environment's,
    no k_env) or unknown (band too wide)."""
    k_env_N_per_m: float | None
    """For soft directions, the environment's own stiffness k Kv / (Kv - k) [N/m]."""

    def as_dict(self) -> dict[str, object]:
        """As written to report.json and results.mcap."""
        return {
            "axis": self.axis.tolist(),
            "k_N_per_m": self.k_N_per_m,
            "band_N_per_m": self.band_N_per_m,
            "label": self.label,
            "k_env_N_per_m": self.k_env_N_per_m,
        }


def principal_directions(
    theta_I: NDArray[np.float64],
    s_eff: NDArray[np.float64],
    g: NDArray[np.float64],
    *,
    kv: float,
    a_param: float,
) -> tuple[Direction, ...]:
    """Directions of the symmetric part of K inside the subspace the data determine, stiffest
    first, then the directions they do not determine (labelled unknown); each labelled from its band.

    theta_I (10, 3) with K[a, b] = theta_I[1 + b, a]; s_eff (3, 3) = S + S0^2 I; g (10, 10) = G.
    v^T K v = sum_ab v_a v_b K[a, b] is linear in Theta_I, and under Pi = S kron G its ellipsoid
    half-width is sqrt(A (v^T S v)(v^T G_KK v)). The determined subspace is spanned by the
    eigenvectors q of G_KK whose band sqrt(A (q^T S q) w_q) is at most UNKNOWN_BAND_FRACTION of
    Kv (of the largest |K| element without a virtual effector): where the tip never moved, K's
    column is a guess, and an eigenvector of sym(K) mixing it with a determined direction would
    carry the guess into that direction too. sym(K) is diagonalised within that subspace
    (P^T sym(K) P y = lambda y, v = P y).
    """
    k = theta_I[1:4, :].T
    if not np.all(np.isfinite(k)):
        return ()
    sym = 0.5 * (k + k.T)
    g_kk = 0.5 * (g[1:4, 1:4] + g[1:4, 1:4].T)
    scale = kv if math.isfinite(kv) else max(float(np.max(np.abs(k))), 1.0)
    w, q = np.linalg.eigh(g_kk)
    bands = np.sqrt(np.maximum(0.0, a_param * ((q.T @ s_eff) * q.T).sum(axis=1) * w))
    keep = bands <= UNKNOWN_BAND_FRACTION * scale
    if np.all(keep):  # the usual case: sym(K)'s own eigenvectors
        vals, vec = np.linalg.eigh(sym)
        ordered = vec[:, np.argsort(vals)[::-1]]
    else:
        p = q[:, keep]
        vals, y = np.linalg.eigh(p.T @ sym @ p)
        ordered = np.column_stack((p @ y[:, np.argsort(vals)[::-1]], q[:, ~keep]))
    ordered = ordered / np.linalg.norm(ordered, axis=0)
    flip = ordered[np.argmax(np.abs(ordered), axis=0), np.arange(ordered.shape[1])] < 0
    ordered[:, flip] *= -1.0
    return along_many(theta_I, s_eff, g, ordered, kv=kv, a_param=a_param)


def _label(k: float, band: float, kv: float) -> tuple[str, float | None]:
    scale = kv if math.isfinite(kv) else max(abs(k), 1.0)
    if band > UNKNOWN_BAND_FRACTION * scale:
        return "unknown", None
    if abs(k) <= band:
        return "free", None
    if k < -band:
        return "non-passive", None  # an environment stores energy: its stiffness is never negative
    if not math.isfinite(kv):
        return "soft", k  # no virtual effector: the apparent stiffness is the environment's
    if k >= kv - band:  # through the virtual effector nothing looks stiffer than Kv
        return "rigid", None
    return "soft", k * kv / (kv - k)


def along(
    theta_I: NDArray[np.float64],
    s_eff: NDArray[np.float64],
    g: NDArray[np.float64],
    v: NDArray[np.float64],
    *,
    kv: float,
    a_param: float,
) -> Direction:
    """The stiffness along the unit vector v (3,): k = v^T K v with its band
    sqrt(A (v^T S v)(v^T G_KK v)), labelled as ``principal_directions`` does; k_env for a soft
    one, the virtual effector removed, k Kv / (Kv - k)."""
    return along_many(theta_I, s_eff, g, v[:, None], kv=kv, a_param=a_param)[0]


def along_many(
    theta_I: NDArray[np.float64],
    s_eff: NDArray[np.float64],
    g: NDArray[np.float64],
    vecs: NDArray[np.float64],
    *,
    kv: float,
    a_param: float,
) -> tuple[Direction, ...]:
    """``along`` for each unit column of vecs (3, m), in one pass."""
    k = theta_I[1:4, :].T
    stiff = np.einsum("im,ij,jm->m", vecs, k, vecs)
    sv = np.einsum("im,ij,jm->m", vecs, s_eff, vecs)
    gv = np.einsum("im,ij,jm->m", vecs, g[1:4, 1:4], vecs)
    bands = np.sqrt(np.maximum(0.0, a_param * sv * gv))
    out = []
    for j in range(vecs.shape[1]):
        kj, bj = float(stiff[j]), float(bands[j])
        label, k_env = _label(kj, bj, kv) if math.isfinite(kj) else ("unknown", None)
        out.append(Direction(vecs[:, j], kj, bj, label, k_env))
    return tuple(out)


def k_env_band(k: float, band: float, kv: float) -> float:
    """Half-width of k_env = k Kv / (Kv - k) from k's band (first order: dk_env/dk = Kv^2 / (Kv - k)^2)."""
    if not math.isfinite(kv):
        return band
    return band * kv * kv / (kv - k) ** 2
