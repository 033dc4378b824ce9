"""Analytic excitation signals for the tests: smooth multi-sine motion and its derivatives."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

FREQS_HZ = np.array([[0.7, 1.9, 3.1], [0.9, 2.3, 2.9], [1.1, 1.7, 3.7]])  # per axis
AMPS_M = np.array([[6e-3, 3e-3, 1.5e-3], [5e-3, 3e-3, 2e-3], [6e-3, 2e-3, 1.5e-3]])


def multisine(
    n: int, period_s: float = 1e-3, origin_m: tuple[float, float, float] = (0.3, 0.1, 0.2), scale: float = 1.0
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """(time_s (n,), p (n, 3), dp/dt (n, 3), d2p/dt2 (n, 3)), analytic."""
    t = np.arange(n) * period_s
    w = 2 * np.pi * FREQS_HZ  # (3 axes, 3 components)
    ph = np.arange(9).reshape(3, 3) * 0.7
    arg = t[:, None, None] * w[None] + ph[None]
    amp = AMPS_M[None] * scale
    p = np.asarray(origin_m) + np.sum(amp * np.sin(arg), axis=2)
    v = np.sum(amp * w * np.cos(arg), axis=2)
    a = -np.sum(amp * w**2 * np.sin(arg), axis=2)
    return t, p, v, a
