"""A batch estimate over all the samples of a segment, with the paper's uncertainty measure.

The log is recorded, so a segment's whole data are available: equal weights 1/n over its
samples (n with du > 0) instead of the forgetting weights, then the same quantities as on-line
(from the segment's square-root factor, segment/factor.py):
Theta = R^-1 Q (16), S = F - Q^T R^-1 Q (17) (as the residual's weighted sum), and bands
sqrt(A (S + S0^2 I)_aa G_ii) with G = Tm^-1 R^-1 Tm^-T (22, corrected).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

from impercept.estimate.kernel import MIN_MOVING
from impercept.estimate.model import N_REG

__all__ = ["BatchEstimate", "batch_estimate"]


@dataclasses.dataclass(frozen=True)
class BatchEstimate:
    """Theta_I (10, 3), its bands (10, 3), S + S0^2 I (3, 3) and G (10, 10) in the base frame."""

    theta_I: NDArray[np.float64]
    band: NDArray[np.float64]
    s_eff: NDArray[np.float64]
    g: NDArray[np.float64]
    n_samples: int


def batch_estimate(
    u: NDArray[np.float64],
    n: int,
    *,
    period_s: float,
    p0_m: NDArray[np.float64],
    a_param: float,
    s0_N: float,
) -> BatchEstimate | None:
    """Equal-weight least squares from a segment's factor U (13, 13) of n rows (factor.py);
    None if not determined (fewer than MIN_MOVING rows, or a pivot below 1e-12 of its column)."""
    if n < MIN_MOVING:
        return None
    theta = np.empty((N_REG, 3))
    band = np.empty((N_REG, 3))
    s_eff = np.empty((3, 3))
    g = np.empty((N_REG, N_REG))
    p0 = np.ascontiguousarray(p0_m, dtype=np.float64)
    if not _batch(np.ascontiguousarray(u), n, period_s, p0, a_param, s0_N, theta, band, s_eff, g):
        return None
    return BatchEstimate(theta, band, s_eff, g, n)


@njit(cache=True, nogil=True)
def _batch(u: NDArray[np.float64], n: int, period_s: float, p0: NDArray[np.float64], a_param: float,
           s0_N: float, theta: NDArray[np.float64], band: NDArray[np.float64], s_eff: NDArray[np.float64],
           g: NDArray[np.float64]) -> bool:  # fmt: skip
    """``batch_estimate``'s numbers into theta, band, s_eff, g (compiled: one call instead of a
    dozen small numpy ones); False where not determined (a pivot below 1e-12 of its column)."""
    if not _pivots_ok(u):
        return False
    uinv = _upper_inverse(u)  # U_aa^-1
    _residual(u, n, s0_N, s_eff)  # (17) + S0^2 I
    _base_frame(u, uinv, n, period_s, p0, theta, g)
    for r in range(N_REG):
        for c in range(3):
            band[r, c] = math.sqrt(max(0.0, a_param * (g[r, r] * s_eff[c, c])))
    return True


@njit(cache=True, nogil=True)
def _pivots_ok(u: NDArray[np.float64]) -> bool:
    """Every pivot of U_aa above 1e-12 of its column's norm in the data matrix."""
    for j in range(N_REG):
        acc = 0.0
        for i in range(u.shape[0]):
            acc += u[i, j] * u[i, j]
        if not abs(u[j, j]) > 1e-12 * math.sqrt(acc):
            return False
    return True


@njit(cache=True, nogil=True)
def _upper_inverse(u: NDArray[np.float64]) -> NDArray[np.float64]:
    """U_aa^-1 (10, 10), upper triangular, by back substitution on each column of I."""
    uinv = np.zeros((N_REG, N_REG))
    for j in range(N_REG):
        for k in range(j, -1, -1):
            acc = 1.0 if k == j else 0.0
            for i in range(k + 1, j + 1):
                acc -= u[k, i] * uinv[i, j]
            uinv[k, j] = acc / u[k, k]
    return uinv


@njit(cache=True, nogil=True)
def _residual(u: NDArray[np.float64], n: int, s0_N: float, s_eff: NDArray[np.float64]) -> None:
    """S + S0^2 I = U_bb^T U_bb / n + S0^2 I (17)."""
    for a in range(3):
        for b in range(3):
            acc = 0.0
            for k in range(N_REG, u.shape[0]):
                acc += u[k, N_REG + a] * u[k, N_REG + b]
            s_eff[a, b] = acc / n + (s0_N * s0_N if a == b else 0.0)


@njit(cache=True, nogil=True)
def _base_frame(u: NDArray[np.float64], uinv: NDArray[np.float64], n: int, period_s: float,
                p0: NDArray[np.float64], theta: NDArray[np.float64],
                g: NDArray[np.float64]) -> None:  # fmt: skip
    """Theta_I in the base frame: H D Theta_s, Theta_s = U_aa^-1 U_ab (16), with H moving the
    offset, c = c0 - K p0; G = H D R_s^-1 D H^T with R_s^-1 = n U_aa^-1 U_aa^-T. D and the
    offset's weights w as estimate/model.py's basis_scale and offset_band_weights form them."""
    t = period_s
    d = np.empty(N_REG)
    d[0:4] = 0.25
    d[4:7] = t / 4.0
    d[7:10] = t * t / 4.0
    w = np.zeros(N_REG)
    w[0] = d[0]
    for a in range(3):
        w[1 + a] = -p0[a] * d[1]
    theta_s = _theta_s(uinv, u)
    hu = np.empty((N_REG, N_REG))
    for r in range(N_REG):
        for c in range(3):
            theta[r, c] = d[r] * theta_s[r, c]
        for c in range(N_REG):
            hu[r, c] = d[r] * uinv[r, c]
    theta[0] = _weighted(w, theta_s)
    hu[0] = _weighted(w, uinv)
    for r in range(N_REG):
        for c in range(N_REG):
            acc = 0.0
            for k in range(N_REG):
                acc += hu[r, k] * hu[c, k]
            g[r, c] = n * acc


@njit(cache=True, nogil=True)
def _theta_s(uinv: NDArray[np.float64], u: NDArray[np.float64]) -> NDArray[np.float64]:
    """Theta_s (10, 3) = U_aa^-1 U_ab (16) in square-root form (U_aa^-1 upper triangular)."""
    out = np.zeros((N_REG, 3))
    for r in range(N_REG):
        for c in range(3):
            acc = 0.0
            for k in range(r, N_REG):
                acc += uinv[r, k] * u[k, N_REG + c]
            out[r, c] = acc
    return out


@njit(cache=True, nogil=True)
def _weighted(w: NDArray[np.float64], m: NDArray[np.float64]) -> NDArray[np.float64]:
    """w @ m for w (10,), m (10, k)."""
    out = np.zeros(m.shape[1])
    for c in range(m.shape[1]):
        acc = 0.0
        for k in range(N_REG):
            acc += w[k] * m[k, c]
        out[c] = acc
    return out
