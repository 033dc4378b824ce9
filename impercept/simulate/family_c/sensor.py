"""Family C's force sensor: a first-order low-pass, the tool's inertia, a slowly wandering
offset and white noise; no quantisation (family B quantises to 1/64 N and drifts linearly).

The strain gauges and their amplifier are a first-order low-pass of bandwidth f_c:
tau dy/dt = u - y, tau = 1 / (2 pi f_c), integrated exactly over each step,
y_k = y_{k-1} + (1 - exp(-dt / tau)) (u_k - y_{k-1}); the filtered signal is then sampled. The
offset is a constant (the zero the sensor was tared to) plus an Ornstein-Uhlenbeck wander
(thermal drift) of time constant ``drift_tau_s``, its stationary standard deviation
``drift_N``.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

__all__ = ["low_pass", "sensor_offset"]


@njit(cache=True)
def low_pass(u: NDArray[np.float64], dt: float, bandwidth_hz: float) -> NDArray[np.float64]:
    """y (M, 3): u (M, 3) through tau dy/dt = u - y from y = 0, tau = 1 / (2 pi bandwidth)."""
    alpha = 1.0 - math.exp(-dt * 2.0 * math.pi * bandwidth_hz)
    y = np.empty_like(u)
    acc = np.zeros(u.shape[1])
    for k in range(u.shape[0]):
        acc += alpha * (u[k] - acc)
        y[k] = acc
    return y


def sensor_offset(
    n: int, period_s: float, rng: np.random.Generator, bias_N: float, drift_N: float, drift_tau_s: float
) -> NDArray[np.float64]:
    """(n, 3) [N]: a constant offset uniform in +-bias_N per axis plus an exact discretisation
    of the Ornstein-Uhlenbeck process of time constant drift_tau_s and deviation drift_N."""
    a = math.exp(-period_s / drift_tau_s)
    kick = drift_N * math.sqrt(1.0 - a * a) * rng.standard_normal((n, 3))
    walk = np.empty((n, 3))
    walk[0] = drift_N * rng.standard_normal(3)
    for k in range(1, n):
        walk[k] = a * walk[k - 1] + kick[k]
    out: NDArray[np.float64] = rng.uniform(-bias_N, bias_N, 3) + walk
    return out
