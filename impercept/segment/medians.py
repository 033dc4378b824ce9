"""Medians equal to numpy's, bit for bit, without np.median's per-call overhead.

The median of n values is the middle one of them sorted (n odd), or the mean (a + b) / 2 of
the two middle ones a <= b (n even), as np.median forms it (np.mean of the two: their sum,
then divided by 2). Here the h = n // 2-th smallest comes from one partition (np.partition in
numba; from ``LARGE`` values on a compiled Hoare selection on a copy, ``_kth``; from ``QUICK``
on numpy's) and a is the largest of the values before it: the same values whatever the
algorithm, except where the order of equal values shows, which for floats is only +0 against
-0. So where a middle value is zero, or not finite, or any value is NaN (np.median's NaN rule),
or there are none, np.median itself is asked.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

__all__ = ["median", "median_columns", "median_mad"]


@njit(cache=True, nogil=True)
def _select(x: NDArray[np.float64]) -> tuple[float, bool]:  # pragma: no cover - compiled
    """(median of x (n,), whether it is np.median's without asking it: module doc)."""
    n = x.shape[0]
    if n == 0:
        return math.nan, False
    for v in x:
        if math.isnan(v):
            return math.nan, False
    h = n // 2
    part = np.partition(x, h)
    hi = part[h]
    if n % 2 == 1:
        return hi, hi != 0.0 and math.isfinite(hi)
    lo = part[0]
    for j in range(1, h):
        lo = max(lo, part[j])
    exact = lo != 0.0 and hi != 0.0 and math.isfinite(lo) and math.isfinite(hi)
    return (lo + hi) / 2.0, exact


@njit(cache=True, nogil=True)
def _select_columns(x: NDArray[np.float64]) -> tuple[NDArray[np.float64], bool]:  # pragma: no cover
    out = np.empty(x.shape[1])
    every = True
    for c in range(x.shape[1]):
        out[c], exact = _select(np.ascontiguousarray(x[:, c]))
        every = every and exact
    return out, every


LARGE = 64
"""From this many values on, the selection is ``_quick``'s (below, numba's np.partition costs
less than a call; it runs some 30 times slower than numpy's on a million values), and from
``QUICK`` on numpy's."""


@njit(cache=True, nogil=True)
def _pivot(a: NDArray[np.float64], lo: int, hi: int) -> float:  # pragma: no cover - compiled
    """The median of a[lo], a[mid], a[hi], those three put in order (a[hi] >= it stops the scans)."""
    mid = (lo + hi) >> 1
    if a[mid] < a[lo]:
        a[mid], a[lo] = a[lo], a[mid]
    if a[hi] < a[lo]:
        a[hi], a[lo] = a[lo], a[hi]
    if a[hi] < a[mid]:
        a[hi], a[mid] = a[mid], a[hi]
    return float(a[mid])


@njit(cache=True, nogil=True)
def _split(a: NDArray[np.float64], lo: int, hi: int, pivot: float) -> tuple[int, int]:  # pragma: no cover
    """Hoare's partition of a[lo .. hi] about pivot: (i, j) with a[lo .. j] <= pivot <= a[i .. hi]
    and a[j+1 .. i-1] == pivot."""
    i, j = lo, hi
    while i <= j:
        while a[i] < pivot:
            i += 1
        while pivot < a[j]:
            j -= 1
        if i <= j:
            a[i], a[j] = a[j], a[i]
            i += 1
            j -= 1
    return i, j


@njit(cache=True, nogil=True)
def _kth(a: NDArray[np.float64], k: int, budget: int) -> bool:  # pragma: no cover - compiled
    """Reorder a (n,) (no NaN) so that a[k] is its k-th smallest, a[:k] <= a[k] <= a[k+1:]
    (Hoare's selection, median-of-three pivots); False where it took more than ``budget``
    partition passes (a pathological order: the caller asks numpy instead)."""
    lo, hi = 0, a.shape[0] - 1
    while hi > lo:
        budget -= 1
        if budget < 0:
            return False
        i, j = _split(a, lo, hi, _pivot(a, lo, hi))
        if k <= j:
            hi = j
        elif k >= i:
            lo = i
        else:
            break
    return True


@njit(cache=True, nogil=True)
def _middle(a: NDArray[np.float64]) -> tuple[float, bool]:  # pragma: no cover - compiled
    """``_select`` of a scratch array a (n,), reordered in place by ``_kth``."""
    n = a.shape[0]
    if n == 0:
        return math.nan, False
    for v in a:
        if math.isnan(v):
            return math.nan, False
    h = n // 2
    if not _kth(a, h, 64 + 4 * int(math.log2(n + 1))):
        return math.nan, False
    hi = a[h]
    if n % 2 == 1:
        return hi, hi != 0.0 and math.isfinite(hi)
    lo = a[0]
    for j in range(1, h):
        lo = max(lo, a[j])
    exact = lo != 0.0 and hi != 0.0 and math.isfinite(lo) and math.isfinite(hi)
    return (lo + hi) / 2.0, exact


@njit(cache=True, nogil=True)
def _quick(x: NDArray[np.float64]) -> tuple[float, bool]:  # pragma: no cover - compiled
    """``_select`` of x (n,) by ``_middle`` on a copy (x is not changed)."""
    return _middle(x.copy())


@njit(cache=True, nogil=True)
def _quick_mad(x: NDArray[np.float64]) -> tuple[float, float, bool]:  # pragma: no cover - compiled
    """(median of x, median of |x - that median|, whether both are np.median's: module doc)."""
    a = x.copy()
    med, exact = _middle(a)
    if not exact:
        return math.nan, math.nan, False
    for j in range(x.shape[0]):
        a[j] = abs(x[j] - med)
    mad, exact = _middle(a)
    return med, mad, exact


@njit(cache=True, nogil=True)
def _quick_columns(x: NDArray[np.float64]) -> tuple[NDArray[np.float64], bool]:  # pragma: no cover
    """``_select_columns`` by ``_middle`` (one scratch column)."""
    out = np.empty(x.shape[1])
    a = np.empty(x.shape[0])
    every = True
    for c in range(x.shape[1]):
        for r in range(x.shape[0]):
            a[r] = x[r, c]
        out[c], exact = _middle(a)
        every = every and exact
    return out, every


QUICK = 4096
"""Below this many values (from ``LARGE`` on) the selection is ``_quick``'s, from it on numpy's
np.partition (its SIMD selection overtakes a compiled Hoare selection at some 3,000 values, as
the call's overhead stops mattering)."""


def _select_large(x: NDArray[np.float64]) -> tuple[float, bool]:
    """``_select`` of x (n >= LARGE,) with numpy's partition: the same values (module doc)."""
    n = x.shape[0]
    h = n // 2
    part = np.partition(x, h)
    hi = float(part[h])
    if math.isnan(hi) or bool(np.isnan(part[h + 1 :]).any()):  # NaN sorts last
        return math.nan, False
    if n % 2 == 1:
        return hi, hi != 0.0 and math.isfinite(hi)
    lo = float(np.max(part[:h]))
    exact = lo != 0.0 and hi != 0.0 and math.isfinite(lo) and math.isfinite(hi)
    return (lo + hi) / 2.0, exact


def _select_any(x: NDArray[np.float64]) -> tuple[float, bool]:
    """``_select`` of a 1-D float64 x by the quickest of the three ways (``LARGE``, ``QUICK``)."""
    n = x.shape[0]
    if n < LARGE:
        return _select(np.ascontiguousarray(x))
    return _quick(x) if n < QUICK else _select_large(x)


def median(x: NDArray[np.float64]) -> float:
    """float(np.median(x)) of a 1-D float64 array."""
    x = np.asarray(x, dtype=np.float64)
    m, exact = _select_any(x)
    return float(m) if exact else float(np.median(x))


def median_mad(x: NDArray[np.float64]) -> tuple[float, float]:
    """(median(x), median(np.abs(x - median(x)))) of a 1-D float64 array, in one compiled pass
    where both are np.median's without asking it (module doc)."""
    x = np.asarray(x, dtype=np.float64)
    if LARGE <= x.shape[0] < QUICK:
        med, mad, exact = _quick_mad(x)
        if exact:
            return float(med), float(mad)
    med = median(x)
    return med, median(np.abs(x - med))


def median_columns(x: NDArray[np.float64]) -> NDArray[np.float64]:
    """np.median(x, axis=0) of a 2-D float64 array (n, m)."""
    x = np.asarray(x, dtype=np.float64)
    if x.shape[0] >= QUICK:
        out = np.empty(x.shape[1])
        exact = True
        for c in range(x.shape[1]):
            out[c], ok = _select_large(x[:, c])
            exact = exact and ok
    elif x.shape[0] >= LARGE:
        out, exact = _quick_columns(x)
    else:
        out, exact = _select_columns(x)
    if exact and x.shape[0] > 0:
        return out
    full: NDArray[np.float64] = np.median(x, axis=0)
    return full
