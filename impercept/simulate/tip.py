"""The pieces both contact integrators share (numba): the arm driven by the hand, and the
stick-slip bristle of Coulomb friction."""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

__all__ = ["arm_step", "bristle"]


@njit(cache=True)
def bristle(
    x: NDArray[np.float64], anchor: NDArray[np.float64], k_br: float, limit: float, slide: float
) -> tuple[float, float, float]:
    """Bristle force (x, y) [N] applied by the tip; drags ``anchor`` (2,) [m] along where it
    exceeds ``limit`` [N] (mu times the normal force), adding the distance dragged to ``slide``
    [m] (returned)."""
    tx = k_br * (x[0] - anchor[0])
    ty = k_br * (x[1] - anchor[1])
    mag = math.sqrt(tx * tx + ty * ty)
    if mag > limit:
        if mag > 0.0:
            ax = x[0] - tx / mag * limit / k_br
            ay = x[1] - ty / mag * limit / k_br
            slide += math.sqrt((ax - anchor[0]) ** 2 + (ay - anchor[1]) ** 2)
            anchor[0] = ax
            anchor[1] = ay
        tx = k_br * (x[0] - anchor[0])
        ty = k_br * (x[1] - anchor[1])
    return tx, ty, slide


@njit(cache=True)
def arm_step(
    x: NDArray[np.float64], v: NDArray[np.float64], acc: NDArray[np.float64],
    x_d: NDArray[np.float64], v_d: NDArray[np.float64], f_ext: NDArray[np.float64], i: int,
    f_env: NDArray[np.float64], hand: NDArray[np.float64], dt: float,
) -> None:  # fmt: skip
    """One explicit Euler substep of the tip (mass m_tip, arm damping b_arm) pulled by the hand's
    impedance (k_hand, b_hand) towards x_d[i], v_d[i], plus f_ext[i], against f_env (3,) [N];
    hand = [m_tip, k_hand, b_hand, b_arm, ...]. Updates x, v, acc (3,) in place."""
    m_tip, k_hand, b_hand, b_arm = hand[0], hand[1], hand[2], hand[3]
    for a in range(3):
        f_hand = k_hand * (x_d[i, a] - x[a]) + b_hand * (v_d[i, a] - v[a]) + f_ext[i, a]
        acc[a] = (f_hand - f_env[a] - b_arm * v[a]) / m_tip
        v[a] += acc[a] * dt
        x[a] += v[a] * dt
