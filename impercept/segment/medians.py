"""Medians equal to numpy's, bit for bit, without np.median's per-call overhead.

The median of n values is the middle one of them sorted (n odd), or the mean (a + b) / 2 of
the two middle ones a <= b (n even), as np.median forms it (np.mean of the two: their sum,
then divided by 2). Here the h = n // 2-th smallest comes from one partition (np.partition in
numba, or numpy's own from ``LARGE`` values on) and a is the largest of the values before it:
the same values whatever the algorithm, except where the order of equal values shows, which
for floats is only +0 against -0. So where a middle value is zero, or not finite, or any
value is NaN (np.median's NaN rule), or there are none, np.median itself is asked.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

__all__ = ["median", "median_columns", "median_mad", "percentile_in_place"]


@njit(cache=True, nogil=True)
def _select(x: NDArray[np.float64]) -> tuple[float, bool]:  # pragma: no cover - compiled
    """(median of x (n,), whether it is np.median's without asking it: module doc)."""
    n = x.shape[0]
    if n == 0:
        return math.nan, False
    for v in x:  # before numba's partition, which is not asked to order NaN
        if math.isnan(v):
            return math.nan, False
    h = n // 2
    return _finish(np.partition(x, h), h)


@njit(cache=True, nogil=True)
def _select_columns(x: NDArray[np.float64]) -> tuple[NDArray[np.float64], bool]:  # pragma: no cover
    out = np.empty(x.shape[1])
    every = True
    for c in range(x.shape[1]):
        out[c], exact = _select(np.ascontiguousarray(x[:, c]))
        every = every and exact
    return out, every


LARGE = 64
"""From this many values on, the partition is numpy's (its SIMD introselect runs some 30 times
faster than numba's np.partition on a million values, and beats a compiled Hoare selection
from a few hundred values on; below, numba's call costs less), with the checks and the lower
half's largest value taken in one compiled pass over it (``_finish``)."""


@njit(cache=True, nogil=True)
def _finish(part: NDArray[np.float64], h: int) -> tuple[float, bool]:  # pragma: no cover - compiled
    """``_select``'s result from part (n,), partitioned at h = n // 2 (part[:h] <= part[h] <=
    part[h+1:]): its middle value(s), and whether they are np.median's (module doc)."""
    n = part.shape[0]
    for v in part:
        if math.isnan(v):
            return math.nan, False
    hi = part[h]
    if n % 2 == 1:
        return hi, hi != 0.0 and math.isfinite(hi)
    lo = part[0]
    for j in range(1, h):
        lo = max(lo, part[j])
    exact = lo != 0.0 and hi != 0.0 and math.isfinite(lo) and math.isfinite(hi)
    return (lo + hi) / 2.0, exact


@njit(cache=True, nogil=True)
def _abs_dev(x: NDArray[np.float64], med: float) -> NDArray[np.float64]:  # pragma: no cover - compiled
    """np.abs(x - med) (elementwise: the same bits)."""
    out = np.empty(x.shape[0])
    for j in range(x.shape[0]):
        out[j] = abs(x[j] - med)
    return out


@njit(cache=True, nogil=True)
def _columns(x: NDArray[np.float64]) -> NDArray[np.float64]:  # pragma: no cover - compiled
    """x (n, m) as m contiguous rows (m, n) (a copy, to be partitioned in place)."""
    out = np.empty((x.shape[1], x.shape[0]))
    for r in range(x.shape[0]):
        for c in range(x.shape[1]):
            out[c, r] = x[r, c]
    return out


def _select_large(x: NDArray[np.float64]) -> tuple[float, bool]:
    """``_select`` of x (n >= LARGE,) with numpy's partition: the same values (module doc)."""
    h = x.shape[0] // 2
    m, exact = _finish(np.partition(x, h), h)
    return float(m), exact


def median(x: NDArray[np.float64]) -> float:
    """float(np.median(x)) of a 1-D float64 array."""
    x = np.asarray(x, dtype=np.float64)
    m, exact = _select_large(x) if x.shape[0] >= LARGE else _select(np.ascontiguousarray(x))
    return float(m) if exact else float(np.median(x))


def median_mad(x: NDArray[np.float64]) -> tuple[float, float]:
    """(median(x), median(np.abs(x - median(x)))) of a 1-D float64 array, with two partitions
    and no other numpy call where both are np.median's without asking it (module doc)."""
    x = np.asarray(x, dtype=np.float64)
    if x.shape[0] >= LARGE:
        med, exact = _select_large(x)
        if exact:
            dev = _abs_dev(x, med)
            h = dev.shape[0] // 2
            dev.partition(h)  # in place: dev is this call's own
            mad, exact = _finish(dev, h)
            if exact:
                return med, float(mad)
    med = median(x)
    return med, median(np.abs(x - med))


def median_columns(x: NDArray[np.float64]) -> NDArray[np.float64]:
    """np.median(x, axis=0) of a 2-D float64 array (n, m)."""
    x = np.asarray(x, dtype=np.float64)
    if x.shape[0] >= LARGE:
        rows = _columns(x)
        h = x.shape[0] // 2
        out = np.empty(x.shape[1])
        exact = True
        for c in range(x.shape[1]):
            rows[c].partition(h)  # in place: rows is this call's own copy
            out[c], ok = _finish(rows[c], h)
            exact = exact and ok
    else:
        out, exact = _select_columns(x)
    if exact and x.shape[0] > 0:
        return out
    full: NDArray[np.float64] = np.median(x, axis=0)
    return full


def percentile_in_place(x: NDArray[np.float64], q: float) -> float:
    """float(np.percentile(x, q, overwrite_input=True)) of a 1-D float64 array (n >= 1), x left
    partitioned as numpy leaves it: numpy's "linear" method written out, for one q given as a
    Python number. The virtual index v = (n - 1) q / 100 and its floor pick the two order
    statistics a <= b (the same values whatever partition finds them), and the interpolation
    is numpy's _lerp: a + (b - a) g, or b - (b - a) (1 - g) where g = v - floor(v) >= 0.5; NaN
    where x holds one (partitioned last, as np.percentile reads it)."""
    n = x.shape[0]
    v = (n - 1) * (q / 100)  # np.true_divide(q, 100), then (n - 1) * q: the same two roundings
    if v >= n - 1:  # numpy's index -1 for both, and g = v + 1
        lo = hi = n - 1
        below = -1
    elif v < 0:
        lo = hi = below = 0
    else:
        below = lo = math.floor(v)
        hi = lo + 1
    x.partition(sorted({0, n - 1, lo, hi}))
    last = float(x[n - 1])
    if math.isnan(last):
        return last
    a, b = float(x[lo]), float(x[hi])
    g: float = v - below
    diff = b - a
    return b - diff * (1 - g) if g >= 0.5 else a + diff * g
