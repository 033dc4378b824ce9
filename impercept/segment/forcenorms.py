"""|f[k] - f0| over a log's forces, equal to numpy's bit for bit, without its temporaries.

np.linalg.norm(f - f0, axis=1) forms d = f[k] - f0 per component, then sqrt((d0 d0 + d1 d1) + d2 d2)
(the squares reduced along the row in order). The hour-long log's force scale takes this over
3.6 M samples each time the free level moves; one compiled pass gives the same numbers.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

__all__ = ["deviation_norms"]


@njit(cache=True, nogil=True)
def _norms(f: NDArray[np.float64], f0: NDArray[np.float64], out: NDArray[np.float64]) -> None:
    for k in range(f.shape[0]):
        acc = 0.0
        for a in range(f.shape[1]):
            d = f[k, a] - f0[a]
            acc = d * d if a == 0 else acc + d * d
        out[k] = math.sqrt(acc)


def deviation_norms(
    f: NDArray[np.float64], f0: NDArray[np.float64], out: NDArray[np.float64] | None = None
) -> NDArray[np.float64]:
    """np.linalg.norm(f - f0, axis=1) of forces f (n, m) about f0 (m,), float64 (into ``out`` (n,)
    if given)."""
    f = np.asarray(f, dtype=np.float64)
    f0 = np.ascontiguousarray(np.broadcast_to(np.asarray(f0, dtype=np.float64), (f.shape[1],)))
    out = np.empty(f.shape[0]) if out is None else out
    assert out.shape == (f.shape[0],) and out.dtype == np.float64
    if f.shape[1] == 0:
        out[:] = 0.0
        return out
    _norms(f, f0, out)
    return out
