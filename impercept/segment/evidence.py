"""Evidence about two neighbouring segments, from their square-root factors (segment/factor.py).

Two questions the merging (segment/refine.py) asks before it drops a boundary:

1. **Do the two sides have one stiffness?** ``stiffness_lr``: the likelihood ratio of the
   Gaussian regression phi = Theta^T psi on both sides, K shared (the three position columns of
   psi_s, 9 numbers) against K free on each side; the offset c, B and M are free on each side in
   both (a friction force changing sign with the stroke, a preload or a hand's changing grip are
   not a change of constraint)::

       LR = n log det(W_0 + n S0^2 I) - n log det(W_1 + n S0^2 I),  n = n_a + n_b

   with W_1 = U_bb,a^T U_bb,a + U_bb,b^T U_bb,b the pooled residual of the separate fits and W_0
   that of the fit with K shared (a QR of the 26 rows of both factors, re-arranged into 17
   regressor columns). Under one stiffness and independent Gaussian rows, LR ~ chi2(9). The rows
   are not independent (phi filters the force with [1 2 1]; the hand and the sensor are
   coloured; the model is not exact), so LR is scaled to the effective number of rows,
   n_eff = LR_ROWS_PER_U x (motion of both sides, in half-lives of forgetting):
   ``lr_statistic`` = LR n_eff / n, judged against the chi2(9) quantile at LR_ALPHA
   (``lr_threshold``); LR_ROWS_PER_U is calibrated so that on stationary simulated data (one
   spring throughout, cut anywhere) the statistic's upper tail matches chi2(9)
   (tests/test_evidence.py measures the false-boundary rate on held-out seeds).

2. **Could the data have told them apart?** ``determined``: the band of the stiffness along a
   direction, in the merged fit and in each side's, is at most DETERMINED x Kv. A fit that cannot
   tell a rigid pad from a sponge along the direction that changed (K_yz = 40270 +- 277180 N/m)
   is no evidence that its pieces are the same; the on-line test's boundary is then kept.
"""

from __future__ import annotations

import functools
import itertools
import math

import numpy as np
from numba import njit
from numpy.linalg import _umath_linalg
from numpy.typing import NDArray

from impercept.estimate.regressors import regressors
from impercept.estimate.result import EstimationResult
from impercept.params import RefineParams
from impercept.segment.batch import BatchEstimate
from impercept.segment.factor import RowBlocks, rotate_in
from impercept.segment.symmetric_eigh import sym_eigh

__all__ = [
    "LR_DOF",
    "changed_direction",
    "chi2_cdf",
    "chi2_quantile",
    "determined",
    "lr_statistic",
    "lr_threshold",
    "place_threshold",
    "residual_tau",
    "stiffness_lr",
]

LR_DOF = 9
"""Degrees of freedom of the stiffness likelihood ratio: the 3 x 3 elements of K."""


@njit(cache=True, nogil=True)
def _shared_row(u: NDArray[np.float64], row: int, col0: int, x: NDArray[np.float64]) -> None:
    """Row ``row`` of a side's factor u (13, 13) in the shared-K columns [K (3) | a's c, B, M (7)
    | b's (7) | phi (3)], its own c, B, M from column col0 (3 for a, 10 for b), into x (20,)."""
    x[:] = 0.0
    for j in range(3):
        x[j] = u[row, 1 + j]  # K: psi_s columns 1-3
        x[17 + j] = u[row, 10 + j]  # phi
    x[col0] = u[row, 0]  # c
    for j in range(6):
        x[col0 + 1 + j] = u[row, 4 + j]  # B, M: psi_s columns 4-9


@njit(cache=True, nogil=True)
def _shared_k_residual(u_a: NDArray[np.float64], u_b: NDArray[np.float64]) -> NDArray[np.float64]:
    """W_0 (3, 3): the residual of the fit with K shared, from the 26 rows of both factors
    (``_shared_row``), each Givens-rotated into an upper-triangular R (20, 20); W_0 = R_ff^T R_ff
    of its last 3 rows and columns (the same as from a Householder QR: R is unique up to the
    signs of its rows)."""
    r = np.zeros((20, 20))
    x = np.empty(20)
    for row in range(13):
        _shared_row(u_a, row, 3, x)
        rotate_in(r, x)
        _shared_row(u_b, row, 10, x)
        rotate_in(r, x)
    w0 = np.zeros((3, 3))
    for a in range(3):
        for b in range(3):
            for i in range(17, 20):
                w0[a, b] += r[i, 17 + a] * r[i, 17 + b]
    return w0


def stiffness_lr(
    u_a: NDArray[np.float64], n_a: int, u_b: NDArray[np.float64], n_b: int, s0_N: float
) -> float:
    """The likelihood ratio LR (module doc) of "one K" against "two K" from the factors (13, 13)
    of two segments' rows (n_a, n_b of them) [nats, x2]; >= 0."""
    n = n_a + n_b
    if n_a < 1 or n_b < 1:
        return 0.0
    floor = n * s0_N**2 * np.eye(3)
    w1 = u_a[10:, 10:].T @ u_a[10:, 10:] + u_b[10:, 10:].T @ u_b[10:, 10:]
    w0 = _shared_k_residual(np.ascontiguousarray(u_a), np.ascontiguousarray(u_b))
    # np.linalg.slogdet's own gufunc, called directly (the same LAPACK call and bits, without its checks)
    s1, ld1 = _umath_linalg.slogdet(w1 + floor, signature="d->dd")
    s0, ld0 = _umath_linalg.slogdet(w0 + floor, signature="d->dd")
    if s1 <= 0 or s0 <= 0:
        return 0.0
    return max(0.0, float(n * (ld0 - ld1)))


def lr_statistic(lr: float, n_rows: int, motion: float, rp: RefineParams, tau: float | None = None) -> float:
    """LR scaled to the effective number of independent rows: n / tau when the log's residual
    correlation time tau (``residual_tau``) is given, else min(n, LR_ROWS_PER_U x motion)."""
    if n_rows <= 0:
        return 0.0
    if tau is not None:
        return lr / max(tau, 1.0)
    n_eff = min(float(n_rows), rp.LR_ROWS_PER_U * max(motion, 0.0))
    return lr * n_eff / n_rows


def residual_tau(
    result: EstimationResult, blocks: RowBlocks, bounds: list[int], *, max_rows: int = 200_000,
    max_lag: int = 2000, stop_rho: float = 0.05,
) -> float:  # fmt: skip
    """The integrated correlation time of the rows' residuals [rows], tau = 1 + 2 sum_j rho_j
    (lags up to the first rho_j < stop_rho), the largest of the three force axes, from each
    segment's own batch fit (segments cut at ``bounds``; at most max_rows rows in all). LR / tau
    is then a likelihood ratio of tau-fold fewer, independent rows: the residuals of a model that
    is not exact (a hand's modulation, a nonlinear sponge) are correlated over many samples, and
    phi's [1 2 1] filter alone makes white sensor noise correlated over two (tau = 8/3)."""
    n = result.n_samples
    edges = [0, *bounds, n]
    p0 = result.p_r_m[0]
    acc = np.zeros((max_lag + 1, 3))
    used = 0
    for k0, k1 in itertools.pairwise(edges):
        if used >= max_rows:
            break
        a = max(k0, 2)
        b = min(k1, a + max_rows - used)
        if b - a < 40:
            continue
        u, cnt = blocks.factor(a, b)
        ua = u[:10, :10]
        if cnt < 40 or not np.all(np.abs(np.diag(ua)) > 1e-12 * np.sqrt(np.sum(u[:, :10] ** 2, axis=0))):
            continue
        theta = np.linalg.solve(ua, u[:10, 10:])
        lo = a - 2
        psi, phi = regressors(result.p_r_m[lo:b], result.p_m[lo:b] - result.p_r_m[lo:b], result.f_N[lo:b], p0)
        moving = result.du[a:b] > 0.0
        r = (phi[2:] - psi[2:] @ theta)[moving]
        m = r.shape[0]
        if m < 40:
            continue
        r = r - r.mean(axis=0)
        size = 1 << int(np.ceil(np.log2(2 * m)))
        spec = np.fft.rfft(r, size, axis=0)
        corr = np.fft.irfft(spec * np.conj(spec), size, axis=0)[: min(max_lag, m - 1) + 1]
        acc[: corr.shape[0]] += corr
        used += m
    if used == 0 or not np.all(acc[0] > 0):
        return 1.0
    rho = acc / acc[0]
    taus = []
    for ax in range(3):
        below = np.flatnonzero(rho[1:, ax] < stop_rho)
        last = int(below[0]) if below.size else max_lag
        taus.append(1.0 + 2.0 * float(np.sum(rho[1 : last + 1, ax])))
    return max(1.0, *taus)


def chi2_cdf(x: float, dof: int) -> float:
    """P(chi2(dof) <= x): the regularised lower incomplete gamma P(dof/2, x/2), by its series
    P(s, y) = y^s e^-y / Gamma(s + 1) sum_k y^k / ((s + 1) ... (s + k))."""
    if x <= 0:
        return 0.0
    s, y = 0.5 * dof, 0.5 * x
    term = 1.0
    acc = 1.0
    k = 0
    while term > 1e-16 * acc and k < 10_000:
        k += 1
        term *= y / (s + k)
        acc += term
    return min(1.0, math.exp(s * math.log(y) - y - math.lgamma(s + 1.0)) * acc)


@functools.lru_cache(maxsize=64)
def chi2_quantile(p: float, dof: int) -> float:
    """x with P(chi2(dof) <= x) = p, by bisection (cached: the refinement asks for a few only)."""
    lo, hi = 0.0, 1000.0
    for _ in range(100):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if chi2_cdf(mid, dof) < p else (lo, mid)
    return 0.5 * (lo + hi)


def lr_threshold(rp: RefineParams) -> float:
    """The chi2(LR_DOF) quantile at 1 - LR_ALPHA: above it, the stiffness differs (inf for
    LR_ALPHA = 0: the test is off)."""
    if rp.LR_ALPHA <= 0:
        return math.inf
    return chi2_quantile(1.0 - rp.LR_ALPHA, LR_DOF)


def place_threshold(rp: RefineParams) -> float:
    """The chi2(1) quantile at 1 - PLACE_ALPHA (inf for 0; the placement then does not test)."""
    if rp.PLACE_ALPHA <= 0:
        return math.inf
    return chi2_quantile(1.0 - rp.PLACE_ALPHA, 1)


def _band(est: BatchEstimate, v: NDArray[np.float64], a_param: float) -> float:
    """Half-width of v^T K v: sqrt(A (v^T S v)(v^T G_KK v)) (segment/directions.py)."""
    s = float(v @ est.s_eff @ v)
    g = float(v @ est.g[1:4, 1:4] @ v)
    return math.sqrt(max(0.0, a_param * s * g))


def changed_direction(a: BatchEstimate, b: BatchEstimate) -> NDArray[np.float64]:
    """The unit eigenvector (3,) of sym(K_a - K_b) of largest |eigenvalue|: where K changed most."""
    d = a.theta_I[1:4, :].T - b.theta_I[1:4, :].T
    lam, vec = sym_eigh(0.5 * (d + d.T))  # np.linalg.eigh's bits
    out: NDArray[np.float64] = vec[:, int(np.argmax(np.abs(lam)))]
    return out


def determined(
    merged: BatchEstimate | None,
    sides: tuple[BatchEstimate | None, BatchEstimate | None],
    a_param: float,
    kv: float,
    rp: RefineParams,
) -> bool:
    """Whether the merged fit and both sides pin the stiffness down along the direction that
    changed most between the sides (the eigenvector of sym(K_a - K_b) of largest |eigenvalue|),
    and the merged fit along each of its principal directions: every such band at most
    DETERMINED x Kv (x the largest |k| seen there when Kv is inf). Any fit missing: not."""
    a, b = sides
    if merged is None or a is None or b is None:
        return False
    ks = [e.theta_I[1:4, :].T for e in (merged, a, b)]
    if not all(np.all(np.isfinite(k)) for k in ks):
        return False
    changed = changed_direction(a, b)
    _, vec_m = sym_eigh(0.5 * (ks[0] + ks[0].T))
    checks = [(e, changed) for e in (merged, a, b)] + [(merged, vec_m[:, j]) for j in range(3)]
    if rp.PASSIVE_DETERMINED > 0:
        for est in (a, b):
            _, vec_e = sym_eigh(0.5 * (est.theta_I[1:4, :].T + est.theta_I[1:4, :]))
            lam_min = float(vec_e[:, 0] @ est.theta_I[1:4, :].T @ vec_e[:, 0])
            if -lam_min > _band(est, vec_e[:, 0], a_param):
                return False  # not passive: its stiffness is not the environment's
    for est, v in checks:
        k_scale = kv if math.isfinite(kv) else max(1.0, *(abs(float(v @ k @ v)) for k in ks))
        if not _band(est, v, a_param) <= rp.DETERMINED * k_scale:
            return False
    return True
