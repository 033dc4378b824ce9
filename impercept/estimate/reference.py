"""A literal, slow reference of ALGORITHM.md, one sample at a time, kept for the tests.

It does not share the fast kernel's algorithm: at every instant k it solves the weighted
least-squares problem of eq. (14) directly over the samples i0 .. k, with the weights of
eq. (23)-(24) written out, w_{k,i} = (1 - r_i) prod_{m=i+1..k} r_m, by a QR decomposition of
the weighted rows. Only weights below 2^-64 of the newest are dropped (they change no digit).
Regressors are the paper's psi (eq. 10, relative to p0) mapped by the constant matrix
``Bm = D Tm^T`` of model.py; estimates are carried back by Theta_I = H Tm^-1 Bm^T Theta_s
(H moves the offset to the base frame). Runs at a few thousand samples per second.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from impercept.estimate.estimator import check_uniform_time
from impercept.estimate.kernel import COND_MAX, MIN_MOVING, TOL_R, TOL_S
from impercept.estimate.model import N_REG, basis_scale, tm_matrix
from impercept.estimate.result import Detections, EstimationResult
from impercept.params import Params

__all__ = ["estimate_reference"]

_DROP_BELOW_LOG2 = 64.0


def _virtual_displacement(f: NDArray[np.float64], period: float, kv: float, bv: float) -> NDArray[np.float64]:
    """Eq. (2)-(3) through the bilinear transform; dp[0] = f[0] / Kv."""
    dp = np.zeros_like(f)
    if math.isinf(kv):
        return dp
    dp[0] = f[0] / kv
    for k in range(1, f.shape[0]):
        dp[k] = (f[k] + f[k - 1] - (kv - 2 * bv / period) * dp[k - 1]) / (kv + 2 * bv / period)
    return dp


def estimate_reference(  # noqa: C901, PLR0915 - literal on purpose
    time_s: ArrayLike, p_r_m: ArrayLike, f_N: ArrayLike, params: Params | None = None
) -> EstimationResult:
    """Same contract as ``impercept.estimate``, computed literally and slowly."""
    prm = params or Params()
    t = np.asarray(time_s, dtype=np.float64)
    p_r = np.asarray(p_r_m, dtype=np.float64)
    f = np.asarray(f_N, dtype=np.float64)
    period = check_uniform_time(t)
    n = t.shape[0]
    p0 = p_r[0].copy()

    dp = _virtual_displacement(f, period, prm.Kv, prm.Bv)
    p = p_r + dp
    q = (p_r - p0) + dp
    tm = tm_matrix(period)
    bm = np.diag(basis_scale(period)) @ tm.T  # psi_s = Bm psi
    back = np.linalg.solve(tm, bm.T)  # Theta_I(rel) = Tm^-1 Theta = Tm^-1 Bm^T Theta_s
    h = np.eye(N_REG)
    h[0, 1:4] = -p0  # c = c0 - K p0

    psi = np.zeros((n, N_REG))
    phi = np.zeros((n, 3))
    du = np.zeros(n)
    for k in range(2, n):
        psi_paper = np.concatenate(([1.0], q[k], q[k - 1], q[k - 2]))  # eq. (10)
        psi[k] = bm @ psi_paper
        phi[k] = f[k] + 2 * f[k - 1] + f[k - 2]  # eq. (9)
        du[k] = min(period / prm.TH, float(np.linalg.norm(p[k] - p[k - 1])) / prm.XH)  # eq. (25)
    one_minus_r = -np.expm1(-du * math.log(2.0))  # 1 - r_k, r_k = 2^-du_k (24)

    theta_i = np.full((n, N_REG, 3), np.nan)
    band = np.full((n, N_REG, 3), np.nan)
    e = np.full(n, np.nan)
    kappa_out = np.full(n, -1, dtype=np.int64)
    valid = np.zeros(n, dtype=np.bool_)
    cond_out = np.full(n, np.inf)
    theta_s_at: dict[int, NDArray[np.float64]] = {}
    rq_at: dict[int, NDArray[np.float64]] = {}
    seff_at: dict[int, NDArray[np.float64]] = {}
    det_k: list[int] = []
    det_kappa: list[int] = []
    i0 = 0  # first sample of the current estimation run
    reset = 0  # the last reset instant

    for k in range(n):
        if k >= 2:
            # kappa(k), eq. (29): walk back until the sum of du reaches U.
            acc = 0.0
            kap = -1
            for j in range(k - 1, -1, -1):
                acc += du[j + 1]
                if acc >= prm.U:
                    kap = j
                    break
            kappa_out[k] = kap
            if kap >= 0 and kap >= reset and kap in seff_at:
                tilde = phi[k] - theta_s_at[kap].T @ psi[k]
                x = np.linalg.solve(rq_at[kap].T, psi[k])
                e[k] = float(tilde @ np.linalg.solve(seff_at[kap], tilde)) / (prm.A * float(x @ x))  # (33)
            if kap >= 0 and bool(np.all(e[kap + 1 : k + 1] > 1.0)):
                det_k.append(k)
                det_kappa.append(kap)
                reset = k
                i0 = kap + 1 if prm.reseed else k

        # Weighted least squares over i0 .. k, eq. (14)-(17), weights eq. (23)-(24).
        rows = np.arange(max(i0, 2), k + 1)
        rows = rows[du[rows] > 0]
        if rows.size < MIN_MOVING:
            continue
        later = np.cumsum(du[rows][::-1])[::-1] - du[rows]  # sum of du[m], m = i+1 .. k
        keep = later < _DROP_BELOW_LOG2
        rows, later = rows[keep], later[keep]
        w = one_minus_r[rows] * np.exp2(-later)
        sw = np.sqrt(w)[:, None]
        a_w = sw * psi[rows]
        b_w = sw * phi[rows]
        rq: NDArray[np.float64] = np.linalg.qr(a_w, mode="r")  # type: ignore[assignment]
        col = np.sum(rq * rq, axis=0)
        if not np.all(np.diag(rq) ** 2 > TOL_R * col):
            continue
        rinv = np.linalg.inv(rq)
        cond_out[k] = N_REG * float(np.sum(col[:, None] * rinv**2))  # cond_F of the equilibrated R_s
        if not cond_out[k] < COND_MAX:
            continue
        theta_s = np.linalg.lstsq(a_w, b_w, rcond=None)[0]  # (16)
        resid = b_w - a_w @ theta_s
        s = resid.T @ resid  # S = J(Theta^), (15)-(17)
        seff = s + prm.S0**2 * np.eye(3)
        valid[k] = True
        theta_i[k] = h @ back @ theta_s
        g = h @ back @ (rinv @ rinv.T) @ back.T @ h.T  # G = Tm^-1 R^-1 Tm^-T in the base frame
        band[k] = np.sqrt(np.maximum(0.0, prm.A * np.outer(np.diag(g), np.diag(seff))))
        faa = np.sum(b_w * b_w, axis=0)
        try:
            ls = np.linalg.cholesky(seff)
        except np.linalg.LinAlgError:
            continue
        if np.all(np.diag(ls) ** 2 > TOL_S * faa):
            theta_s_at[k] = theta_s
            rq_at[k] = rq
            seff_at[k] = seff

    detections = Detections(
        k_c=np.asarray(det_k, dtype=np.int64),
        kappa=np.asarray(det_kappa, dtype=np.int64),
        t_detected_s=t[np.asarray(det_k, dtype=np.int64)],
        t_change_s=t[np.asarray(det_kappa, dtype=np.int64)],
    )
    return EstimationResult(
        time_s=t, period_s=period, p_r_m=p_r, p_m=p, f_N=f, du=du, kappa=kappa_out, e=e,
        theta_I=theta_i, band=band, valid=valid, cond=cond_out, detections=detections, params=prm,
    )  # fmt: skip
