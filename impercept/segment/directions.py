"""What constrains each principal direction: free, soft, rigid, non-passive or unknown, from K and
its band; and the environment's stiffness along any direction (``along``)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from numpy.typing import NDArray

from impercept.segment.left_normal import stiffest_left_normal
from impercept.segment.symmetric_eigh import sym_eigh

__all__ = [
    "MAX_FRICTION_ANGLE_DEG",
    "UNKNOWN_BAND_FRACTION",
    "Direction",
    "along",
    "along_many",
    "contact_normal",
    "k_env_band",
    "k_env_from_apparent",
    "principal_directions",
]

UNKNOWN_BAND_FRACTION = 0.5
"""A band wider than this fraction of Kv cannot tell free from rigid: the direction is unknown."""

MAX_FRICTION_ANGLE_DEG = 45.0
"""The contact normal is looked for within this angle of the mean force: friction tilts the
force off the normal by atan(f_t / f_n) <= atan(mu), and mu <= 1 (``contact_normal``)."""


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
    w, q = sym_eigh(g_kk)  # np.linalg.eigh, the same bits
    bands = np.sqrt(np.maximum(0.0, a_param * ((q.T @ s_eff) * q.T).sum(axis=1) * w))
    keep = bands <= UNKNOWN_BAND_FRACTION * scale
    if np.all(keep):  # the usual case: sym(K)'s own eigenvectors
        vals, vec = sym_eigh(sym)
        ordered = vec[:, np.argsort(vals)[::-1]]
    else:
        p = q[:, keep]
        vals, y = sym_eigh(p.T @ sym @ p)
        ordered = np.column_stack((p @ y[:, np.argsort(vals)[::-1]], q[:, ~keep]))
    ordered = ordered / np.linalg.norm(ordered, axis=0)
    ordered[:, _flips(ordered)] *= -1.0
    return along_many(theta_I, s_eff, g, ordered, kv=kv, a_param=a_param)


def _flips(ordered: NDArray[np.float64]) -> list[bool]:
    """Whether each column's largest |component| (the first of equal ones) is negative:
    ``ordered[np.argmax(np.abs(ordered), axis=0), cols] < 0``, in plain floats (exact
    comparisons; numpy itself where a NaN would make argmax pick it)."""
    cols = ordered.T.tolist()
    if any(math.isnan(x) for c in cols for x in c):
        picked = ordered[np.argmax(np.abs(ordered), axis=0), np.arange(ordered.shape[1])] < 0
        return [bool(x) for x in picked]
    out = []
    for c in cols:
        best = 0
        for i in range(1, len(c)):
            if abs(c[i]) > abs(c[best]):
                best = i
        out.append(c[best] < 0)
    return out


def _label(k: float, band: float, kv: float) -> tuple[str, float | None]:
    scale = kv if math.isfinite(kv) else max(abs(k), 1.0)
    if band > UNKNOWN_BAND_FRACTION * scale:
        return "unknown", None
    if abs(k) <= band:
        return "free", None
    if k < -band:
        return "non-passive", None  # an environment stores energy: its stiffness is never negative
    if math.isfinite(kv) and k >= kv - band:  # through the virtual effector nothing looks stiffer than Kv
        return "rigid", None
    return "soft", k_env_from_apparent(k, kv)  # Kv = inf: the apparent stiffness is the environment's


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


def k_env_from_apparent(k: float, kv: float) -> float:
    """The environment's own stiffness k_env behind the apparent k seen through the virtual
    effector: springs in series, k = k_env Kv / (k_env + Kv), so k_env = k Kv / (Kv - k)
    (ALGORITHM.md); inf at or beyond Kv (rigid); k itself without a virtual effector (Kv = inf)
    and where k <= 0 (no environment's stiffness: passed on as it is). The one formula of the
    segment table, the phases and the bench; contrast.py's numba-compiled ``_k_env`` is its twin
    (a copy kept in that file so numba's cache, which watches one file, never goes stale;
    tests/test_k_env.py holds the two equal)."""
    if not math.isfinite(kv):
        return k
    if k >= kv:
        return math.inf
    return k * kv / (kv - k) if k > 0 else k


def k_env_band(k: float, band: float, kv: float) -> float:
    """Half-width of k_env = k Kv / (Kv - k) from k's band (first order: dk_env/dk = Kv^2 / (Kv - k)^2);
    inf at or beyond Kv; the band itself without a virtual effector."""
    if not math.isfinite(kv):
        return band
    if k >= kv:
        return math.inf
    return band * kv * kv / (kv - k) ** 2


def contact_normal(
    theta_I: NDArray[np.float64], mean_force_N: NDArray[np.float64], *, stiffest: bool = False
) -> NDArray[np.float64] | None:
    """The contact normal n (3,): the left eigenvector of K (n^T K = k_n n^T) nearest the
    direction of the mean force, within MAX_FRICTION_ANGLE_DEG of it, signed like it; None if K
    is not finite, there is no force, or no real left eigenvector lies that close.
    ``stiffest``: of the real left eigenvectors within that angle, the one with the largest
    eigenvalue k_n instead of the nearest (the contact frame of refine.merge_within): a fit over
    a short stretch where the push grows along one stroke direction (friction mu k t n^T
    determined along that t alone) can have a tangential left eigenvector, of a smaller
    eigenvalue, as near the mean force as n, while the normal carries the push (k_n, the
    contact's own stiffness) and friction's eigenvalues are at most the tangent's stick, which
    lies outside the angle (the tangent is more than 45 degrees off a force tilted by mu < 1).

    Why a left eigenvector (docs/k-env-normal.md): the normal force of a contact depends only on
    the indentation along its normal, f_n = k x_n, whatever friction does across it: sticking
    (K = k n n^T + K_t (I - n n^T)) or sliding (K = k (n + mu t) n^T). Both give n^T K = k n^T,
    and the virtual effector keeps it (K_app = K (I + K / Kv)^-1, so n^T K_app = k_app n^T with
    k_app = k Kv / (k + Kv)). The mean force is tilted off n by friction (atan(f_t / f_n), up to
    atan(mu)), and along that tilt v^T K v takes sin^2 of the tangent's stick (K_t, rigid: Kv):
    the spring reads stiffer. theta_I (10, 3) with K[a, b] = theta_I[1 + b, a]."""
    if stiffest:  # the same choice, the eigenproblem in closed form (compiled)
        return stiffest_left_normal(theta_I, mean_force_N, MAX_FRICTION_ANGLE_DEG)
    k = theta_I[1:4, :].T
    norm = float(np.linalg.norm(mean_force_N))
    if not (np.all(np.isfinite(k)) and norm > 0 and math.isfinite(norm)):
        return None
    f = mean_force_N / norm
    vals, vecs = np.linalg.eig(k.T)  # columns u with K^T u = lambda u, i.e. u^T K = lambda u^T
    cone = math.cos(math.radians(MAX_FRICTION_ANGLE_DEG))
    best, best_cos = None, cone
    for j in range(3):
        if vals[j].imag != 0.0 or np.any(vecs[:, j].imag != 0.0):
            continue  # a complex pair: no real direction
        u = vecs[:, j].real / np.linalg.norm(vecs[:, j].real)
        c = float(u @ f)
        if abs(c) >= best_cos:
            best, best_cos = (u if c > 0 else -u), abs(c)
    return best
