"""The loose candidates' scan (refine.loose_candidates) in one compiled pass over the e series.

kappa(k) at the first k of every stretch where e > threshold held over kappa(k)+1 .. k: with
last_bad[k] the last j <= k where not e[j] > threshold (NaN counts as not above), a stretch
holds at k when kappa(k) >= 0 and last_bad[k] <= kappa(k); each stretch's first k gives its
kappa(k). The same indices as the numpy expression it replaces, without its six N-long arrays.
"""

from __future__ import annotations

import numpy as np
from numba import njit
from numpy.typing import NDArray

__all__ = ["loose_starts"]


@njit(cache=True, nogil=True)
def _starts(e: NDArray[np.float64], kap: NDArray[np.int64], threshold: float) -> NDArray[np.int64]:
    out = np.empty(e.shape[0], dtype=np.int64)
    m = 0
    last_bad = -1
    before = False
    for k in range(e.shape[0]):
        if not e[k] > threshold:
            last_bad = k
        holds = kap[k] >= 0 and last_bad <= kap[k]
        if holds and not before:
            out[m] = kap[k]
            m += 1
        before = holds
    return out[:m]


def loose_starts(e: NDArray[np.float64], kappa: NDArray[np.int64], threshold: float) -> NDArray[np.int64]:
    """Sorted unique kappa(k) of the first k of each stretch (module doc); e (N,), kappa (N,)."""
    got = _starts(np.ascontiguousarray(e, dtype=np.float64), np.ascontiguousarray(kappa, dtype=np.int64),
                  float(threshold))  # fmt: skip
    return np.unique(got).astype(np.int64)
