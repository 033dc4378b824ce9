"""Regressors of every sample at once (numpy), for batch estimates over whole segments.

The same basis as the on-line kernel (model.py), computed from differences of the inputs:
psi_s = [1, (q_k + 2 q_k-1 + q_k-2)/4, (q_k - q_k-2)/2, q_k - 2 q_k-1 + q_k-2], q = p - p0,
phi = f_k + 2 f_k-1 + f_k-2, eq. (9)-(10).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from impercept.estimate.model import N_REG

__all__ = ["regressors"]


def regressors(
    p_r_m: NDArray[np.float64], dp_m: NDArray[np.float64], f_N: NDArray[np.float64], p0_m: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """psi_s (N, 10) and phi (N, 3) for samples k = 2 .. N-1 of real positions, virtual
    displacements and forces (N, 3) each; rows 0 and 1 are zero (no history)."""
    n = p_r_m.shape[0]
    psi = np.zeros((n, N_REG))
    phi = np.zeros((n, 3))
    if n < 3:
        return psi, phi
    q = (p_r_m - p0_m) + dp_m
    d1r = np.diff(p_r_m, axis=0)  # p_r[k] - p_r[k-1], k = 1 .. N-1
    d1v = np.diff(dp_m, axis=0)
    psi[2:, 0] = 1.0
    psi[2:, 1:4] = 0.25 * (q[2:] + q[:-2]) + 0.5 * q[1:-1]
    psi[2:, 4:7] = 0.5 * ((p_r_m[2:] - p_r_m[:-2]) + (dp_m[2:] - dp_m[:-2]))
    psi[2:, 7:10] = (d1r[1:] - d1r[:-1]) + (d1v[1:] - d1v[:-1])
    phi[2:] = f_N[2:] + 2.0 * f_N[1:-1] + f_N[:-2]
    return psi, phi
