"""The tf lookup kernel: a chain of interpolated edges composed at many times in one pass (numba).

Edges are packed into flat arrays (``stamps``, ``trans`` (M, 3), ``rots`` (M, 4) x y z w in one
hemisphere per edge, ``theta`` (M,) the angle from each row to the next, with ``offsets`` (E + 1,)
delimiting each edge's rows; a static edge has one row, held always). For a
query time t and edge e with stamps s_i <= t <= s_i+1 (u = (t - s_i) / (s_i+1 - s_i)):

    p_e(t) = p_i + u (p_i+1 - p_i)                                   (linear)
    q_e(t) = sin((1-u) th)/sin th q_i + sin(u th)/sin th q_i+1,  cos th = q_i . q_i+1   (slerp)

and the chain T = T_e1 T_e2 ... composes as (p, q) <- (p + R(q) p_e, q q_e). The lookup
T_target_source = A_target^-1 A_source, A_f the chain from the common ancestor down to f.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

__all__ = ["chain_lookup", "rotate_rows"]


@njit(cache=True, nogil=True)
def _interval(t: int, stamps: NDArray[np.int64], lo: int, hi: int, cursor: NDArray[np.int64], e: int) -> int:
    """The last i in [lo, hi - 2] with stamps[i] <= t: the cursor's interval or the next one
    (sorted queries), else by bisection; the cursor is left there."""
    i = cursor[e]
    if stamps[i] <= t < stamps[i + 1]:
        return int(i)
    if stamps[i + 1] <= t and i + 2 < hi and t < stamps[i + 2]:
        i += 1
    else:
        a, b = lo, hi - 1
        while b - a > 1:
            mid = (a + b) // 2
            if stamps[mid] <= t:
                a = mid
            else:
                b = mid
        i = a
    cursor[e] = i
    return int(i)


@njit(cache=True, nogil=True)
def _copy_row(
    trans: NDArray[np.float64],
    rots: NDArray[np.float64],
    i: int,
    out_p: NDArray[np.float64],
    out_q: NDArray[np.float64],
) -> None:
    for a in range(3):
        out_p[a] = trans[i, a]
    for a in range(4):
        out_q[a] = rots[i, a]


@njit(cache=True, nogil=True)
def _edge(
    t: int,
    stamps: NDArray[np.int64],
    trans: NDArray[np.float64],
    rots: NDArray[np.float64],
    theta: NDArray[np.float64],
    lo: int,
    hi: int,
    cursor: NDArray[np.int64],
    e: int,
    out_p: NDArray[np.float64],
    out_q: NDArray[np.float64],
) -> None:
    """The edge in rows lo..hi-1 at time t (clamped to its stamps; the caller checks the span).
    ``theta[i]``: the angle between rows i and i+1 (0: interpolate linearly, then normalise);
    ``cursor[e]``: where the last query on this edge fell (sorted queries walk it forward)."""
    if hi - lo == 1:
        _copy_row(trans, rots, lo, out_p, out_q)
        return
    i = _interval(t, stamps, lo, hi, cursor, e)
    u = float(t - stamps[i]) / float(stamps[i + 1] - stamps[i])
    if u <= 0.0 or u >= 1.0:  # at a stamp: the stored transform itself
        _copy_row(trans, rots, i if u <= 0.0 else i + 1, out_p, out_q)
        return
    for a in range(3):
        out_p[a] = trans[i, a] + u * (trans[i + 1, a] - trans[i, a])  # p_i + u (p_i+1 - p_i)
    th = theta[i]  # cos th = q_i . q_i+1, the rows in one hemisphere (the shorter arc)
    if th == 0.0:
        w0, w1 = 1.0 - u, u
    else:
        s = math.sin(th)
        w0 = math.sin((1.0 - u) * th) / s
        w1 = math.sin(u * th) / s
    norm = 0.0
    for a in range(4):
        out_q[a] = w0 * rots[i, a] + w1 * rots[i + 1, a]
        norm += out_q[a] * out_q[a]
    norm = math.sqrt(norm)
    for a in range(4):
        out_q[a] /= norm


@njit(cache=True, nogil=True)
def _compose(
    p: NDArray[np.float64], q: NDArray[np.float64], pe: NDArray[np.float64], qe: NDArray[np.float64]
) -> None:
    """(p, q) <- (p + R(q) pe, q qe) in place: T <- T T_e."""
    x, y, z, w = q[0], q[1], q[2], q[3]
    # R(q) v = v + 2 w (u x v) + 2 u x (u x v), u = (x, y, z)
    cx = y * pe[2] - z * pe[1]
    cy = z * pe[0] - x * pe[2]
    cz = x * pe[1] - y * pe[0]
    p[0] += pe[0] + 2.0 * (w * cx + (y * cz - z * cy))
    p[1] += pe[1] + 2.0 * (w * cy + (z * cx - x * cz))
    p[2] += pe[2] + 2.0 * (w * cz + (x * cy - y * cx))
    bx, by, bz, bw = qe[0], qe[1], qe[2], qe[3]
    q[0] = w * bx + x * bw + y * bz - z * by
    q[1] = w * by - x * bz + y * bw + z * bx
    q[2] = w * bz + x * by - y * bx + z * bw
    q[3] = w * bw - x * bx - y * by - z * bz


@njit(cache=True, nogil=True)
def chain_lookup(
    t: NDArray[np.int64],
    stamps: NDArray[np.int64],
    trans: NDArray[np.float64],
    rots: NDArray[np.float64],
    theta: NDArray[np.float64],
    offsets: NDArray[np.int64],
    n_target: int,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """T_target_source (translations (N, 3), quaternions (N, 4)) at times t (N,): edges
    0..n_target-1 lead from the common ancestor down to the target, the rest down to the source."""
    n = t.shape[0]
    n_edges = offsets.shape[0] - 1
    out_p = np.empty((n, 3))
    out_q = np.empty((n, 4))
    pe = np.empty(3)
    qe = np.empty(4)
    pt = np.empty(3)
    qt = np.empty(4)
    ps = np.empty(3)
    qs = np.empty(4)
    cursor = offsets[:-1].copy()
    for e in range(n_edges):
        cursor[e] = min(cursor[e], max(offsets[e + 1] - 2, offsets[e]))
    for k in range(n):
        pt[:] = 0.0
        ps[:] = 0.0
        qt[:] = 0.0
        qs[:] = 0.0
        qt[3] = 1.0
        qs[3] = 1.0
        for e in range(n_edges):
            _edge(t[k], stamps, trans, rots, theta, offsets[e], offsets[e + 1], cursor, e, pe, qe)
            if e < n_target:
                _compose(pt, qt, pe, qe)
            else:
                _compose(ps, qs, pe, qe)
        # A_t^-1 A_s: (R_t^T (p_s - p_t), conj(q_t) q_s)
        for a in range(3):
            pe[a] = ps[a] - pt[a]
        qt[0], qt[1], qt[2] = -qt[0], -qt[1], -qt[2]
        ps[:] = 0.0
        qe[0], qe[1], qe[2], qe[3] = qt[0], qt[1], qt[2], qt[3]
        _compose(ps, qe, pe, qs)  # ps = R(conj q_t) (p_s - p_t), qe = conj(q_t) q_s
        out_p[k] = ps
        out_q[k] = qe
    return out_p, out_q


@njit(cache=True, nogil=True)
def rotate_rows(q: NDArray[np.float64], v: NDArray[np.float64]) -> NDArray[np.float64]:
    """R(q_i) v_i for unit quaternions q (N, 4) x y z w and vectors v (N, 3), row by row:
    v' = v + 2 w (u x v) + 2 u x (u x v), u = (x, y, z) (tf_tree.quat_rotate's formula)."""
    n = q.shape[0]
    out = np.empty((n, 3))
    for i in range(n):
        ux, uy, uz, w = q[i, 0], q[i, 1], q[i, 2], q[i, 3]
        vx, vy, vz = v[i, 0], v[i, 1], v[i, 2]
        cx, cy, cz = uy * vz - uz * vy, uz * vx - ux * vz, ux * vy - uy * vx  # u x v
        dx, dy, dz = uy * cz - uz * cy, uz * cx - ux * cz, ux * cy - uy * cx  # u x (u x v)
        out[i, 0] = vx + 2.0 * (w * cx + dx)
        out[i, 1] = vy + 2.0 * (w * cy + dy)
        out[i, 2] = vz + 2.0 * (w * cz + dz)
    return out
