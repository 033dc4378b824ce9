"""segment/medians.py: np.median's numbers, bit for bit, on values chosen to catch the cases
where a partition's order could show (equal values, +0 and -0, infinities, NaN, even n)."""

from __future__ import annotations

import numpy as np
import pytest

from impercept.segment.medians import LARGE, median, median_columns, median_mad, percentile_in_place


def _values(rng: np.random.Generator, kind: int, shape: tuple[int, ...]) -> np.ndarray:
    if kind == 0:
        return rng.normal(size=shape)
    if kind == 1:
        return rng.choice([-1.0, 0.0, -0.0, 1.0, 2.5, np.inf, -np.inf], size=shape)
    if kind == 2:
        return np.round(rng.normal(size=shape), 1)  # many ties
    if kind == 3:
        return rng.normal(size=shape) * 10.0 ** rng.integers(-300, 300, size=shape)
    return np.where(rng.random(shape) < 0.05, np.nan, rng.normal(size=shape))


@pytest.mark.parametrize("kind", range(5))
def test_the_median_is_numpys(kind: int) -> None:
    rng = np.random.default_rng(kind)
    with np.errstate(invalid="ignore"):  # inf - inf in np.median's own mean
        _compare(rng, kind)


def _compare(rng: np.random.Generator, kind: int) -> None:
    for _ in range(2000):
        n = int(rng.integers(1, 80))
        x = _values(rng, kind, (n,))
        assert np.float64(median(x)).tobytes() == np.float64(np.median(x)).tobytes()
        cols = _values(rng, kind, (n, 3))
        assert median_columns(cols).tobytes() == np.median(cols, axis=0).tobytes()
        assert median_columns(cols[::2]).tobytes() == np.median(cols[::2], axis=0).tobytes()  # a strided view


def test_a_log_sized_median_is_numpys() -> None:
    x = np.random.default_rng(9).normal(size=(100_001, 3))
    assert median_columns(x).tobytes() == np.median(x, axis=0).tobytes()
    assert median_columns(x[1:]).tobytes() == np.median(x[1:], axis=0).tobytes()


@pytest.mark.parametrize("kind", range(5))
def test_the_median_of_more_values_is_numpys(kind: int) -> None:
    """Both sides of medians.LARGE (numba's partition below, numpy's from it on)."""
    rng = np.random.default_rng(10 + kind)
    with np.errstate(invalid="ignore"):
        for _ in range(300):
            n = int(rng.integers(LARGE - 3, 4 * LARGE))
            x = _values(rng, kind, (n,))
            assert np.float64(median(x)).tobytes() == np.float64(np.median(x)).tobytes()
            cols = _values(rng, kind, (n, 3))
            assert median_columns(cols).tobytes() == np.median(cols, axis=0).tobytes()
            assert median_columns(cols[1::3]).tobytes() == np.median(cols[1::3], axis=0).tobytes()



@pytest.mark.parametrize("kind", range(5))
def test_the_mad_and_the_medians_of_ordered_values_are_numpys(kind: int) -> None:
    """median_mad against np.median of |x - np.median(x)|, on both sides of medians.LARGE and
    on orders where a partition's work differs: sorted, reversed, constant runs, a sawtooth."""
    rng = np.random.default_rng(20 + kind)
    with np.errstate(invalid="ignore"):
        for n in (1, 2, LARGE - 1, LARGE, LARGE + 1, 1001, 4096, 4097):
            base = _values(rng, kind, (n,))
            for x in (base, np.sort(base), np.sort(base)[::-1].copy(), np.repeat(base[: n // 8 + 1], 8)[:n],
                      np.tile(np.arange(16.0), n // 16 + 1)[:n] + (kind == 4) * base):  # fmt: skip
                want = np.median(x)
                assert np.float64(median(x)).tobytes() == np.float64(want).tobytes()
                med, mad = median_mad(x)
                assert np.float64(med).tobytes() == np.float64(want).tobytes()
                assert np.float64(mad).tobytes() == np.float64(np.median(np.abs(x - want))).tobytes()
                cols = np.column_stack([x, x[::-1], np.roll(x, 7)])
                assert median_columns(cols).tobytes() == np.median(cols, axis=0).tobytes()


def test_the_percentile_is_numpys() -> None:
    """percentile_in_place against np.percentile(x, q, overwrite_input=True), on every n up to
    a few hundred and q from 0 to 100 (the force scales' 98 among them), with ties, +0 and -0,
    infinities and NaN; x is left a reordering of itself."""
    rng = np.random.default_rng(41)
    with np.errstate(invalid="ignore"):
        for kind in range(5):
            for n in [*range(1, 40), 63, 64, 65, 257, 1000, 4001]:
                x = _values(rng, kind, (n,))
                for q in (98, 98.0, 0, 100, 50, 2.5, 99.9, float(rng.uniform(0, 100))):
                    a, b = x.copy(), x.copy()
                    got = percentile_in_place(a, q)
                    want = float(np.percentile(b, q, overwrite_input=True))
                    assert np.float64(got).tobytes() == np.float64(want).tobytes(), (kind, n, q)
                    assert np.array_equal(np.sort(a), np.sort(x), equal_nan=True)
