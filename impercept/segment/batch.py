"""A batch estimate over all the samples of a segment, with the paper's uncertainty measure.

The log is recorded, so a segment's whole data are available: equal weights 1/n over its
samples (n with du > 0) instead of the forgetting weights, then the same quantities as on-line:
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
    psi_s: NDArray[np.float64],
    phi: NDArray[np.float64],
    *,
    period_s: float,
    p0_m: NDArray[np.float64],
    a_param: float,
    s0_N: float,
) -> BatchEstimate | None:
    """Equal-weight least squares of phi (n, 3) on psi_s (n, 10); None if not determined."""
    n = psi_s.shape[0]
    if n < MIN_MOVING:
        return None
    w = 1.0 / np.sqrt(n)
    a = psi_s * w
    b = phi * w
    u = np.linalg.qr(a, mode="r")
    if not np.all(np.abs(np.diag(u)) > 1e-12 * np.sqrt(np.sum(a * a, axis=0))):
        return None
    theta_s, *_ = np.linalg.lstsq(a, b, rcond=None)
    resid = b - a @ theta_s
    s_eff = resid.T @ resid + s0_N**2 * np.eye(3)
    d = basis_scale(period_s)
    uinv = np.linalg.inv(u)
    rs_inv = uinv @ uinv.T  # R_s^-1
    # Theta_I in the base frame: H D Theta_s with H moving the offset, c = c0 - K p0.
    h = np.diag(d)
    h[0, :] = offset_band_weights(period_s, p0_m)
    theta = h @ theta_s
    g = h @ rs_inv @ h.T
    band = np.sqrt(np.maximum(0.0, a_param * np.outer(np.diag(g), np.diag(s_eff))))
    assert theta.shape == (N_REG, 3)
    return BatchEstimate(theta, band, s_eff, g, n)
