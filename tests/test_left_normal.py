"""The closed-form left eigenvectors of K (segment/left_normal.py) against np.linalg.eig, and
directions.contact_normal's ``stiffest`` choice against the same choice made from eig's.

Analytic case: a sliding contact, K = k (n + mu t) n^T, has n^T K = k n^T (eigenvalue k) and
the rest of its left eigenvalues 0; a rotation-like K has a complex pair and one real axis."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from impercept.segment.directions import MAX_FRICTION_ANGLE_DEG, contact_normal
from impercept.segment.left_normal import left_eigen


def _theta(k: NDArray[np.float64]) -> NDArray[np.float64]:
    """theta_I (10, 3) with K[a, b] = theta_I[1 + b, a]."""
    theta = np.zeros((10, 3))
    theta[1:4, :] = k.T
    return theta


def _eig_choice(k: NDArray[np.float64], force: NDArray[np.float64]) -> NDArray[np.float64] | None:
    """The stiffest real left eigenvector within the cone, from np.linalg.eig (the literal form)."""
    vals, vecs = np.linalg.eig(k.T)
    f = force / np.linalg.norm(force)
    cone = math.cos(math.radians(MAX_FRICTION_ANGLE_DEG))
    best, best_k = None, -math.inf
    for j in range(3):
        if vals[j].imag != 0.0 or np.any(vecs[:, j].imag != 0.0):
            continue
        u = vecs[:, j].real / np.linalg.norm(vecs[:, j].real)
        c = float(u @ f)
        if abs(c) >= cone and vals[j].real > best_k:
            best, best_k = (u if c > 0 else -u), float(vals[j].real)
    return best


def test_a_sliding_contact_and_a_complex_pair() -> None:
    n = np.array([0.2, -0.1, 1.0]) / np.linalg.norm([0.2, -0.1, 1.0])
    t = np.cross(n, [1.0, 0.0, 0.0])
    t /= np.linalg.norm(t)
    k = 3000.0 * np.outer(n + 0.4 * t, n)
    vals, vecs = left_eigen(_theta(k))
    top = int(np.argmax(vals))
    assert vals.shape == (3,) and abs(vals[top] - 3000.0) < 1e-9
    assert abs(abs(float(vecs[:, top] @ n)) - 1.0) < 1e-12
    np.testing.assert_allclose(np.delete(vals, top), 0.0, atol=1e-9)
    rot = np.array([[1.0, -2.0, 0.0], [2.0, 1.0, 0.0], [0.0, 0.0, 5.0]])  # eigenvalues 1 +- 2i, 5
    vals, vecs = left_eigen(_theta(rot))
    np.testing.assert_allclose(vals, [5.0], rtol=1e-14)  # the pair has no real direction
    assert abs(abs(vecs[2, 0]) - 1.0) < 1e-14


def test_the_stiffest_normal_is_eigs_on_random_stiffnesses() -> None:
    rng = np.random.default_rng(7)
    chosen = 0
    for _ in range(400):
        k = rng.normal(size=(3, 3)) * 100.0 + np.diag(rng.uniform(0.0, 5000.0, 3))
        force = rng.normal(size=3)
        want = _eig_choice(k, force)
        got = contact_normal(_theta(k), force, stiffest=True)
        assert (got is None) == (want is None)
        if got is not None and want is not None:
            chosen += 1
            np.testing.assert_allclose(got, want, rtol=0, atol=1e-10)
    assert chosen > 100
    assert contact_normal(_theta(np.full((3, 3), np.nan)), np.ones(3), stiffest=True) is None
    assert contact_normal(_theta(np.eye(3)), np.zeros(3), stiffest=True) is None
