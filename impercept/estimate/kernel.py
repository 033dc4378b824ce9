"""The fast estimator: one compiled pass per chunk of samples, in square-root form.

Instead of the normal matrices R, Q, F of eq. (26)-(28) the kernel keeps the upper-triangular
factor ``Rf`` (13x13) of the augmented matrix::

    Rf^T Rf = [[R_s, Q_s], [Q_s^T, F]]      Rf = [[U, Y], [0, Us]]
    U^T U = R_s,   Theta_s = U^-1 Y  (16),   Us^T Us = F - Q_s^T R_s^-1 Q_s = S  (17)

and applies eq. (26)-(28) to it as ``Rf <- qr([sqrt(r) Rf; sqrt(1-r) [psi_s, phi]^T])`` with
Givens rotations. S then comes out of the factor directly, without the cancellation of
F - Q^T R^-1 Q, and the estimate is as accurate as a QR least-squares solve (error ~ cond(U)
rather than cond(R) = cond(U)^2). All vectors are in the basis of ``model.py``.

Detection needs, at the reference instant kappa(k), [U^-1 | Theta_s] and the Cholesky factor
of S + S0^2 I: they are kept in a ring buffer covering kappa(k) .. k, so working memory grows with
the length of one U-window of the forgetting scale, never with the length of the log.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit
from numpy.typing import NDArray

__all__ = ["CODE_S_PD", "CODE_VALID", "COND_MAX", "IPAR", "IST", "KernelOutput", "KernelState", "run_chunk"]

NR = 10  # regressors
NA = 13  # augmented: regressors + 3 force components
MIN_MOVING = 10  # ALGORITHM.md: at least 10 samples with du > 0 since the last reset
TOL_R = 1e-13  # R_s is positive definite when every equilibrated Cholesky pivot^2 exceeds this
COND_MAX = 1e12  # ... and well conditioned: cond_F of the column-equilibrated R_s below this
TOL_S = 1e-12  # S + S0^2 I is positive definite when each pivot^2 exceeds TOL_S * F_aa

LN2 = math.log(2.0)
CODE_VALID = 1  # ring flag: the estimate is valid
CODE_S_PD = 2  # ring flag: valid and S + S0^2 I positive definite (usable as kappa for e)


# Entries of the float parameter vector ``par`` (module constants: numba reads them as literals).
P_T, P_KV, P_BV, P_TH, P_XH, P_A, P_U, P_S0, P_RESEED, P_N = range(10)
# Entries of the integer state vector ``ist``.
S_K, S_NMOV, S_RESET, S_LAST_NOT, S_KAPPA, S_NDET, S_N = range(7)


class IPAR:
    """Names of the entries of ``par`` for the Python side."""

    T, KV, BV, TH, XH, A, U, S0, RESEED, N = P_T, P_KV, P_BV, P_TH, P_XH, P_A, P_U, P_S0, P_RESEED, P_N


class IST:
    """Names of the entries of ``ist`` for the Python side."""

    K, NMOV, RESET, LAST_NOT, KAPPA, NDET, N = S_K, S_NMOV, S_RESET, S_LAST_NOT, S_KAPPA, S_NDET, S_N


class KernelState(NamedTuple):
    """Everything the kernel carries from one chunk to the next: arrays, updated in place.

    Parameters (read only): ``par`` (P_N,) floats named by IPAR; ``dscale`` (NR,) the basis
    scale D of model.py; ``wc`` (NR,) the weights of c = c0 - K p0 (offset_band_weights);
    ``p0`` (3,) the first position, origin of the regressors.
    Running state: ``ist`` (S_N,) integers named by IST; ``wsum`` (2,) the window sum of du over
    kappa+1 .. k and its compensation; ``hist`` (6, 3) rows p_r[k-1], p_r[k-2], dp[k-1], dp[k-2],
    f[k-1], f[k-2]; ``rf`` (NA, NA) the square-root factor; ``adiag`` (NA,) the diagonal of
    [[R_s, Q_s], [Q_s^T, F]] for the positive-definiteness tests.
    Ring over one U-window (``cap`` slots, sample k in slot k % cap): ``ring_x`` (cap, NR, NA)
    [V | Theta_s]; ``ring_ls`` (cap, 3, 3) the Cholesky factor of S + S0^2 I; ``ring_flag`` (cap,)
    int8 CODE_*; ``ring_du`` (cap,); ``ring_z`` (cap, NA) [psi, phi] of each sample.
    """

    par: NDArray[np.float64]
    dscale: NDArray[np.float64]
    wc: NDArray[np.float64]
    p0: NDArray[np.float64]
    ist: NDArray[np.int64]
    wsum: NDArray[np.float64]
    hist: NDArray[np.float64]
    rf: NDArray[np.float64]
    adiag: NDArray[np.float64]
    ring_x: NDArray[np.float64]
    ring_ls: NDArray[np.float64]
    ring_flag: NDArray[np.int8]
    ring_du: NDArray[np.float64]
    ring_z: NDArray[np.float64]


class KernelOutput(NamedTuple):
    """Per-sample outputs of one chunk (n rows; arrays as in EstimationResult), written by the
    kernel; ``det_k``, ``det_kappa`` (n,) receive the detections, ist[NDET] of them."""

    p_m: NDArray[np.float64]
    du: NDArray[np.float64]
    e: NDArray[np.float64]
    kappa: NDArray[np.int64]
    theta_I: NDArray[np.float64]
    band: NDArray[np.float64]
    valid: NDArray[np.bool_]
    cond: NDArray[np.float64]
    det_k: NDArray[np.int64]
    det_kappa: NDArray[np.int64]


@njit(cache=True, nogil=True, fastmath={"contract", "reassoc"})
def _givens_add(rf: NDArray[np.float64], z: NDArray[np.float64], sr: float, sq: float) -> None:
    """Rf <- triu factor of [sr * Rf; sq * z^T] (Rf upper triangular, NA x NA)."""
    for i in range(NA):
        for j in range(i, NA):
            rf[i, j] *= sr
    for j in range(NA):
        z[j] *= sq
    for i in range(NA):
        b = z[i]
        if b == 0.0:
            continue
        a = rf[i, i]
        rho = math.sqrt(a * a + b * b)
        inv = 1.0 / rho
        c = a * inv
        s = b * inv
        rf[i, i] = rho
        for j in range(i + 1, NA):
            t = rf[i, j]
            rf[i, j] = c * t + s * z[j]
            z[j] = c * z[j] - s * t


@njit(cache=True, nogil=True, fastmath={"contract", "reassoc"})
def _add_sample(
    rf: NDArray[np.float64], adiag: NDArray[np.float64], z: NDArray[np.float64], du: float
) -> None:
    """Eq. (26)-(28) with r = 2^-du, eq. (24): on the factor Rf and on diag([R_s, F]) (adiag)."""
    one_minus_r = -math.expm1(-du * LN2)
    r = 1.0 - one_minus_r
    for m in range(NA):
        adiag[m] = r * adiag[m] + one_minus_r * z[m] * z[m]
    _givens_add(rf, z, 2.0 ** (-0.5 * du), math.sqrt(one_minus_r))


@njit(cache=True, nogil=True, fastmath={"contract", "reassoc"})
def _estimate_from_factor(  # noqa: C901, PLR0912 - one compiled pass
    rf: NDArray[np.float64],
    adiag: NDArray[np.float64],
    par: NDArray[np.float64],
    dscale: NDArray[np.float64],
    wc: NDArray[np.float64],
    ring_x: NDArray[np.float64],
    ring_ls: NDArray[np.float64],
    slot: int,
    seff: NDArray[np.float64],
    theta_out: NDArray[np.float64],
    band_out: NDArray[np.float64],
    loc: int,
    cond_out: NDArray[np.float64],
) -> int:
    """Estimate, bands and the factors needed later by e; returns 0, CODE_VALID or CODE_S_PD.

    ``ring_x[slot]`` (NR, NA) receives U^-1 [I | Y] = [V | Theta_s]: V = U^-1, so R_s^-1 = V V^T,
    and Theta_s = U^-1 Y is eq. (16); ``ring_ls[slot]`` the Cholesky factor of S + S0^2 I. Rows
    are contiguous, so every inner loop runs along one.
    """
    x = ring_x[slot]
    ls = ring_ls[slot]
    # R_s positive definite in the equilibrated sense: U_ii^2 / (R_s)_ii > TOL_R.
    cond_out[0] = np.inf
    for i in range(NR):
        if not (rf[i, i] * rf[i, i] > TOL_R * adiag[i]):
            return 0
    # [V | Theta_s] by back substitution, one row operation at a time.
    for i in range(NR - 1, -1, -1):
        for j in range(NR):
            x[i, j] = 0.0
        x[i, i] = 1.0
        for j in range(NR, NA):
            x[i, j] = rf[i, j]
        for m in range(i + 1, NR):
            u = rf[i, m]
            for j in range(NA):  # full rows: fixed trip counts let the compiler vectorise
                x[i, j] -= u * x[m, j]
        dinv = 1.0 / rf[i, i]
        for j in range(NA):
            x[i, j] *= dinv
    # Conditioning: cond_F(R_eq) = ||U_eq||_F^2 ||U_eq^-1||_F^2 with U_eq = U diag(R_s)^-1/2,
    # i.e. NR * sum_i (R_s)_ii * sum_m V_im^2. Beyond COND_MAX no digit of the estimate is safe.
    cond = 0.0
    for i in range(NR):
        row = 0.0
        for m in range(NR):
            row += x[i, m] * x[i, m]
        cond += adiag[i] * row
        # G_ii = D_i^2 (R_s^-1)_ii for i >= 1 (row 0 is the base-frame offset, below).
        band_out[loc, i, 0] = dscale[i] * dscale[i] * row
    cond *= NR
    cond_out[0] = cond
    if not (cond < COND_MAX):
        return 0
    # G_00 of c = c0 - K p0 = w . Theta_s: w^T R_s^-1 w = ||V^T w||^2.
    g0 = 0.0
    for m in range(NR):
        acc = wc[0] * x[0, m] + wc[1] * x[1, m] + wc[2] * x[2, m] + wc[3] * x[3, m]
        g0 += acc * acc
    band_out[loc, 0, 0] = g0
    # Theta_I(rel) = D Theta_s, then c = c0 - K p0.
    for i in range(NR):
        for a in range(3):
            theta_out[loc, i, a] = dscale[i] * x[i, NR + a]
    for a in range(3):
        theta_out[loc, 0, a] = (
            wc[0] * x[0, NR + a] + wc[1] * x[1, NR + a] + wc[2] * x[2, NR + a] + wc[3] * x[3, NR + a]
        )
    # S = Us^T Us, eq. (17), plus the residual floor S0^2 I.
    s0sq = par[P_S0] * par[P_S0]
    for a in range(3):
        for b in range(3):
            acc = 0.0
            for m in range(min(a, b) + 1):
                acc += rf[NR + m, NR + a] * rf[NR + m, NR + b]
            seff[a, b] = acc
        seff[a, a] += s0sq
    # Bands: sqrt(A (S + S0^2 I)_aa G_ii), eq. (21)-(22) corrected.
    amp = par[P_A]
    sd0 = math.sqrt(max(0.0, amp * seff[0, 0]))
    sd1 = math.sqrt(max(0.0, amp * seff[1, 1]))
    sd2 = math.sqrt(max(0.0, amp * seff[2, 2]))
    for i in range(NR):
        sg = math.sqrt(band_out[loc, i, 0])
        band_out[loc, i, 0] = sd0 * sg
        band_out[loc, i, 1] = sd1 * sg
        band_out[loc, i, 2] = sd2 * sg
    # Cholesky of S + S0^2 I (lower), positive definite relative to F_aa.
    for a in range(3):
        faa = adiag[NR + a]
        for b in range(a + 1):
            acc = seff[a, b]
            for m in range(b):
                acc -= ls[a, m] * ls[b, m]
            if a == b:
                if not (acc > TOL_S * faa) or acc <= 0.0:
                    return CODE_VALID
                ls[a, a] = math.sqrt(acc)
            else:
                ls[a, b] = acc / ls[b, b]
        for b in range(a + 1, 3):
            ls[a, b] = 0.0
    return CODE_S_PD


@njit(cache=True, nogil=True, fastmath={"contract", "reassoc"})
def run_chunk(  # noqa: PLR0912, PLR0915, C901 - one compiled pass
    p_r: NDArray[np.float64],
    f: NDArray[np.float64],
    st: KernelState,
    out: KernelOutput,
    start: int,
) -> int:
    """Process samples ``start ..`` of the chunk (p_r, f: (n, 3)); returns how many were done in total.

    ``st`` is updated in place, ``out`` receives one row per sample. Returns fewer than
    ``len(p_r)`` when the ring buffer is full (the caller grows it and calls again from there).
    """
    par, dscale, wc, p0 = st.par, st.dscale, st.wc, st.p0
    ist, wsum, hist, rf, adiag = st.ist, st.wsum, st.hist, st.rf, st.adiag
    ring_x, ring_ls, ring_flag, ring_du, ring_z = st.ring_x, st.ring_ls, st.ring_flag, st.ring_du, st.ring_z
    out_p, out_du, out_e, out_kappa = out.p_m, out.du, out.e, out.kappa
    out_theta, out_band, out_valid, out_cond = out.theta_I, out.band, out.valid, out.cond
    det_k, det_kappa = out.det_k, out.det_kappa
    t = par[P_T]
    kv = par[P_KV]
    bv = par[P_BV]
    du_max = t / par[P_TH]
    xh = par[P_XH]
    amp = par[P_A]
    u_win = par[P_U]
    reseed = par[P_RESEED] != 0.0
    cap = ring_du.shape[0]
    virtual = not math.isinf(kv)
    gain_now = kv + 2.0 * bv / t
    gain_prev = kv - 2.0 * bv / t
    z = np.empty(NA)
    seff = np.empty((3, 3))
    dp = np.empty(3)
    psi = np.empty(NR)
    phi = np.empty(3)
    xv = np.empty(NA)
    ft = np.empty(3)
    cond1 = np.empty(1)
    n = p_r.shape[0]
    for loc in range(start, n):
        k = ist[S_K]
        if k - ist[S_KAPPA] + 1 > cap:
            return loc
        slot = k % cap
        # Virtual soft effector, eq. (2)-(3) through the bilinear transform.
        for a in range(3):
            if not virtual:
                dp[a] = 0.0
            elif k == 0:
                dp[a] = f[loc, a] / kv
            else:
                dp[a] = (f[loc, a] + hist[4, a] - gain_prev * hist[2, a]) / gain_now
            out_p[loc, a] = p_r[loc, a] + dp[a]
        du = 0.0
        e = np.nan
        out_kappa[loc] = -1
        if k >= 2:
            # Regressors in the difference basis (model.py), eq. (9)-(10).
            dist2 = 0.0
            for a in range(3):
                d1r = p_r[loc, a] - hist[0, a]
                d1r_prev = hist[0, a] - hist[1, a]
                d1v = dp[a] - hist[2, a]
                d1v_prev = hist[2, a] - hist[3, a]
                d1 = d1r + d1v
                dist2 += d1 * d1
                q_k = (p_r[loc, a] - p0[a]) + dp[a]
                q_1 = (hist[0, a] - p0[a]) + hist[2, a]
                q_2 = (hist[1, a] - p0[a]) + hist[3, a]
                psi[1 + a] = 0.25 * (q_k + q_2) + 0.5 * q_1
                psi[4 + a] = 0.5 * ((p_r[loc, a] - hist[1, a]) + (dp[a] - hist[3, a]))
                psi[7 + a] = (d1r - d1r_prev) + (d1v - d1v_prev)
                phi[a] = f[loc, a] + 2.0 * hist[4, a] + hist[5, a]
            psi[0] = 1.0
            du = min(du_max, math.sqrt(dist2) / xh)  # eq. (25)
            # kappa(k), eq. (29): largest j < k with sum du[j+1..k] >= U (Neumaier sums).
            j = ist[S_KAPPA]
            s, comp = _neumaier_add(wsum[0], wsum[1], du)
            while j + 1 < k:
                nxt = ring_du[(j + 1) % cap]
                s2, c2 = _neumaier_add(s, comp, -nxt)
                if s2 + c2 >= u_win:
                    s, comp = s2, c2
                    j += 1
                else:
                    break
            wsum[0] = s
            wsum[1] = comp
            ist[S_KAPPA] = j
            has_kappa = s + comp >= u_win
            if has_kappa:
                out_kappa[loc] = j
            # e[k], eq. (33), against the estimate at kappa(k).
            if has_kappa and j >= ist[S_RESET] and ring_flag[j % cap] == CODE_S_PD:
                js = j % cap
                # [V | Theta_s]^T psi in one pass: psi^T R^-1 psi = ||V^T psi||^2, Theta_s^T psi.
                for m in range(NA):
                    xv[m] = 0.0
                for i in range(NR):
                    pi = psi[i]
                    for m in range(NA):
                        xv[m] += pi * ring_x[js, i, m]
                den = 0.0
                for m in range(NR):
                    den += xv[m] * xv[m]
                for a in range(3):
                    ft[a] = phi[a] - xv[NR + a]
                num = 0.0
                for a in range(3):
                    acc = ft[a]
                    for b in range(a):
                        acc -= ring_ls[js, a, b] * ft[b]
                    ft[a] = acc / ring_ls[js, a, a]
                    num += ft[a] * ft[a]
                e = num / (amp * den)
            # Detection: e > 1 on every sample of kappa(k_c)+1 .. k_c.
            if e > 1.0:
                if has_kappa and ist[S_LAST_NOT] <= j:
                    nd = ist[S_NDET]
                    det_k[nd] = k
                    det_kappa[nd] = j
                    ist[S_NDET] = nd + 1
                    ist[S_RESET] = k
                    ist[S_LAST_NOT] = k
                    ist[S_NMOV] = 0
                    rf[:, :] = 0.0
                    adiag[:] = 0.0
                    if reseed:
                        for i in range(j + 1, k):
                            di = ring_du[i % cap]
                            if di > 0.0:
                                for m in range(NA):
                                    z[m] = ring_z[i % cap, m]
                                _add_sample(rf, adiag, z, di)
                                ist[S_NMOV] += 1
            else:
                ist[S_LAST_NOT] = k
            # Speed-dependent forgetting, eq. (24), (26)-(28), on the factor.
            for m in range(NR):
                ring_z[slot, m] = psi[m]
            for a in range(3):
                ring_z[slot, NR + a] = phi[a]
            if du > 0.0:
                for m in range(NA):
                    z[m] = ring_z[slot, m]
                _add_sample(rf, adiag, z, du)
                ist[S_NMOV] += 1
        out_du[loc] = du
        out_e[loc] = e
        ring_du[slot] = du
        flag = 0
        cond1[0] = np.inf
        if ist[S_NMOV] >= MIN_MOVING:
            flag = _estimate_from_factor(
                rf, adiag, par, dscale, wc, ring_x, ring_ls, slot, seff, out_theta, out_band, loc, cond1
            )
        ring_flag[slot] = flag
        out_valid[loc] = flag > 0
        out_cond[loc] = cond1[0]
        if flag == 0:
            for i in range(NR):
                for a in range(3):
                    out_theta[loc, i, a] = np.nan
                    out_band[loc, i, a] = np.nan
        for a in range(3):
            hist[1, a] = hist[0, a]
            hist[0, a] = p_r[loc, a]
            hist[3, a] = hist[2, a]
            hist[2, a] = dp[a]
            hist[5, a] = hist[4, a]
            hist[4, a] = f[loc, a]
        ist[S_K] = k + 1
    return int(n)


@njit(cache=True, nogil=True, fastmath={"contract", "reassoc"})
def _neumaier_add(s: float, comp: float, x: float) -> tuple[float, float]:
    """Compensated running sum: (s, comp) + x, so a sliding window does not drift."""
    t = s + x
    if abs(s) >= abs(x):
        comp += (s - t) + x
    else:
        comp += (x - t) + s
    return t, comp
