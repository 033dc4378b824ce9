"""The sponge of family C: a Kelvin-Voigt solid with an exponential static curve, touching the
tip through a unilateral contact (the step is stepping.sponge_step; here the static curve).

Static curve (the force at rest at an indentation u >= 0; tangent stiffness k0 at u = 0,
growing e-fold every d0 of indentation, as foams and soft tissue stiffen):

    F_s(u) = k0 d0 (exp(u / d0) - 1),   k(u) = dF_s/du = k0 exp(u / d0)

Kelvin-Voigt with a constant retardation time tau (the damper scales with the tangent
stiffness, c(u) = tau k(u)):

    F(u, du/dt) = F_s(u) + tau k(u) du/dt = F_s(u) + tau dF_s(u)/dt

The sponge's face is massless and can only push. While the tip is in contact the face follows
it (u = d, the tip's indentation); where that force would pull (the tip leaves faster than the
sponge recovers) the face separates and creeps back on its own, F = 0:
du/dt = -F_s(u) / (tau k(u)) = -(d0 / tau) (1 - exp(-u / d0)). Family B's sponge is a standard
linear solid clipped at zero force; family A's a cubic spring with a damper.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

__all__ = ["depth_for_force", "sponge_static"]


def sponge_static(u_m: NDArray[np.float64], k0: float, d0: float) -> NDArray[np.float64]:
    """F_s(u) = k0 d0 (exp(u / d0) - 1) [N] at indentations u [m] (0 where u <= 0)."""
    u = np.maximum(u_m, 0.0)
    out: NDArray[np.float64] = k0 * d0 * np.expm1(u / d0)
    return out


def depth_for_force(force_N: float, k0: float, d0: float) -> float:
    """The static indentation [m] at which the sponge pushes with ``force_N``: F_s^-1."""
    return d0 * math.log1p(force_N / (k0 * d0))
