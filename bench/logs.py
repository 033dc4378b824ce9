"""Synthetic logs for the benchmarks: a hand moving a tip against a spring, with sensor noise."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray


def spring_log(n: int, period_s: float = 1e-3, seed: int = 0) -> tuple[NDArray[np.float64], ...]:
    """(time_s, p_r_m, f_N) of n samples: smooth 3-D motion, 300/500/200 N/m, 0.02 N noise."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) * period_s
    freqs = np.array([1.3, 0.7, 2.1])
    p = np.array([0.3, 0.1, 0.2]) + 0.01 * np.sin(2 * np.pi * freqs * t[:, None] + np.array([0.0, 1.0, 2.0]))
    k = np.diag([300.0, 500.0, 200.0])
    f = (p - np.array([0.3, 0.1, 0.2])) @ k.T + 0.02 * rng.standard_normal((n, 3))
    return t, p, f
