"""Threshold scans of a normal-force trace for the phases' edges (segment/phases.py), compiled.

Each answers what phases.py asked numpy for with a temporary array per question: the first or
last sample of x[a:b] (Python's slice) whose x - level lies above a threshold (or
within it), and the quiet runs of a contact. A comparison of x - level (one IEEE subtraction)
with a threshold is the same here as in numpy, NaN included (every comparison with NaN is
false), so the samples found are the same.
"""

from __future__ import annotations

import numpy as np
from numba import njit
from numpy.typing import NDArray

__all__ = ["first_above", "first_within", "last_above", "last_within", "quiet_runs"]


@njit(cache=True, nogil=True)
def _clamp(n: int, a: int, b: int) -> tuple[int, int]:  # pragma: no cover - compiled
    """The samples of x[a:b] for n samples, as Python's slice takes them (negative: from the end)."""
    if a < 0:
        a = max(a + n, 0)
    if b < 0:
        b = max(b + n, 0)
    return min(a, n), min(b, n)


@njit(cache=True, nogil=True)
def first_above(x: NDArray[np.float64], a: int, b: int, level: float, limit: float) -> int:
    """np.flatnonzero(x[a:b] - level > limit)[0], or -1 where there is none."""
    a, b = _clamp(x.shape[0], a, b)
    for i in range(a, b):
        if x[i] - level > limit:
            return i - a
    return -1


@njit(cache=True, nogil=True)
def last_above(x: NDArray[np.float64], a: int, b: int, level: float, limit: float) -> int:
    """np.flatnonzero(x[a:b] - level > limit)[-1], or -1 where there is none."""
    a, b = _clamp(x.shape[0], a, b)
    for i in range(b - 1, a - 1, -1):
        if x[i] - level > limit:
            return i - a
    return -1


@njit(cache=True, nogil=True)
def first_within(x: NDArray[np.float64], a: int, b: int, level: float, tol: float) -> int:
    """np.flatnonzero(x[a:b] - level <= tol)[0], or -1 where there is none."""
    a, b = _clamp(x.shape[0], a, b)
    for i in range(a, b):
        if x[i] - level <= tol:
            return i - a
    return -1


@njit(cache=True, nogil=True)
def last_within(x: NDArray[np.float64], a: int, b: int, level: float, tol: float) -> int:
    """np.flatnonzero(x[a:b] - level <= tol)[-1], or -1 where there is none."""
    a, b = _clamp(x.shape[0], a, b)
    for i in range(b - 1, a - 1, -1):
        if x[i] - level <= tol:
            return i - a
    return -1


@njit(cache=True, nogil=True)
def quiet_runs(x: NDArray[np.float64], level: float, tol: float, min_len: int) -> NDArray[np.int64]:
    """(first, last) of each run of samples with x - level <= tol of at least min_len samples,
    in order (k, 2)."""
    n = x.shape[0]
    out = np.empty((n // max(min_len, 1) + 1, 2), dtype=np.int64)
    k = 0
    start = -1
    for i in range(n + 1):
        quiet = i < n and x[i] - level <= tol
        if quiet and start < 0:
            start = i
        elif not quiet and start >= 0:
            if i - start >= min_len:
                out[k, 0] = start
                out[k, 1] = i - 1
                k += 1
            start = -1
    return out[:k]
