"""A curve too dense to draw sample by sample, as its min/max envelope per pixel column.

A 392 s window on a 1200-pixel-wide figure puts about 330 samples of a 1 kHz log into each
pixel column; drawn as one polyline, a 2 Hz force zig-zags up and down in every column and
paints a solid block, and every-n-th-sample thinning aliases it. Per column, the smallest and
the largest sample in it are what a screen can show: the envelope, filled between the two.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = ["column_envelope"]


def column_envelope(
    t: NDArray[np.float64], y: NDArray[np.float64], t0: float, t1: float, n_columns: int
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """(x, lo, hi): for each of ``n_columns`` equal spans of [t0, t1] that holds samples, its
    centre and the smallest and largest finite y of its samples (NaN where all are NaN).

    ``t`` is ascending; samples outside [t0, t1] are ignored. Columns without samples are left
    out, so a fill between lo and hi bridges them as a line would.
    """
    if n_columns < 1 or not t1 > t0:
        raise ValueError(f"need n_columns >= 1 and t1 > t0, got {n_columns}, [{t0}, {t1}]")
    lo_i, hi_i = np.searchsorted(t, [t0, t1], side="left")[0], np.searchsorted(t, t1, side="right")
    t, y = t[lo_i:hi_i], y[lo_i:hi_i]
    width = (t1 - t0) / n_columns
    col = np.minimum(((t - t0) / width).astype(np.intp), n_columns - 1)
    if col.size == 0:
        empty = np.empty(0)
        return empty, empty, empty
    starts = np.flatnonzero(np.r_[True, col[1:] != col[:-1]])  # first sample of each column
    # fmin/fmax skip NaN unless the whole column is NaN
    lo = np.fmin.reduceat(y, starts)
    hi = np.fmax.reduceat(y, starts)
    x = t0 + (col[starts] + 0.5) * width
    return x, lo, hi
