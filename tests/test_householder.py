"""The Householder factor of segment/factor.py (``qr_rows``) against numpy's QR and the least
squares it stands for: R up to the signs of its rows, the same solution, and its edge cases (no
rows, zero rows, rank-deficient columns, unused capacity)."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.typing import NDArray

from impercept.segment.factor import NA, qr_rows, rotate_in


def _rows(rng: np.random.Generator, m: int) -> NDArray[np.float64]:
    """m rows (m, 13) of the factor's scales: 1, millimetres, micrometres, newtons."""
    x = rng.standard_normal((m, NA))
    x[:, 0] = 1.0
    x[:, 1:4] *= 3e-3
    x[:, 4:7] *= 1e-5
    x[:, 7:10] *= 1e-7
    x[:, 10:] *= 5.0
    return x


def _qr(u: NDArray[np.float64], rows: NDArray[np.float64], cap: int | None = None) -> NDArray[np.float64]:
    """qr_rows on a copy of u and the rows laid out in the columns of xs (13, cap); the unused
    columns hold NaN, which must not be read."""
    m = rows.shape[0]
    xs = np.full((NA, cap or max(m, 1)), np.nan)
    xs[:, :m] = rows.T
    out = u.copy()
    qr_rows(out, xs, m)
    return out


def _numpy_r(a: NDArray[np.float64]) -> NDArray[np.float64]:
    """numpy's R (13, 13) of a (m, 13), rows signed to a diagonal >= 0."""
    r = np.linalg.qr(a, mode="r")
    signs = np.where(np.diag(r) < 0.0, -1.0, 1.0)
    out: NDArray[np.float64] = r * signs[:, None]
    return out


@pytest.mark.parametrize("m", [13, 40, 300])
def test_the_factor_is_numpys_r_and_gives_the_same_least_squares(m: int) -> None:
    rng = np.random.default_rng(m)
    rows = _rows(rng, m)
    u = _qr(np.zeros((NA, NA)), rows, cap=m + 7)
    r = _numpy_r(rows)
    assert np.all(np.diag(u) >= 0.0)
    assert np.all(np.tril(u, -1) == 0.0)
    scale = np.abs(r).max(axis=0)  # per column
    np.testing.assert_allclose(u, r, rtol=0, atol=1e-12 * float(scale.max()))
    for j in range(NA):
        assert np.abs(u[:, j] - r[:, j]).max() <= 1e-11 * scale[j]
    # Theta = U_aa^-1 U_ab is the least-squares solution of X Theta = F
    theta = np.linalg.solve(u[:10, :10], u[:10, 10:])
    lsq = np.linalg.lstsq(rows[:, :10], rows[:, 10:], rcond=None)[0]
    np.testing.assert_allclose(theta, lsq, rtol=1e-8, atol=0)


def test_rows_added_to_a_factor_are_the_factor_of_all_rows() -> None:
    rng = np.random.default_rng(3)
    old, new = _rows(rng, 50), _rows(rng, 23)
    u0 = _numpy_r(old)
    u = _qr(u0, new)
    r = _numpy_r(np.vstack([old, new]))
    np.testing.assert_allclose(u, r, rtol=0, atol=1e-11 * float(np.abs(r).max()))
    givens = u0.copy()  # rotate_in row by row: the same factor up to rounding
    for x in new:
        rotate_in(givens, x.copy())
    np.testing.assert_allclose(u, givens, rtol=0, atol=1e-11 * float(np.abs(r).max()))


def test_no_rows_and_zero_rows_leave_the_factor_alone() -> None:
    rng = np.random.default_rng(4)
    u0 = _numpy_r(_rows(rng, 30))
    np.testing.assert_array_equal(_qr(u0, np.zeros((0, NA)), cap=5), u0)
    np.testing.assert_array_equal(_qr(u0, np.zeros((6, NA))), u0)
    np.testing.assert_array_equal(_qr(np.zeros((NA, NA)), np.zeros((6, NA))), np.zeros((NA, NA)))


def test_a_rank_deficient_block_keeps_its_gram_matrix() -> None:
    # no acceleration (columns 7-9 zero) and the velocity's x equal to its y: U^T U = X^T X, the
    # zero columns' diagonal exactly 0, the repeated column's at rounding level
    rng = np.random.default_rng(5)
    rows = _rows(rng, 60)
    rows[:, 7:10] = 0.0
    rows[:, 5] = rows[:, 4]
    u = _qr(np.zeros((NA, NA)), rows)
    assert np.all(np.tril(u, -1) == 0.0)
    assert np.all(np.diag(u) >= 0.0)
    gram = rows.T @ rows
    np.testing.assert_allclose(u.T @ u, gram, rtol=0, atol=1e-12 * float(np.abs(gram).max()))
    assert np.all(u[7:10, 7:10] == 0.0)
    assert u[5, 5] <= 1e-12 * u[4, 4]
    # the full-rank columns before the deficiency are numpy's
    r = _numpy_r(rows)
    np.testing.assert_allclose(u[:5, :5], r[:5, :5], rtol=0, atol=1e-12 * float(np.abs(r).max()))
