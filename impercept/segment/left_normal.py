"""The stiffest left eigenvector of K near the mean force (directions.contact_normal's
``stiffest`` branch), compiled: the 3 x 3 eigenproblem in closed form instead of np.linalg.eig.

The left eigenvectors u of K (u^T K = lambda u^T) are the right ones of A = K^T. Shifted and
scaled, B = (A - (tr A / 3) I) / s with s its largest |element|, the characteristic polynomial
is the depressed cubic

    mu^3 + p mu + q = 0,   p = sum of B's principal 2 x 2 minors,   q = -det B

(lambda = tr A / 3 + s mu). Its discriminant -(4 p^3 + 27 q^2) < 0: one real root and a complex
pair (Cardano), which has no real direction; otherwise three real roots (Viete's trigonometric
form; a multiple root once for each time it repeats). Each real root's eigenvector spans the
null space of B - mu I: the largest cross product of two of its rows (rank 2)."""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

__all__ = ["left_eigen", "stiffest_left_normal"]


def stiffest_left_normal(
    theta_I: NDArray[np.float64], mean_force_N: NDArray[np.float64], max_angle_deg: float
) -> NDArray[np.float64] | None:
    """Of the real left eigenvectors of K within max_angle_deg of the mean force's direction,
    the one with the largest eigenvalue, signed like the force (directions.contact_normal,
    ``stiffest``); None if K is not finite, there is no force, or none lies that close.
    theta_I (10, 3) with K[a, b] = theta_I[1 + b, a]."""
    out = np.empty(3)
    cone = math.cos(math.radians(max_angle_deg))
    k_t = np.ascontiguousarray(theta_I[1:4, :], dtype=np.float64)  # K^T
    if not _stiffest(k_t, np.ascontiguousarray(mean_force_N, dtype=np.float64), cone, out):
        return None
    return out


def left_eigen(theta_I: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(the real eigenvalues (r,), their unit left eigenvectors (3, r)) of K, by the closed form
    (module doc); r = 1 with a complex pair, else 3."""
    vals, vecs = np.empty(3), np.empty((3, 3))
    r = _left_eigen(np.ascontiguousarray(theta_I[1:4, :], dtype=np.float64), vals, vecs)
    return vals[:r], vecs[:, :r]


@njit(cache=True, nogil=True)
def _stiffest(
    k_t: NDArray[np.float64], force: NDArray[np.float64], cone: float, out: NDArray[np.float64]
) -> bool:
    """``stiffest_left_normal`` into out (3,): False where it returns None."""
    for r in range(3):
        for c in range(3):
            if not math.isfinite(k_t[r, c]):
                return False
    norm = math.sqrt(force[0] * force[0] + force[1] * force[1] + force[2] * force[2])
    if not (norm > 0 and math.isfinite(norm)):
        return False
    vals = np.empty(3)
    vecs = np.empty((3, 3))
    n_real = _left_eigen(k_t, vals, vecs)
    found = False
    best_k = -math.inf
    for j in range(n_real):
        c = (vecs[0, j] * force[0] + vecs[1, j] * force[1] + vecs[2, j] * force[2]) / norm
        if abs(c) >= cone and vals[j] > best_k:
            best_k = vals[j]
            sign = 1.0 if c > 0 else -1.0
            for r in range(3):
                out[r] = sign * vecs[r, j]
            found = True
    return found


@njit(cache=True, nogil=True)
def _left_eigen(a: NDArray[np.float64], vals: NDArray[np.float64], vecs: NDArray[np.float64]) -> int:
    """The real eigenvalues of a (3, 3) into vals and their unit eigenvectors (a u = lambda u)
    into vecs' columns; returns how many (1 with a complex pair, else 3)."""
    shift = (a[0, 0] + a[1, 1] + a[2, 2]) / 3.0
    s = 0.0
    for r in range(3):
        for c in range(3):
            s = max(s, abs(a[r, c] - (shift if r == c else 0.0)))
    if s == 0.0:  # a multiple of I: every direction, the axes
        for r in range(3):
            vals[r] = shift
            for c in range(3):
                vecs[r, c] = 1.0 if r == c else 0.0
        return 3
    b = np.empty((3, 3))
    for r in range(3):
        for c in range(3):
            b[r, c] = (a[r, c] - (shift if r == c else 0.0)) / s  # B = (A - tr A / 3 I) / s
    p = (
        (b[0, 0] * b[1, 1] - b[0, 1] * b[1, 0])
        + (b[0, 0] * b[2, 2] - b[0, 2] * b[2, 0])
        + (b[1, 1] * b[2, 2] - b[1, 2] * b[2, 1])
    )  # sum of the principal 2 x 2 minors
    det = (
        b[0, 0] * (b[1, 1] * b[2, 2] - b[1, 2] * b[2, 1])
        - b[0, 1] * (b[1, 0] * b[2, 2] - b[1, 2] * b[2, 0])
        + b[0, 2] * (b[1, 0] * b[2, 1] - b[1, 1] * b[2, 0])
    )
    q = -det  # mu^3 + p mu + q = 0
    mus = np.empty(3)
    n_real = _cubic_roots(p, q, mus)
    for j in range(n_real):
        vals[j] = shift + s * mus[j]  # lambda = tr A / 3 + s mu
        _null_vector(b, mus[j], vecs, j)
    return n_real


@njit(cache=True, nogil=True)
def _cubic_roots(p: float, q: float, mus: NDArray[np.float64]) -> int:
    """The real roots of mu^3 + p mu + q = 0 into mus; returns how many (1 where the
    discriminant -(4 p^3 + 27 q^2) < 0, the other two a complex pair; else 3), each polished by
    one Newton step where the cubic is not flat there."""
    disc = -(4.0 * p * p * p + 27.0 * q * q)
    if disc < 0:  # one real root (Cardano, the cube root taken where nothing cancels)
        u = -math.copysign(_cbrt(abs(q) / 2.0 + math.sqrt(q * q / 4.0 + p * p * p / 27.0)), q)
        mus[0] = u - p / (3.0 * u)  # u^3 + v^3 = -q, u v = -p / 3
        n_real = 1
    else:  # three real roots (Viete): p <= 0 here
        m = 2.0 * math.sqrt(max(-p / 3.0, 0.0))
        arg = 0.0 if m == 0.0 else max(-1.0, min(1.0, 3.0 * q / (p * m)))  # cos(3 phi)
        phi = math.acos(arg) / 3.0
        for j in range(3):
            mus[j] = m * math.cos(phi - 2.0 * math.pi * j / 3.0)
        n_real = 3
    for j in range(n_real):
        slope = 3.0 * mus[j] * mus[j] + p
        if slope != 0.0:
            step = (mus[j] * mus[j] * mus[j] + p * mus[j] + q) / slope
            if abs(step) < 1e-3:
                mus[j] -= step
    return n_real


@njit(cache=True, nogil=True)
def _null_vector(b: NDArray[np.float64], mu: float, vecs: NDArray[np.float64], j: int) -> None:
    """The unit vector spanning the null space of b - mu I (rank 2) into vecs[:, j]: the largest
    cross product of two of its rows (each orthogonal to it)."""
    m = b.copy()
    for r in range(3):
        m[r, r] -= mu
    best = -1.0
    for r0, r1 in ((0, 1), (0, 2), (1, 2)):
        x = m[r0, 1] * m[r1, 2] - m[r0, 2] * m[r1, 1]
        y = m[r0, 2] * m[r1, 0] - m[r0, 0] * m[r1, 2]
        z = m[r0, 0] * m[r1, 1] - m[r0, 1] * m[r1, 0]
        size = x * x + y * y + z * z
        if size > best:
            best = size
            vecs[0, j], vecs[1, j], vecs[2, j] = x, y, z
    norm = math.sqrt(best)
    if norm > 0:
        for r in range(3):
            vecs[r, j] /= norm
    else:  # b - mu I = 0: any direction
        for r in range(3):
            vecs[r, j] = 1.0 if r == j else 0.0


@njit(cache=True, nogil=True)
def _cbrt(x: float) -> float:
    """The cube root of x >= 0."""
    return x ** (1.0 / 3.0) if x > 0 else 0.0
