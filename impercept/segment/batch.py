"""A batch estimate over all the samples of a segment, with the paper's uncertainty measure.

The log is recorded, so a segment's whole data are available: equal weights 1/n over its
samples (n with du > 0) instead of the forgetting weights, then the same quantities as on-line
(from the segment's square-root factor, segment/factor.py):
Theta = R^-1 Q (16), S = F - Q^T R^-1 Q (17) (as the residual's weighted sum), and bands
sqrt(A (S + S0^2 I)_aa G_ii) with G = Tm^-1 R^-1 Tm^-T (22, corrected).
"""

from __future__ import annotations

import dataclasses

import numpy as np
from numpy.typing import NDArray

from impercept.estimate.kernel import MIN_MOVING
from impercept.estimate.model import N_REG, basis_scale, offset_band_weights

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
    ua = u[:N_REG, :N_REG]
    col = np.sqrt(np.sum(u[:, :N_REG] ** 2, axis=0))  # column norms of the data matrix
    if not np.all(np.abs(ua.diagonal()) > 1e-12 * col):
        return None
    uinv = np.linalg.solve(ua, np.eye(N_REG))  # U_aa^-1 (no pivoting on a triangular matrix)
    theta_s = uinv @ u[:N_REG, N_REG:]  # (16) in square-root form
    ub = u[N_REG:, N_REG:]
    s_eff = ub.T @ ub / n + s0_N**2 * np.eye(3)  # (17) + S0^2 I
    # Theta_I in the base frame: H D Theta_s with H moving the offset, c = c0 - K p0;
    # G = H D R_s^-1 D H^T with R_s^-1 = n U_aa^-1 U_aa^-T.
    d = basis_scale(period_s)[:, None]
    w = offset_band_weights(period_s, p0_m)
    theta = d * theta_s
    theta[0] = w @ theta_s
    hu = d * uinv
    hu[0] = w @ uinv
    g = n * (hu @ hu.T)
    band = np.sqrt(np.maximum(0.0, a_param * np.outer(g.diagonal(), s_eff.diagonal())))
    assert theta.shape == (N_REG, 3)
    return BatchEstimate(theta, band, s_eff, g, n)
