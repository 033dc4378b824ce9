"""The paper's model as pure functions and constants, shared by both estimator implementations.

Bilinear regression model, eq. (8)-(13) of the paper::

    phi[k] = f[k] + 2 f[k-1] + f[k-2]                      (9)
    psi[k] = [1, p[k], p[k-1], p[k-2]]                      (10)
    phi[k] = Theta^T psi[k],  Theta = Tm Theta_I            (8), (11)

Reparametrisation (ALGORITHM.md, "Numerics"). In the paper's basis the normal matrix R has a
condition number of about 1e11 at 1 kHz (Tm holds 4/T^2 and psi[k], psi[k-1], psi[k-2] are
nearly collinear). Both implementations therefore work in the constant basis::

    psi_s[k] = D Tm^T psi_rel[k]
             = [1, (q[k] + 2 q[k-1] + q[k-2]) / 4, (q[k] - q[k-2]) / 2, q[k] - 2 q[k-1] + q[k-2]]
    q[k]     = p[k] - p0                  (p0 = first real position: only moves c)
    D        = diag(1/4, 1/4 I3, T/4 I3, T^2/4 I3)

i.e. the mean position and the first and second differences, each computed from differences of
the inputs (never by subtracting large absolute positions). Then ``phi = Theta_s^T psi_s``
with ``Theta_I(rel) = D Theta_s`` exactly, ``G = Tm^-1 R^-1 Tm^-T = D R_s^-1 D``, and the offset
is carried back to the base frame as ``c = c0 - K p0``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "AXES",
    "ELEMENT_NAMES",
    "N_REG",
    "basis_scale",
    "element_index",
    "offset_band_weights",
    "t1_matrix",
    "tm_matrix",
]

N_REG = 10
"""Regressors per force component: 1 offset + 3 positions x (K, B, M)."""

AXES = ("x", "y", "z")


def _names() -> tuple[str, ...]:
    names = [f"c_{a}" for a in AXES]
    for group in ("K", "B", "M"):
        names += [f"{group}_{a}{b}" for a in AXES for b in AXES]
    return tuple(names)


ELEMENT_NAMES = _names()
"""Every element of Theta_I in file order: c_x..c_z, K_xx, K_xy, ..., M_zz (``K_xy`` is K[x, y])."""


def element_index(name: str) -> tuple[int, int]:
    """(row i, column a) of Theta_I for an element name such as ``K_zz`` or ``c_y``.

    Theta_I[0, a] = c_a and Theta_I[1 + 3g + b, a] = X[a, b] for X in (K, B, M), g = 0, 1, 2.
    """
    group, _, axes = name.partition("_")
    try:
        if group == "c" and len(axes) == 1:
            return 0, AXES.index(axes)
        g = ("K", "B", "M").index(group)
        if len(axes) != 2:
            raise ValueError(name)
        a, b = AXES.index(axes[0]), AXES.index(axes[1])
    except ValueError:
        raise KeyError(f"unknown element {name!r}; elements are {', '.join(ELEMENT_NAMES)}") from None
    return 1 + 3 * g + b, a


def t1_matrix(period_s: float) -> NDArray[np.float64]:
    """T1 of eq. (7): rows map (K, B, M) to the coefficients of p[k], p[k-1], p[k-2]."""
    t = period_s
    return np.array([[1.0, 2.0 / t, 4.0 / t**2], [2.0, 0.0, -8.0 / t**2], [1.0, -2.0 / t, 4.0 / t**2]])


def tm_matrix(period_s: float) -> NDArray[np.float64]:
    """Tm of eq. (12): blockdiag(4, kron(T1, I3)), so that Theta = Tm Theta_I (10x10)."""
    tm = np.zeros((N_REG, N_REG))
    tm[0, 0] = 4.0
    tm[1:, 1:] = np.kron(t1_matrix(period_s), np.eye(3))
    return tm


def basis_scale(period_s: float) -> NDArray[np.float64]:
    """Diagonal of D (10,): Theta_I(rel) = D Theta_s and G = D R_s^-1 D."""
    t = period_s
    return np.array([0.25] + [0.25] * 3 + [t / 4.0] * 3 + [t * t / 4.0] * 3)


def offset_band_weights(period_s: float, p0_m: NDArray[np.float64]) -> NDArray[np.float64]:
    """w (10,) with c_a = w . Theta_s[:, a] for the base-frame offset c = c0 - K p0.

    The band of c_a is then sqrt(A S_aa w^T R_s^-1 w).
    """
    d = basis_scale(period_s)
    w = np.zeros(N_REG)
    w[0] = d[0]
    w[1:4] = -np.asarray(p0_m, dtype=np.float64) * d[1]
    return w
