"""Where to put a boundary when the force is continuous across it.

A contact gained or lost through any compliance (a sponge, a scale's spring, a rigid pad seen
through the virtual spring Kv), a spring bottoming out, and stick and slip all keep the force
continuous in time: at the true boundary b the models on either side predict the same force,
Theta_L^T x_b = Theta_R^T x_b, with x_b the regressor row at b. ``continuous_costs`` is the
two-model cost of ``factor.placement_costs`` with that constraint imposed:

    per force axis a, minimise |Y_L - X_L th_L|^2 + |Y_R - X_R th_R|^2  s.t.  x^T th_L = x^T th_R
    => th_L = th^_L - R_L^-1 x lam,  th_R = th^_R + R_R^-1 x lam,  lam = j / q,
       j = x^T (th^_L - th^_R) (3,),  q = x^T R_L^-1 x + x^T R_R^-1 x,  R = X^T X
    n S_L' = n S_L + (x^T R_L^-1 x) j j^T / q^2,   n S_R' = n S_R + (x^T R_R^-1 x) j j^T / q^2

(the equality-constrained least squares, one Lagrange multiplier per axis; the residual Gram of
each side grows by its share of the jump). The cost is then
n_L log det(S_L' + S0^2 I) + n_R log det(S_R' + S0^2 I), as the unconstrained one. A split away
from a soft contact's onset (where the sponge's force has already grown) makes the two fits
disagree about the force there, and pays for it; at the onset they agree.

Both sweeps are those of ``factor.placement_costs`` (Givens rows into the side's factor, one
sample at a time), plus two triangular solves per split for th^ and R^-1 x.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

from impercept.segment.factor import NA, add_rows, regressor_row

__all__ = ["continuous_costs"]

_NR = 10  # regressors psi_s


@njit(cache=True, nogil=True)
def _theta(u: NDArray[np.float64], theta: NDArray[np.float64]) -> None:
    """theta (10, 3) = U_aa^-1 U_ab by back substitution (U_aa's diagonal nonzero)."""
    for c in range(3):
        for i in range(_NR - 1, -1, -1):
            acc = u[i, _NR + c]
            for k in range(i + 1, _NR):
                acc -= u[i, k] * theta[k, c]
            theta[i, c] = acc / u[i, i]


@njit(cache=True, nogil=True)
def _leverage(u: NDArray[np.float64], x: NDArray[np.float64]) -> float:
    """x^T R^-1 x = |z|^2 with U_aa^T z = x (forward substitution)."""
    h = 0.0
    z = np.empty(_NR)
    for i in range(_NR):
        acc = x[i]
        for k in range(i):
            acc -= u[k, i] * z[k]
        z[i] = acc / u[i, i]
        h += z[i] * z[i]
    return h


@njit(cache=True, nogil=True)
def _side(u: NDArray[np.float64], x: NDArray[np.float64], theta: NDArray[np.float64],
          gram: NDArray[np.float64]) -> float:  # fmt: skip
    """From a side's factor u (13, 13): theta (10, 3) = U_aa^-1 U_ab, its raw residual Gram
    (3, 3) = U_bb^T U_bb, and returns h = x^T R^-1 x (inf if U_aa is singular)."""
    for i in range(_NR):
        if not abs(u[i, i]) > 0.0:
            return math.inf
    _theta(u, theta)
    for a in range(3):
        for b in range(3):
            acc = 0.0
            for i in range(_NR, NA):
                acc += u[i, _NR + a] * u[i, _NR + b]
            gram[a, b] = acc
    return _leverage(u, x)


@njit(cache=True, nogil=True)
def _logdet3(s: NDArray[np.float64], floor: float) -> float:
    """log det(s + floor I) of a symmetric (3, 3), by cofactors (-inf if not positive)."""
    a00, a11, a22 = s[0, 0] + floor, s[1, 1] + floor, s[2, 2] + floor
    det = (a00 * (a11 * a22 - s[1, 2] * s[2, 1])
           - s[0, 1] * (s[1, 0] * a22 - s[1, 2] * s[2, 0])
           + s[0, 2] * (s[1, 0] * s[2, 1] - a11 * s[2, 0]))  # fmt: skip
    return math.log(det) if det > 0.0 else -math.inf


@njit(cache=True, nogil=True)
def _sweeps(
    u_left: NDArray[np.float64], n_left: int, u_right: NDArray[np.float64], n_right: int,
    p: NDArray[np.float64], f: NDArray[np.float64], du: NDArray[np.float64],
    p0: NDArray[np.float64], lo: int, xs: NDArray[np.float64], th: NDArray[np.float64],
    g: NDArray[np.float64], h: NDArray[np.float64], cnt: NDArray[np.int64],
) -> None:  # fmt: skip
    """Each side's theta, residual Gram, leverage h and row count at every split (side 0: the
    rows before lo + j, side 1: those from lo + j on), one Givens row at a time."""
    m = xs.shape[0]
    u = u_left.copy()
    n = n_left
    for j in range(m):
        if j > 0:
            n += add_rows(u, p, f, du, p0, lo + j - 1, lo + j)
        cnt[0, j] = n
        h[0, j] = _side(u, xs[j], th[0, j], g[0, j]) if n > 0 else math.inf
    u = u_right.copy()
    n = n_right
    for j in range(m - 1, -1, -1):
        if j < m - 1:
            n += add_rows(u, p, f, du, p0, lo + j, lo + j + 1)
        cnt[1, j] = n
        h[1, j] = _side(u, xs[j], th[1, j], g[1, j]) if n > 0 else math.inf


@njit(cache=True, nogil=True)
def _constrained_cost(x: NDArray[np.float64], th: NDArray[np.float64], g: NDArray[np.float64],
                      h: NDArray[np.float64], cnt: NDArray[np.int64], j: int,
                      s0_sq: float) -> float:  # fmt: skip
    """sum over both sides of n log det(S' + S0^2 I) at split j (module doc)."""
    q = h[0, j] + h[1, j]
    ok = math.isfinite(q) and q > 0.0
    jump = np.zeros(3)
    if ok:
        for c in range(3):
            for i in range(_NR):
                jump[c] += x[i] * (th[0, j, i, c] - th[1, j, i, c])
    s = np.empty((3, 3))
    total = 0.0
    for side in range(2):
        n = cnt[side, j]
        if n <= 0:
            continue
        share = h[side, j] / (q * q) if ok else 0.0
        for a in range(3):
            for b in range(3):
                s[a, b] = (g[side, j, a, b] + share * jump[a] * jump[b]) / n
        total += n * _logdet3(s, s0_sq)
    return total


@njit(cache=True, nogil=True)
def continuous_costs(
    u_left: NDArray[np.float64], n_left: int, u_right: NDArray[np.float64], n_right: int,
    p: NDArray[np.float64], f: NDArray[np.float64], du: NDArray[np.float64],
    p0: NDArray[np.float64], lo: int, hi: int, s0_sq: float,
) -> NDArray[np.float64]:  # fmt: skip
    """The cost of each boundary b in lo .. hi with the two models' forces equal at b (module
    doc); arguments as ``factor.placement_costs``. (hi - lo + 1,)"""
    m = hi - lo + 1
    xs = np.empty((m, _NR))
    for j in range(m):
        regressor_row(p, p0, max(lo + j, 2), xs[j])
    th = np.empty((2, m, _NR, 3))
    g = np.empty((2, m, 3, 3))
    h = np.empty((2, m))
    cnt = np.empty((2, m), dtype=np.int64)
    _sweeps(u_left, n_left, u_right, n_right, p, f, du, p0, lo, xs, th, g, h, cnt)
    out = np.empty(m)
    for j in range(m):
        out[j] = _constrained_cost(xs[j], th, g, h, cnt, j, s0_sq)
    return out
