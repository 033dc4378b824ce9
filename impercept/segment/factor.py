"""Least squares of whole segments in square-root form (numba), for the offline segmentation.

A segment's data are summarised by the upper-triangular factor U (13, 13) of the rows
[psi_s[k] | phi[k]] (equal weights, samples with du > 0), built by Householder reflections
from the samples (``qr_rows``: blocks and partial blocks) and by Givens rotations, as the on-line
kernel does, from other factors (``merge``, whole blocks of a range):

    U^T U = sum_k [psi_s; phi] [psi_s; phi]^T = n [[R_s, Q_s], [Q_s^T, F]]      (15)-(17), w = 1/n
    Theta_s = U_aa^-1 U_ab ,   n S = U_bb^T U_bb  (= n (F - Q_s^T R_s^-1 Q_s), no cancellation)

with U_aa the first 10 rows and columns. Two neighbouring segments merge by rotating one
factor into the other (``merge``), so testing and merging never go back to the samples.
The regressors are those of estimate/model.py (psi_s: mean position, first and second
differences of the virtual position; phi = f[k] + 2 f[k-1] + f[k-2]), computed here from the
virtual positions and forces sample by sample, so nothing of size N x 13 is ever stored.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange
from numpy.typing import NDArray

__all__ = [
    "NA",
    "RowBlocks",
    "add_rows",
    "logdet_s",
    "merge",
    "placement_costs",
    "qr_rows",
    "regressor_row",
    "rotate_in",
    "rotate_in_two",
    "segment_factor",
]

NA = 13
"""Columns of a row: 10 regressors psi_s, then the 3 force components phi."""


@njit(cache=True, nogil=True, error_model="numpy")
def regressor_row(p: NDArray[np.float64], p0: NDArray[np.float64], k: int, out: NDArray[np.float64]) -> None:
    """The regressors psi_s (10,) of sample k (k >= 2) into out[:10], eq. (9) through the bilinear
    transform: 1, the position about p0 (K), its central difference (B), its second difference (M)."""
    out[0] = 1.0
    for a in range(3):
        q0 = p[k, a] - p0[a]
        q1 = p[k - 1, a] - p0[a]
        q2 = p[k - 2, a] - p0[a]
        out[1 + a] = 0.25 * (q0 + q2) + 0.5 * q1
        out[4 + a] = 0.5 * (p[k, a] - p[k - 2, a])
        out[7 + a] = (p[k, a] - p[k - 1, a]) - (p[k - 1, a] - p[k - 2, a])


@njit(cache=True, nogil=True, error_model="numpy")
def _row(p: NDArray[np.float64], f: NDArray[np.float64], p0: NDArray[np.float64], k: int,
         out: NDArray[np.float64]) -> None:  # fmt: skip
    regressor_row(p, p0, k, out)
    for a in range(3):
        out[10 + a] = f[k, a] + 2.0 * f[k - 1, a] + f[k - 2, a]


@njit(cache=True, nogil=True, error_model="numpy")
def rotate_in(u: NDArray[np.float64], x: NDArray[np.float64]) -> None:
    """Givens-rotate the row x (m,) into the upper-triangular u (m, m); x is destroyed."""
    m = u.shape[0]
    for i in range(m):
        xi = x[i]
        if xi == 0.0:
            continue
        uii = u[i, i]
        r = math.sqrt(uii * uii + xi * xi)  # no overflow: rows are metres and newtons
        c = uii / r
        s = xi / r
        u[i, i] = r
        for j in range(i + 1, m):
            uij = u[i, j]
            xj = x[j]
            u[i, j] = c * uij + s * xj
            x[j] = c * xj - s * uij
        x[i] = 0.0


@njit(cache=True, nogil=True, error_model="numpy")
def rotate_in_two(u: NDArray[np.float64], x: NDArray[np.float64], with_x: bool, v: NDArray[np.float64],
                  y: NDArray[np.float64], with_y: bool) -> None:  # fmt: skip
    """``rotate_in(u, x)`` (if with_x) and ``rotate_in(v, y)`` (if with_y), u, v (13, 13): the same
    operations on each in the same order, so the same bits, but the two rotations' steps taken in
    turn: each step's square root and divisions wait on the step before, and the other factor's
    step fills that wait (a placement's two sides, about 1.5x faster than one after the other)."""
    for i in range(NA):
        xi = x[i] if with_x else 0.0
        yi = y[i] if with_y else 0.0
        cx = sx = cy = sy = 0.0
        if xi != 0.0:
            uii = u[i, i]
            r = math.sqrt(uii * uii + xi * xi)
            cx = uii / r
            sx = xi / r
            u[i, i] = r
        if yi != 0.0:
            vii = v[i, i]
            r = math.sqrt(vii * vii + yi * yi)
            cy = vii / r
            sy = yi / r
            v[i, i] = r
        if xi != 0.0:
            for j in range(i + 1, NA):
                uij = u[i, j]
                xj = x[j]
                u[i, j] = cx * uij + sx * xj
                x[j] = cx * xj - sx * uij
            x[i] = 0.0
        if yi != 0.0:
            for j in range(i + 1, NA):
                vij = v[i, j]
                yj = y[j]
                v[i, j] = cy * vij + sy * yj
                y[j] = cy * yj - sy * vij
            y[i] = 0.0


@njit(cache=True, nogil=True, error_model="numpy")
def add_rows(u: NDArray[np.float64], p: NDArray[np.float64], f: NDArray[np.float64],
             du: NDArray[np.float64], p0: NDArray[np.float64], k0: int, k1: int) -> int:  # fmt: skip
    """Rotate the rows of samples k0 .. k1-1 (k >= 2, du > 0) into u; returns how many."""
    x = np.empty(NA)
    n = 0
    for k in range(max(k0, 2), k1):
        if du[k] > 0.0:
            _row(p, f, p0, k, x)
            rotate_in(u, x)
            n += 1
    return n


def segment_factor(
    p_m: NDArray[np.float64],
    f_N: NDArray[np.float64],
    du: NDArray[np.float64],
    p0_m: NDArray[np.float64],
    k0: int,
    k1: int,
) -> tuple[NDArray[np.float64], int]:
    """(U (13, 13), n) of the moving samples k0 .. k1-1 (virtual positions p_m (N, 3) [m],
    forces f_N (N, 3) [N], forgetting distances du (N,), reference p0_m (3,) [m])."""
    u = np.zeros((NA, NA))
    n = add_rows(u, p_m, f_N, du, p0_m, int(k0), int(k1))
    return u, n


@njit(cache=True, nogil=True, error_model="numpy")
def merge(u1: NDArray[np.float64], u2: NDArray[np.float64]) -> NDArray[np.float64]:
    """The factor of the union of two segments' rows (13, 13)."""
    u = u1.copy()
    x = np.empty(NA)
    for i in range(NA):
        for j in range(NA):
            x[j] = u2[i, j]
        rotate_in(u, x)
    return u


@njit(cache=True, nogil=True, error_model="numpy")
def _gather_rows(p: NDArray[np.float64], f: NDArray[np.float64], du: NDArray[np.float64],
                 p0: NDArray[np.float64], k0: int, k1: int, xs: NDArray[np.float64],
                 m: int) -> int:  # fmt: skip
    """The rows of samples k0 .. k1-1 (k >= 2, du > 0) into the columns m, m+1, .. of xs (13, cap)
    (one row per column: each regressor's values contiguous); returns the new column count."""
    x = np.empty(NA)
    for k in range(max(k0, 2), k1):
        if du[k] > 0.0:
            _row(p, f, p0, k, x)
            for c in range(NA):
                xs[c, m] = x[c]
            m += 1
    return m


@njit(cache=True, nogil=True, error_model="numpy")
def _dot4(a: NDArray[np.float64], b: NDArray[np.float64], m: int) -> float:
    """sum a[:m] b[:m] with four partial sums (a fixed order, so the same on every machine)."""
    s0 = s1 = s2 = s3 = 0.0
    q = m - m % 4
    for r in range(0, q, 4):
        s0 += a[r] * b[r]
        s1 += a[r + 1] * b[r + 1]
        s2 += a[r + 2] * b[r + 2]
        s3 += a[r + 3] * b[r + 3]
    for r in range(q, m):
        s0 += a[r] * b[r]
    return (s0 + s1) + (s2 + s3)


@njit(cache=True, nogil=True, error_model="numpy")
def qr_rows(u: NDArray[np.float64], xs: NDArray[np.float64], m: int) -> None:
    """u <- the upper-triangular factor (diagonal >= 0) of the rows of u and the m rows held in
    the columns of xs (13, cap), by Householder reflections (xs destroyed): the U^T U of
    ``rotate_in`` row by row (equal up to rounding), with the reflections' inner loops running
    along m contiguous values instead of one 13-value row at a time."""
    for i in range(NA):
        xi = xs[i]
        ss = _dot4(xi, xi, m)
        if ss == 0.0:
            continue
        alpha = u[i, i]
        norm = math.sqrt(alpha * alpha + ss)
        beta = -norm if alpha >= 0.0 else norm
        tau = (beta - alpha) / beta
        inv = 1.0 / (alpha - beta)
        for r in range(m):  # the reflection's vector [1, xs[i] / (alpha - beta)]
            xi[r] *= inv
        for j in range(i + 1, NA):
            xj = xs[j]
            dot = tau * (u[i, j] + _dot4(xi, xj, m))
            u[i, j] -= dot
            for r in range(m):
                xj[r] -= dot * xi[r]
        u[i, i] = beta
    for i in range(NA):  # the sign of each row is free; rotate_in's diagonal is >= 0
        if u[i, i] < 0.0:
            for j in range(i, NA):
                u[i, j] = -u[i, j]


@njit(cache=True, nogil=True, error_model="numpy")
def _fill_blocks(
    p: NDArray[np.float64],
    f: NDArray[np.float64],
    du: NDArray[np.float64],
    p0: NDArray[np.float64],
    size: int,
    us: NDArray[np.float64],
    counts: NDArray[np.int64],
    j0: int,
    j1: int,
) -> None:
    """Blocks j0 .. j1-1 of ``_block_factors`` into us and counts (each block reads only its own
    samples, so disjoint ranges may be filled by different threads with the same bits)."""
    n = p.shape[0]
    xs = np.empty((NA, size))
    for j in range(j0, j1):
        counts[j] = _gather_rows(p, f, du, p0, j * size, min((j + 1) * size, n), xs, 0)
        qr_rows(us[j], xs, counts[j])


@njit(cache=True, nogil=True, parallel=True, error_model="numpy")
def _fill_blocks_two(
    p: NDArray[np.float64],
    f: NDArray[np.float64],
    du: NDArray[np.float64],
    p0: NDArray[np.float64],
    size: int,
    us: NDArray[np.float64],
    counts: NDArray[np.int64],
) -> None:
    """``_fill_blocks`` of all blocks, the two halves in numba's threads (disjoint outputs)."""
    nb = us.shape[0]
    half = nb // 2
    for side in prange(2):
        if side == 0:
            _fill_blocks(p, f, du, p0, size, us, counts, 0, half)
        else:
            _fill_blocks(p, f, du, p0, size, us, counts, half, nb)


def _block_factors(
    p: NDArray[np.float64],
    f: NDArray[np.float64],
    du: NDArray[np.float64],
    p0: NDArray[np.float64],
    size: int,
    threads: int = 1,
) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """The factor and row count of every block of ``size`` samples; threads=2: the two halves
    of the blocks in two threads where there are enough of them (the same numbers)."""
    n = p.shape[0]
    nb = (n + size - 1) // size
    us = np.zeros((nb, NA, NA))
    counts = np.zeros(nb, dtype=np.int64)
    if threads > 1 and nb >= 2 * RowBlocks.THREAD_BLOCKS:
        _fill_blocks_two(p, f, du, p0, size, us, counts)
    else:
        _fill_blocks(p, f, du, p0, size, us, counts, 0, nb)
    return us, counts


@njit(cache=True, nogil=True, error_model="numpy")
def _range_factor(us: NDArray[np.float64], counts: NDArray[np.int64], size: int, p: NDArray[np.float64],
                  f: NDArray[np.float64], du: NDArray[np.float64], p0: NDArray[np.float64],
                  a: int, b: int) -> tuple[NDArray[np.float64], int]:  # fmt: skip
    u = np.zeros((NA, NA))
    if b <= a:
        return u, 0
    first = (a + size - 1) // size  # first whole block
    last = b // size  # blocks first .. last-1 are whole
    # room for the partial blocks' rows only (at most 2 size; fresh memory is slow to touch)
    xs = np.empty((NA, b - a if first >= last else (first * size - a) + (b - last * size)))
    if first >= last:  # no whole block: a .. b-1 lies within two blocks
        n = _gather_rows(p, f, du, p0, a, b, xs, 0)
        qr_rows(u, xs, n)
        return u, n
    n = _gather_rows(p, f, du, p0, a, first * size, xs, 0)
    n = _gather_rows(p, f, du, p0, last * size, b, xs, n)
    qr_rows(u, xs, n)
    x = np.empty(NA)
    for j in range(first, last):
        for i in range(NA):
            for c in range(NA):
                x[c] = us[j, i, c]
            rotate_in(u, x)
        n += counts[j]
    return u, n


class RowBlocks:
    """Factors of fixed blocks of samples, so that the factor of any range k0 .. k1-1 costs
    its two partial blocks' rows plus one 13-row merge per whole block (not one per sample).

    threads: 2 (segment_log's ``threads=2``), on a log of at least THREAD_SAMPLES samples, runs
    independent compiled work that is large enough in two of numba's threads (``prange`` over
    two halves: the blocks; the two sides of a placement of at least THREAD_ROWS boundaries).
    Each half writes its own outputs and nothing is summed across them, so the numbers are the
    same as with 1, whatever the threads' order."""

    SIZE = 256
    THREAD_ROWS = 256
    """Fewest candidate boundaries for which a placement's two sweeps go to two threads."""
    THREAD_BLOCKS = 64
    """Fewest blocks per thread for which the block factors are split."""
    THREAD_SAMPLES = 100_000
    """Fewest samples for which threads=2 is taken up: on the bench's 4,000-sample logs the
    second thread saved 3 % of segment_log's wall time for 20-45 % more CPU (its wait)."""

    def __init__(self, p_m: NDArray[np.float64], f_N: NDArray[np.float64], du: NDArray[np.float64],
                 p0_m: NDArray[np.float64], threads: int = 1) -> None:  # fmt: skip
        self.p, self.f, self.du, self.p0 = p_m, f_N, du, np.ascontiguousarray(p0_m, dtype=np.float64)
        self.threads = threads if p_m.shape[0] >= self.THREAD_SAMPLES else 1
        self.us, self.counts = _block_factors(p_m, f_N, du, self.p0, self.SIZE, self.threads)

    def factor(self, k0: int, k1: int) -> tuple[NDArray[np.float64], int]:
        """(U (13, 13), n) of the moving samples k0 .. k1-1, as ``segment_factor``."""
        u, n = _range_factor(
            self.us, self.counts, self.SIZE, self.p, self.f, self.du, self.p0, int(k0), int(k1)
        )
        return u, int(n)

    def placement(self, left_edge: int, lo: int, hi: int, right_edge: int, s0_sq: float,
                  ) -> tuple[NDArray[np.float64], int, int]:  # fmt: skip
        """(cost, n_left, n_right): ``placement_costs`` of the boundaries lo .. hi between a
        segment from left_edge and one to right_edge - 1, from the factors of left_edge .. lo-1
        (n_left rows) and hi .. right_edge-1 (n_right rows) (the same numbers); each side's
        factor and sweep in a thread of its own when threads > 1 and hi - lo + 1 >= THREAD_ROWS."""
        two = self.threads > 1 and hi - lo + 1 >= self.THREAD_ROWS
        cost, n = (_placement_two if two else _placement_one)(
            self.us, self.counts, self.SIZE, self.p, self.f, self.du, self.p0,
            int(left_edge), int(lo), int(hi), int(right_edge), s0_sq,
        )  # fmt: skip
        return cost, int(n[0]), int(n[1])


@njit(cache=True, nogil=True, error_model="numpy")
def logdet_s(u: NDArray[np.float64], floor: float) -> float:
    """log det(n S + floor I) from the residual block of u (floor = n S0^2 keeps it finite)."""
    s = np.zeros((3, 3))
    for a in range(3):
        for b in range(3):
            acc = 0.0
            for i in range(10, NA):
                acc += u[i, 10 + a] * u[i, 10 + b]
            s[a, b] = acc
        s[a, a] += floor
    # 3x3 determinant by cofactors; S is symmetric positive definite with the floor
    det = (s[0, 0] * (s[1, 1] * s[2, 2] - s[1, 2] * s[2, 1])
           - s[0, 1] * (s[1, 0] * s[2, 2] - s[1, 2] * s[2, 0])
           + s[0, 2] * (s[1, 0] * s[2, 1] - s[1, 1] * s[2, 0]))  # fmt: skip
    return math.log(det) if det > 0.0 else -math.inf


@njit(cache=True, nogil=True, error_model="numpy")
def _sweep(
    u0: NDArray[np.float64], n0: int, p: NDArray[np.float64], f: NDArray[np.float64],
    du: NDArray[np.float64], p0: NDArray[np.float64], lo: int, m: int, s0_sq: float, right: bool,
    logdet: NDArray[np.float64], rows: NDArray[np.int64],
) -> None:  # fmt: skip
    """One side of ``placement_costs``: log det(S + S0^2 I) (times n) and the row count n of the
    side's segment for each boundary lo + j, j = 0 .. m-1, into logdet and rows. Left
    (right=False): u0 holds the rows before lo, the segment the rows < lo + j; right: u0 the rows
    from lo + m - 1 on, the segment the rows >= lo + j. u0 is not changed."""
    u = u0.copy()
    n = n0
    x = np.empty(NA)
    for i in range(m):
        j = m - 1 - i if right else i
        if i > 0:
            k = lo + j if right else lo + j - 1
            if k >= 2 and du[k] > 0.0:
                _row(p, f, p0, k, x)
                rotate_in(u, x)
                n += 1
        rows[j] = n
        logdet[j] = logdet_s(u, n * s0_sq) if n > 0 else 0.0


@njit(cache=True, nogil=True, error_model="numpy")
def _sweep_two(
    u_left: NDArray[np.float64], n_left: int, u_right: NDArray[np.float64], n_right: int,
    p: NDArray[np.float64], f: NDArray[np.float64], du: NDArray[np.float64], p0: NDArray[np.float64],
    lo: int, m: int, s0_sq: float, left: NDArray[np.float64], nl: NDArray[np.int64],
    right: NDArray[np.float64], nr: NDArray[np.int64],
) -> None:  # fmt: skip
    """``_sweep`` of the left side and of the right side, their rows rotated in turn
    (``rotate_in_two``): each side's factor sees the same rows in the same order as in its own
    ``_sweep``, so the same numbers. u_left, u_right are not changed."""
    u = u_left.copy()
    v = u_right.copy()
    a_n = n_left
    b_n = n_right
    x = np.empty(NA)
    y = np.empty(NA)
    for i in range(m):
        jb = m - 1 - i  # the right side's boundary (its sweep runs from hi down)
        if i > 0:
            ka = lo + i - 1
            with_x = ka >= 2 and du[ka] > 0.0
            if with_x:
                _row(p, f, p0, ka, x)
                a_n += 1
            kb = lo + jb
            with_y = kb >= 2 and du[kb] > 0.0
            if with_y:
                _row(p, f, p0, kb, y)
                b_n += 1
            rotate_in_two(u, x, with_x, v, y, with_y)
        nl[i] = a_n
        left[i] = logdet_s(u, a_n * s0_sq) if a_n > 0 else 0.0
        nr[jb] = b_n
        right[jb] = logdet_s(v, b_n * s0_sq) if b_n > 0 else 0.0


@njit(cache=True, nogil=True, error_model="numpy")
def _combine(left: NDArray[np.float64], nl: NDArray[np.int64], right: NDArray[np.float64],
             nr: NDArray[np.int64]) -> NDArray[np.float64]:  # fmt: skip
    """n_L (log det - 3 log n_L) + n_R (log det - 3 log n_R) per boundary (0 for an empty side)."""
    m = left.shape[0]
    out = np.empty(m)
    for j in range(m):
        a = nl[j] * (left[j] - 3.0 * math.log(nl[j])) if nl[j] > 0 else 0.0
        b = nr[j] * (right[j] - 3.0 * math.log(nr[j])) if nr[j] > 0 else 0.0
        out[j] = a + b
    return out


@njit(cache=True, nogil=True, error_model="numpy")
def placement_costs(
    u_left: NDArray[np.float64], n_left: int, u_right: NDArray[np.float64], n_right: int,
    p: NDArray[np.float64], f: NDArray[np.float64], du: NDArray[np.float64],
    p0: NDArray[np.float64], lo: int, hi: int, s0_sq: float,
) -> NDArray[np.float64]:  # fmt: skip
    """Two-segment cost of each boundary b in lo .. hi (b = first sample of the right segment).

    u_left holds the rows before lo, u_right those from hi on. The cost is the Gaussian
    log-likelihood of two models (unknown residual covariance each),
    n_L log det(S_L + S0^2 I) + n_R log det(S_R + S0^2 I), up to a constant. (hi - lo + 1,)
    The two sides' sweeps are independent: taken in turn here (``_sweep_two``), or in two
    threads by ``RowBlocks.placement`` (``_sweep`` each; the same numbers).
    """
    m = hi - lo + 1
    left = np.empty(m)
    right = np.empty(m)
    nl = np.empty(m, dtype=np.int64)
    nr = np.empty(m, dtype=np.int64)
    _sweep_two(u_left, n_left, u_right, n_right, p, f, du, p0, lo, m, s0_sq, left, nl, right, nr)
    return _combine(left, nl, right, nr)


@njit(cache=True, nogil=True, error_model="numpy")
def _placement_side(
    us: NDArray[np.float64], counts: NDArray[np.int64], size: int, p: NDArray[np.float64],
    f: NDArray[np.float64], du: NDArray[np.float64], p0: NDArray[np.float64], a: int, b: int,
    lo: int, m: int, s0_sq: float, right: bool, logdet: NDArray[np.float64], rows: NDArray[np.int64],
) -> int:  # fmt: skip
    """One side of ``RowBlocks.placement``: the factor of a .. b-1 (``_range_factor``), then its
    sweep; returns the factor's row count."""
    u, n = _range_factor(us, counts, size, p, f, du, p0, a, b)
    _sweep(u, n, p, f, du, p0, lo, m, s0_sq, right, logdet, rows)
    return n


@njit(cache=True, nogil=True, error_model="numpy")
def _placement_one(
    us: NDArray[np.float64], counts: NDArray[np.int64], size: int, p: NDArray[np.float64],
    f: NDArray[np.float64], du: NDArray[np.float64], p0: NDArray[np.float64], left_edge: int,
    lo: int, hi: int, right_edge: int, s0_sq: float,
) -> tuple[NDArray[np.float64], NDArray[np.int64]]:  # fmt: skip
    """``RowBlocks.placement`` in one thread: (cost, [n_left, n_right]), ``placement_costs`` of
    the factors of left_edge .. lo-1 and hi .. right_edge-1."""
    u_left, n_left = _range_factor(us, counts, size, p, f, du, p0, left_edge, lo)
    u_right, n_right = _range_factor(us, counts, size, p, f, du, p0, hi, right_edge)
    n = np.empty(2, dtype=np.int64)
    n[0], n[1] = n_left, n_right
    return placement_costs(u_left, n_left, u_right, n_right, p, f, du, p0, lo, hi, s0_sq), n


@njit(cache=True, nogil=True, parallel=True, error_model="numpy")
def _placement_two(
    us: NDArray[np.float64], counts: NDArray[np.int64], size: int, p: NDArray[np.float64],
    f: NDArray[np.float64], du: NDArray[np.float64], p0: NDArray[np.float64], left_edge: int,
    lo: int, hi: int, right_edge: int, s0_sq: float,
) -> tuple[NDArray[np.float64], NDArray[np.int64]]:  # fmt: skip
    """``_placement_one`` with its two sides in numba's threads (each writes its own outputs)."""
    m = hi - lo + 1
    left, right = np.empty(m), np.empty(m)
    nl, nr = np.empty(m, dtype=np.int64), np.empty(m, dtype=np.int64)
    n = np.empty(2, dtype=np.int64)
    for side in prange(2):
        if side == 0:
            n[0] = _placement_side(us, counts, size, p, f, du, p0, left_edge, lo, lo, m, s0_sq, False,
                                   left, nl)  # fmt: skip
        else:
            n[1] = _placement_side(us, counts, size, p, f, du, p0, hi, right_edge, lo, m, s0_sq, True,
                                   right, nr)  # fmt: skip
    return _combine(left, nl, right, nr), n
