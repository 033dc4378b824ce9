"""ALGORITHM.md evaluated literally in 50-digit arithmetic (mpmath), in the paper's own basis.

Independent of impercept's code: psi is eq. (10) with absolute positions (p0 = 0), Theta =
R^-1 Q, Theta_I = Tm^-1 Theta, G = Tm^-1 R^-1 Tm^-T, all in high precision. Only samples
without any detection are supported (the tests check that none happened).
"""

from __future__ import annotations

from collections.abc import Sequence

import mpmath as mp
import numpy as np
from numpy.typing import NDArray

DPS = 50


def _mat(rows: int, cols: int) -> list[list[mp.mpf]]:
    return [[mp.mpf(0) for _ in range(cols)] for _ in range(rows)]


def mp_estimates(  # noqa: C901, PLR0912 - literal on purpose
    time_s: NDArray[np.float64],
    p_r: NDArray[np.float64],
    f: NDArray[np.float64],
    *,
    Kv: float,
    Bv: float,
    TH: float,
    XH: float,
    A: float,
    S0: float,
    at: Sequence[int],
) -> dict[int, dict[str, NDArray[np.float64]]]:
    """Theta_I (10x3), band (10x3), S (3x3) and the matrices needed for e, at each k in ``at``."""
    with mp.workdps(DPS):
        n = len(time_s)
        period = (mp.mpf(time_s[-1]) - mp.mpf(time_s[0])) / (n - 1)
        kv = mp.inf if np.isinf(Kv) else mp.mpf(Kv)
        bv = mp.mpf(Bv)
        gain_now = kv + 2 * bv / period if kv != mp.inf else None
        gain_prev = kv - 2 * bv / period if kv != mp.inf else None
        # Virtual displacement, eq. (2)-(3).
        dp = [[mp.mpf(0)] * 3 for _ in range(n)]
        if kv != mp.inf:
            for a in range(3):
                dp[0][a] = mp.mpf(f[0, a]) / kv
            for k in range(1, n):
                for a in range(3):
                    dp[k][a] = (mp.mpf(f[k, a]) + mp.mpf(f[k - 1, a]) - gain_prev * dp[k - 1][a]) / gain_now
        p = [[mp.mpf(p_r[k, a]) + dp[k][a] for a in range(3)] for k in range(n)]
        t1 = mp.matrix(
            [[1, 2 / period, 4 / period**2], [2, 0, -8 / period**2], [1, -2 / period, 4 / period**2]]
        )
        tm = mp.zeros(10, 10)
        tm[0, 0] = 4
        for bi in range(3):
            for bj in range(3):
                for a in range(3):
                    tm[1 + 3 * bi + a, 1 + 3 * bj + a] = t1[bi, bj]
        tm_inv = tm**-1
        R = _mat(10, 10)
        Q = _mat(10, 3)
        F = _mat(3, 3)
        out: dict[int, dict[str, NDArray[np.float64]]] = {}
        wanted = set(at)
        th = mp.mpf(TH)
        xh = mp.mpf(XH)
        for k in range(2, max(at) + 1):
            dist = mp.sqrt(sum((p[k][a] - p[k - 1][a]) ** 2 for a in range(3)))
            du = min(period / th, dist / xh)
            r = mp.mpf(2) ** (-du)
            psi = [mp.mpf(1)] + p[k] + p[k - 1] + p[k - 2]
            phi = [mp.mpf(f[k, a]) + 2 * mp.mpf(f[k - 1, a]) + mp.mpf(f[k - 2, a]) for a in range(3)]
            w = 1 - r
            for i in range(10):
                wi = w * psi[i]
                Ri = R[i]
                for j in range(10):
                    Ri[j] = r * Ri[j] + wi * psi[j]
                Qi = Q[i]
                for a in range(3):
                    Qi[a] = r * Qi[a] + wi * phi[a]
            for a in range(3):
                for b in range(3):
                    F[a][b] = r * F[a][b] + w * phi[a] * phi[b]
            if k in wanted:
                Rm = mp.matrix(R)
                Qm = mp.matrix(Q)
                Fm = mp.matrix(F)
                Rinv = Rm**-1
                theta = Rinv * Qm  # eq. (16)
                S = Fm - Qm.T * theta  # eq. (17)
                theta_i = tm_inv * theta
                G = tm_inv * Rinv * tm_inv.T
                seff = S + mp.mpf(S0) ** 2 * mp.eye(3)
                band = np.array(
                    [
                        [float(mp.sqrt(max(mp.mpf(0), A * seff[a, a] * G[i, i]))) for a in range(3)]
                        for i in range(10)
                    ]
                )

                def e_of(kk: int, theta=theta, seff=seff, Rinv=Rinv) -> float:
                    """e[kk] of eq. (33) against this instant's estimate (kk > this instant)."""
                    with mp.workdps(DPS):
                        psi_k = mp.matrix([mp.mpf(1)] + p[kk] + p[kk - 1] + p[kk - 2])
                        phi_k = mp.matrix([mp.mpf(f[kk, a]) + 2 * mp.mpf(f[kk - 1, a]) + mp.mpf(f[kk - 2, a])
                                           for a in range(3)])  # fmt: skip
                        tilde = phi_k - theta.T * psi_k
                        num = (tilde.T * (seff**-1) * tilde)[0, 0]
                        den = (psi_k.T * Rinv * psi_k)[0, 0]
                        return float(num / (mp.mpf(A) * den))

                out[k] = {
                    "e_of": e_of,  # type: ignore[dict-item]
                    "theta_I": np.array([[float(theta_i[i, a]) for a in range(3)] for i in range(10)]),
                    "band": band,
                    "S": np.array([[float(S[a, b]) for b in range(3)] for a in range(3)]),
                    "cond_R": np.array(float(mp.norm(Rm, 1) * mp.norm(Rinv, 1))),
                    "R": np.array([[float(Rm[i, j]) for j in range(10)] for i in range(10)]),
                    "Q": np.array([[float(Qm[i, a]) for a in range(3)] for i in range(10)]),
                }
        return out
