"""What a log's numbers are like: force noise and position resolution, for report.json."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

__all__ = ["data_levels", "force_noise", "position_step"]


SAMPLE_BLOCKS = 20
BLOCK = 10_000


def _blocks_of(x: NDArray[np.float64], order: int) -> NDArray[np.float64]:
    """``order``-th differences of x (N, 3), from SAMPLE_BLOCKS blocks spread over a long log."""
    n = x.shape[0]
    if n <= SAMPLE_BLOCKS * BLOCK:
        return np.diff(x, order, axis=0)
    starts = np.linspace(0, n - BLOCK, SAMPLE_BLOCKS).astype(np.int64)
    return np.concatenate([np.diff(x[s : s + BLOCK], order, axis=0) for s in starts])


def _column_medians(x: NDArray[np.float64]) -> NDArray[np.float64]:
    out: NDArray[np.float64] = np.median(x, axis=0)
    return out


def force_noise(
    f_N: NDArray[np.float64],
    column_medians: Callable[[NDArray[np.float64]], NDArray[np.float64]] = _column_medians,
) -> NDArray[np.float64]:
    """Per-axis white-noise level (3,) [N]: 1.4826 MAD of the second difference / sqrt(6).

    The second difference removes anything smooth (contact forces, a hand's motion), and of
    white noise of standard deviation s it leaves 6 s^2; the MAD ignores the odd spike. Long
    logs are sampled in 20 blocks of 10,000 samples. ``column_medians``: np.median(x, axis=0)
    or a function giving the same numbers (segment/medians.py ``median_columns``, quicker).
    """
    if f_N.shape[0] < 3:
        return np.full(3, np.nan)
    d2 = _blocks_of(f_N, 2)
    mad = column_medians(np.abs(d2 - column_medians(d2)))
    out: NDArray[np.float64] = 1.4826 * mad / np.sqrt(6.0)
    return out


def position_step(p_m: NDArray[np.float64]) -> NDArray[np.float64]:
    """Per-axis smallest step the positions make (3,) [m]: the 5th percentile of the nonzero
    |differences| (encoder resolution, or the log's rounding); NaN for an axis that never moves."""
    out = np.full(3, np.nan)
    d = np.abs(_blocks_of(p_m, 1))
    for a in range(3):
        nz = d[:, a][d[:, a] > 0]
        if nz.size:
            out[a] = float(np.percentile(nz, 5))
    return out


def data_levels(p_r_m: NDArray[np.float64], f_N: NDArray[np.float64]) -> dict[str, list[float | None]]:
    """{"force_noise_N": (3,), "position_step_m": (3,)} as JSON-ready lists (None for NaN)."""

    def clean(v: NDArray[np.float64]) -> list[float | None]:
        return [float(x) if np.isfinite(x) else None for x in v]

    return {"force_noise_N": clean(force_noise(f_N)), "position_step_m": clean(position_step(p_r_m))}
