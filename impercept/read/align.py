"""Two streams at their own rates onto one time axis, before the uniform resampling."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from impercept.errors import InputError

__all__ = ["align_streams"]


def align_streams(
    t_p: NDArray[np.float64],
    p: NDArray[np.float64],
    t_f: NDArray[np.float64],
    f: NDArray[np.float64],
    where: str,
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.int64]]:
    """(time, p, f, index) on the times of the faster stream within the span both cover; the
    slower stream is linearly interpolated there. Identical time axes pass through unchanged.
    ``index`` gives, for each sample, its message number in the faster stream."""
    lo, hi = max(t_p[0], t_f[0]), min(t_p[-1], t_f[-1])
    if not hi > lo:
        raise InputError(
            f"{where}: the position stream ({t_p[0]:.6f} to {t_p[-1]:.6f} s) and the force stream "
            f"({t_f[0]:.6f} to {t_f[-1]:.6f} s) do not overlap in time"
        )
    if t_p.shape == t_f.shape and np.array_equal(t_p, t_f):
        return t_p, p, f, np.arange(t_p.shape[0], dtype=np.int64)
    faster_is_force = t_f.shape[0] >= t_p.shape[0]
    t = t_f if faster_is_force else t_p
    keep = np.flatnonzero((t >= lo) & (t <= hi))
    grid = t[keep]
    if faster_is_force:
        p_on = np.column_stack([np.interp(grid, t_p, p[:, a]) for a in range(3)])
        return grid, p_on, f[keep], keep
    f_on = np.column_stack([np.interp(grid, t_f, f[:, a]) for a in range(3)])
    return grid, p[keep], f_on, keep
