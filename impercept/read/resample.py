"""Bring possibly jittered samples onto one uniform grid, refusing to bridge gaps."""

from __future__ import annotations

import numpy as np

from impercept.errors import InputError
from impercept.records import UNIFORM_RTOL, Recording, Streams

__all__ = ["MAX_GAP_PERIODS", "MIN_SAMPLES", "resample_uniform"]

MAX_GAP_PERIODS = 3.5
"""An interval longer than this many periods is a gap: never interpolated across."""
MIN_SAMPLES = 13
"""Two samples of history, then the 10 moving samples a first estimate needs, then one to test."""


def resample_uniform(streams: Streams) -> Recording:
    """Uniform samples from ``streams``.

    Uniform already (every interval within UNIFORM_RTOL = 0.1% of the mean): used as they are, period
    = (t_end - t_0) / (N - 1). Otherwise: period = median interval, and positions and forces are
    linearly interpolated onto t_0 + k period. An interval longer than MAX_GAP_PERIODS periods
    is refused with the rows around it.
    """
    t = streams.time_s
    n = t.shape[0]
    src = streams.source
    if n < MIN_SAMPLES:
        raise InputError(
            f"{src}: only {n} samples; the estimator needs at least {MIN_SAMPLES} "
            "(2 of history, 10 moving, 1 to test)"
        )
    dt = np.diff(t)
    mean = float((t[-1] - t[0]) / (n - 1))
    jitter = float(np.max(np.abs(dt - mean)))
    details = dict(streams.details)
    if jitter <= UNIFORM_RTOL * mean:  # every interval within 0.1% of the mean: no gap, no median needed
        details["resampling"] = {"method": "none (uniform)", "period_s": mean, "max_jitter_s": jitter}
        return Recording(src, t, streams.p_r_m, streams.f_N, mean, details)
    median = float(np.median(dt))
    gaps = np.flatnonzero(dt > MAX_GAP_PERIODS * median)
    if gaps.size:
        i = int(gaps[0])
        raise InputError(
            f"{src}: gap of {dt[i]:.6g} s ({dt[i] / median:.0f} periods of {median:.6g} s) between "
            f"{streams.row_name} {streams.rows[i]} (t={t[i]:.6f} s) and {streams.row_name} "
            f"{streams.rows[i + 1]} (t={t[i + 1]:.6f} s); impercept does not interpolate across gaps: "
            "split the log there"
        )
    m = int(np.floor((t[-1] - t[0]) / median + 1e-9)) + 1
    grid = t[0] + np.arange(m) * median
    p = np.column_stack([np.interp(grid, t, streams.p_r_m[:, a]) for a in range(3)])
    f = np.column_stack([np.interp(grid, t, streams.f_N[:, a]) for a in range(3)])
    details["resampling"] = {
        "method": "linear interpolation onto t0 + k T, T = median interval",
        "period_s": median,
        "max_jitter_s": jitter,
        "input_samples": n,
        "output_samples": m,
    }
    return Recording(src, grid, p, f, median, details)
