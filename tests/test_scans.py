"""segment/scans.py: the compiled threshold scans find the samples numpy's flatnonzero finds, on
traces with NaN, infinities, ties at the threshold and slices past either end."""

from __future__ import annotations

import numpy as np

from impercept.segment.phases import _split_lifts
from impercept.segment.scans import first_above, first_within, last_above, last_within, quiet_runs


def _trace(rng: np.random.Generator, n: int) -> np.ndarray:
    x = np.round(rng.normal(size=n), 1)  # ties at the thresholds below
    x[rng.random(n) < 0.05] = np.nan
    x[rng.random(n) < 0.02] = np.inf
    x[rng.random(n) < 0.02] = -np.inf
    return x


def _numpy_first(idx: np.ndarray) -> int:
    return int(idx[0]) if idx.size else -1


def _numpy_last(idx: np.ndarray) -> int:
    return int(idx[-1]) if idx.size else -1


def test_the_scans_find_numpys_samples() -> None:
    rng = np.random.default_rng(5)
    with np.errstate(invalid="ignore"):
        for _ in range(400):
            n = int(rng.integers(0, 60))
            x = _trace(rng, n)
            a, b = (int(v) for v in rng.integers(-70, 70, size=2))  # past the ends, negative, reversed
            level, thr = float(np.round(rng.normal(), 1)), float(np.round(rng.normal(), 1))
            s = x[a:b] - level
            assert first_above(x, a, b, level, thr) == _numpy_first(np.flatnonzero(s > thr))
            assert last_above(x, a, b, level, thr) == _numpy_last(np.flatnonzero(s > thr))
            assert first_within(x, a, b, level, thr) == _numpy_first(np.flatnonzero(s <= thr))
            assert last_within(x, a, b, level, thr) == _numpy_last(np.flatnonzero(s <= thr))


def _runs_reference(x: np.ndarray, level: float, tol: float, min_len: int) -> list[tuple[int, int]]:
    """The quiet runs as phases.py found them with numpy: edges of the padded mask."""
    quiet = np.concatenate([[False], x - level <= tol, [False]])
    d = np.diff(quiet.astype(np.int8))
    starts, stops = np.flatnonzero(d == 1), np.flatnonzero(d == -1)
    return [(int(s), int(e) - 1) for s, e in zip(starts, stops, strict=True) if e - s >= min_len]


def test_the_quiet_runs_and_the_lifts_are_the_numpy_ones() -> None:
    rng = np.random.default_rng(6)
    with np.errstate(invalid="ignore"):
        for _ in range(400):
            n = int(rng.integers(0, 80))
            x = _trace(rng, n)
            level, tol, min_len = float(np.round(rng.normal(), 1)), 0.3, int(rng.integers(1, 6))
            assert [tuple(r) for r in quiet_runs(x, level, tol, min_len).tolist()] == _runs_reference(
                x, level, tol, min_len
            )
            if n:
                on = int(rng.integers(0, n))
                off = int(rng.integers(on, n))
                got = _split_lifts(x, on, off, tol, min_len, level=level)
                assert got == _split_lifts(x - level, on, off, tol, min_len)
                cuts = [(on + a, on + b) for a, b in _runs_reference(x[on : off + 1], level, tol, min_len)]
                pieces, k = [], on
                for a, b in cuts:
                    if a > k:
                        pieces.append((k, a - 1))
                    k = b + 1
                if k <= off:
                    pieces.append((k, off))
                assert got == (pieces or [(on, off)])
