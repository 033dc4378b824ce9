"""Sliding friction inside one contact: when the tangential force is one Coulomb law, only the
contact's normal can tell two pieces of it apart.

A tool wiping a surface (circles, a raster's strokes and reversals) is one constraint, the
surface, while its tangential force is friction's: f_t = mu f_n u along the sliding direction u
(its sign the sensor's convention), a force that turns with the stroke and flips at each
reversal. The linear impedance model reads it as a tangential stiffness, damping and offset that
change from stroke to stroke (a skew K on a circle, c changing sign on a raster), so the contrast
along the tangents, the force jump at a reversal and the bands (the fits' residuals hold the
friction they cannot follow) keep boundaries that are no change of constraint.

The evidence that the two sides of a boundary are one sliding contact is positive, from the
data (``sliding_normals``): one Coulomb law with one coefficient, fitted over both sides,

    f_t(k) = c_t + (mu f_n(k) + d) u(k),   u = v_t / sqrt(|v_t|^2 + v_s^2)

(c_t the sensor's tangential offset, d = -mu f_n0 with f_n0 its free level of the normal force;
f_n = n^T f, f_t = (I - n n^T) f, v_t the tip's tangential velocity; v_s = ``SLIDE_SPEED``:
below it the tip is not sliding and u fades to 0), explains the tangential force on each side:
the mean squared residual there is at most 1 - ``SLIDE_SHARE`` of the tangential force's
variance over both sides (one stroke between two reversals has little tangential variance of its
own, the reversal between two strokes much). The normal n is the axis along which the
friction-free force f - (mu f_n + d) u varies most (a rigid surface's reaction lies along its
normal however hard it is pushed; the sensor's offsets, constant, and a stroke's friction, one
way all along it, tilt the mean force instead): the law is fitted in the tangent plane of the
mean force's direction, then again in that of the friction-free force's axis. A contact met
sideways (a sponge beside the pad) adds an elastic tangential force no friction law explains
across both sides; a stuck or still tip has no sliding direction.

Then the boundary is judged along the two sides' normals alone, each side's friction-free axis
(``sliding_evidence``): the stiffness contrast along them (``normal_contrast``: as
contrast.stiffness_contrast's, with each side's passivity defect taken along the normals too,
since friction's skew or indefinite tangential K is what makes a sliding fit non-passive), the
force jump at the boundary along their mean (a friction reversal jumps tangentially), and for
an on-line boundary whether both sides are determined along them (``normals_determined``,
evidence.determined's bands; the merged fit's residual holds the friction reversal one linear
model cannot follow, so it is not asked): a surface turning soft, a contact lost or a second
surface pushed on still change the stiffness or the force along a normal.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

from impercept.params import RefineParams
from impercept.segment.batch import BatchEstimate
from impercept.segment.contrast import sides_contrast

__all__ = [
    "friction_residuals",
    "friction_share",
    "normal_contrast",
    "normal_jump",
    "normals_determined",
    "sliding_evidence",
    "sliding_normals",
]


def friction_residuals(
    p_r_m: NDArray[np.float64],
    f_N: NDArray[np.float64],
    period_s: float,
    k0: int,
    k1: int,
    normal: NDArray[np.float64],
    slide_speed: float,
) -> tuple[NDArray[np.float64], float, int, NDArray[np.float64]]:
    """(squared residual |f_t - fit|^2 of each sample, the tangential force's variance |f_t -
    mean f_t|^2 per sample, the first sample's index, the fitted friction (mu f_n + d) u of each
    sample (m, 3)) of the least-squares fit of one Coulomb
    law (module doc) over samples k0 .. k1-1 (those with a sample either side: central
    differences): the 2 m tangential force components on [c_t (2), mu f_n u, d u]. Empty where
    fewer than 5 samples. p_r_m, f_N (N, 3): the tip's positions [m] and forces [N]; normal (3,)
    unit; slide_speed [m/s]."""
    n_all = p_r_m.shape[0]
    lo, hi = max(k0, 1), min(k1, n_all - 1)
    m = hi - lo
    if m < 5:
        return np.zeros(0), 0.0, lo, np.zeros((0, 3))
    t1, t2 = _tangents(normal)
    f = f_N[lo:hi]
    ft1, ft2, fn = f @ t1, f @ t2, f @ normal  # f_t in the tangent basis, f_n = n^T f
    q1, q2 = p_r_m[lo - 1 : hi + 1] @ t1, p_r_m[lo - 1 : hi + 1] @ t2
    vt1, vt2 = (q1[2:] - q1[:-2]) / (2.0 * period_s), (q2[2:] - q2[:-2]) / (2.0 * period_s)  # v_t(k), central
    scale = 1.0 / np.sqrt(vt1 * vt1 + vt2 * vt2 + slide_speed**2)
    u1, u2 = vt1 * scale, vt2 * scale  # u = v_t / sqrt(|v_t|^2 + v_s^2)
    # the normal equations of the 2 m rows [e_j (c_t), f_n u_j (mu), u_j (d)] -> f_t,j, j = 1, 2
    uu = u1 * u1 + u2 * u2
    su1, su2, sfu1, sfu2 = float(u1.sum()), float(u2.sum()), float(fn @ u1), float(fn @ u2)
    s_fuu, s_uu = float(fn @ uu), float(uu.sum())
    gram = np.array([
        [m, 0.0, sfu1, su1],
        [0.0, m, sfu2, su2],
        [sfu1, sfu2, float((fn * fn) @ uu), s_fuu],
        [su1, su2, s_fuu, s_uu],
    ])  # fmt: skip
    ftu = ft1 * u1 + ft2 * u2  # u . f_t
    rhs = np.array([float(ft1.sum()), float(ft2.sum()), float(fn @ ftu), float(ftu.sum())])
    coef, *_ = np.linalg.lstsq(gram, rhs, rcond=None)  # least squares; min-norm where u vanishes
    w = coef[2] * fn + coef[3]  # mu f_n + d
    r1, r2 = ft1 - coef[0] - w * u1, ft2 - coef[1] - w * u2
    d1, d2 = ft1 - ft1.mean(), ft2 - ft2.mean()
    variance = float(d1 @ d1 + d2 @ d2) / m
    friction = np.outer(w * u1, t1) + np.outer(w * u2, t2)  # (mu f_n + d) u, back in 3-D
    return r1 * r1 + r2 * r2, variance, lo, friction


def friction_share(
    p_r_m: NDArray[np.float64],
    f_N: NDArray[np.float64],
    period_s: float,
    k0: int,
    k1: int,
    normal: NDArray[np.float64],
    slide_speed: float,
) -> float:
    """The share of the tangential force's variance over samples k0 .. k1-1 that one Coulomb
    law explains (``friction_residuals``): 1 - RSS / TSS; 0 where there are fewer than 5 samples
    or no tangential force variance."""
    r2, variance, _, _ = friction_residuals(p_r_m, f_N, period_s, k0, k1, normal, slide_speed)
    if r2.size == 0 or not variance > 0:
        return 0.0
    return 1.0 - float(np.mean(r2)) / variance


def sliding_normals(
    p_r_m: NDArray[np.float64],
    f_N: NDArray[np.float64],
    period_s: float,
    k0: int,
    k: int,
    k1: int,
    normal: NDArray[np.float64],
    rp: RefineParams,
) -> NDArray[np.float64] | None:
    """The two sides' contact normals (3, 2) with friction taken out (each the unit direction of
    its mean force less the fitted friction: a stroke's friction, one way all along it, tilts the
    mean force by up to atan(mu)) where one Coulomb law fitted over both sides k0 .. k-1 and
    k .. k1-1 of a boundary, in the tangent plane of ``normal`` (``friction_residuals``), leaves
    on each side a mean squared residual of at most 1 - SLIDE_SHARE of the tangential force's
    variance over both: the same friction explains each side's tangential force (a side with
    little tangential force of its own, one stroke between reversals, is judged by how well the
    law fits it, not by its own small variance). None where it does not. Compiled
    (``_sliding_normals``; tests/test_sliding.py holds it to friction_residuals and
    _push_direction, composed as this doc says)."""
    out = np.empty((3, 2))
    p, f, n = (np.ascontiguousarray(a, dtype=np.float64) for a in (p_r_m, f_N, normal))
    if not _sliding_normals(p, f, period_s, k0, k, k1, n, rp.SLIDE_SPEED, rp.SLIDE_SHARE, out):
        return None
    return out


def _push_direction(f: NDArray[np.float64]) -> NDArray[np.float64]:
    """The unit direction (3,) along which forces f (m, 3) vary most (the principal axis of
    their covariance: a rigid surface's reaction without friction lies along its normal however
    hard it is pushed, while the sensor's offsets, constant, do not vary), signed as their mean."""
    centred = f - f.mean(axis=0)
    _, vec = np.linalg.eigh(centred.T @ centred)
    axis: NDArray[np.float64] = vec[:, 2]
    return axis if float(axis @ f.mean(axis=0)) >= 0 else -axis


def _tangents(n: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Two unit vectors orthogonal to the unit n (3,) and to each other."""
    n0, n1, n2 = (float(c) for c in n)
    j = int(np.argmin(np.abs(n)))  # the axis least along n: t1 = n x e_j / |n x e_j|
    t = (0.0, n2, -n1) if j == 0 else (-n2, 0.0, n0) if j == 1 else (n1, -n0, 0.0)
    norm = math.sqrt(t[0] ** 2 + t[1] ** 2 + t[2] ** 2)
    a0, a1, a2 = t[0] / norm, t[1] / norm, t[2] / norm
    t1 = np.array((a0, a1, a2))
    return t1, np.array((n1 * a2 - n2 * a1, n2 * a0 - n0 * a2, n0 * a1 - n1 * a0))  # n x t1


def normal_jump(a: BatchEstimate, b: BatchEstimate, x: NDArray[np.float64], n: NDArray[np.float64]) -> float:
    """|n^T (Theta_a^T x - Theta_b^T x)|: how much two models disagree about the force along the
    unit n (3,) in state x (10,) [N] (contrast.force_jump's difference, along n)."""
    return abs(float(n @ (a.theta_I.T @ x - b.theta_I.T @ x)))


def normals_determined(
    fits: tuple[BatchEstimate | None, ...],
    normals: NDArray[np.float64],
    a_param: float,
    kv: float,
    rp: RefineParams,
) -> bool:
    """Whether every fit pins the stiffness down along each column of normals (3, m): the band
    sqrt(A (v^T S v)(v^T G_KK v)) at most DETERMINED x Kv (x the largest |k| there when Kv is
    inf), as evidence.determined asks along the direction that changed. Compiled
    (``_determined_along``)."""
    v = np.ascontiguousarray(normals, dtype=np.float64)
    for est in fits:
        if est is None or not _determined_along(v, est.theta_I, est.s_eff, est.g, a_param, kv, rp.DETERMINED):
            return False
    return True


@njit(cache=True, nogil=True)
def _determined_along(v: NDArray[np.float64], theta: NDArray[np.float64], s_eff: NDArray[np.float64],
                      g: NDArray[np.float64], a_param: float, kv: float, limit: float) -> bool:  # fmt: skip
    """``normals_determined`` of one fit (theta_I (10, 3), s_eff (3, 3), g (10, 10))."""
    for r in range(1, 4):
        for c in range(3):
            if not math.isfinite(theta[r, c]):
                return False
    for j in range(v.shape[1]):
        k, band = _along(v, j, theta, s_eff, g, a_param)
        scale = kv if math.isfinite(kv) else max(1.0, abs(k))
        if not band <= limit * scale:
            return False
    return True


@njit(cache=True, nogil=True)
def _along(v: NDArray[np.float64], j: int, theta: NDArray[np.float64], s_eff: NDArray[np.float64],
           g: NDArray[np.float64], a_param: float) -> tuple[float, float]:  # fmt: skip
    """(v^T K v, its band sqrt(A (v^T S v)(v^T G_KK v))) along column j of v (3, m); K[a, b] =
    theta[1 + b, a], G_KK = g[1:4, 1:4] (contrast.py's band)."""
    k = 0.0
    sv = 0.0
    gv = 0.0
    for b in range(3):  # (v^T M) v, as numpy's v @ M @ v
        kr = 0.0
        sr = 0.0
        gr = 0.0
        for a in range(3):
            kr += v[a, j] * theta[1 + b, a]
            sr += v[a, j] * s_eff[a, b]
            gr += v[a, j] * g[1 + a, 1 + b]
        k += kr * v[b, j]
        sv += sr * v[b, j]
        gv += gr * v[b, j]
    return k, math.sqrt(max(0.0, a_param * sv * gv))


def normal_contrast(
    a: BatchEstimate,
    b: BatchEstimate,
    normals: NDArray[np.float64],
    a_param: float,
    kv: float,
    motion: tuple[float, float],
    rp: RefineParams,
) -> float:
    """contrast.stiffness_contrast along the columns v of normals (3, m) with each side's
    passivity defect taken along them too: max over v of min(|k_a - k_b| / (se_a + se_b),
    relative change of k_env / RELATIVE_CHANGE), k = v^T K v, band b = sqrt(A (v^T S v)(v^T G_KK v)),
    se = max(b / max(motion, 1)^(MOTION_POWER / 2), PASSIVITY x defect), defect = max over v of
    max(0, -k - b), k_env = k Kv / (Kv - k) (inf from Kv on; a value within its band of Kv is
    rigid). The principal defect stiffness_contrast takes is, on a sliding contact, friction's
    negative tangential stiffness (a skew or indefinite K in the tangent plane), not a sign that
    the fit is not the environment's along the normal."""
    root_a, root_b = (max(mot, 1.0) ** (rp.MOTION_POWER / 2) for mot in motion)
    return _contrast_along_normals(
        np.ascontiguousarray(normals, dtype=np.float64), a.theta_I, a.s_eff, a.g, b.theta_I, b.s_eff, b.g,
        a_param, kv, root_a, root_b, rp.PASSIVITY, rp.RELATIVE_CHANGE,
    )  # fmt: skip


@njit(cache=True, nogil=True)
def _contrast_along_normals(v: NDArray[np.float64], ta: NDArray[np.float64], sa: NDArray[np.float64],
                            ga: NDArray[np.float64], tb: NDArray[np.float64], sb: NDArray[np.float64],
                            gb: NDArray[np.float64], a_param: float, kv: float, root_a: float,
                            root_b: float, passivity: float, relative_change: float) -> float:  # fmt: skip
    """``normal_contrast`` compiled; root_a, root_b: max(motion, 1)^(MOTION_POWER / 2) of each side."""
    for r in range(1, 4):
        for c in range(3):
            if not (math.isfinite(ta[r, c]) and math.isfinite(tb[r, c])):
                return math.inf
    m = v.shape[1]
    k1, b1, k2, b2 = np.empty(m), np.empty(m), np.empty(m), np.empty(m)
    defect_a = 0.0
    defect_b = 0.0
    for j in range(m):
        k1[j], b1[j] = _along(v, j, ta, sa, ga, a_param)
        k2[j], b2[j] = _along(v, j, tb, sb, gb, a_param)
        defect_a = max(defect_a, -k1[j] - b1[j])  # max over v of max(0, -k - b)
        defect_b = max(defect_b, -k2[j] - b2[j])
    return sides_contrast(k1, b1, k2, b2, 0, root_a, root_b, passivity * defect_a, passivity * defect_b,
                          kv, relative_change)  # fmt: skip




def sliding_evidence(
    sides: tuple[BatchEstimate, BatchEstimate],
    normals: NDArray[np.float64],
    x: NDArray[np.float64],
    motion: tuple[float, float],
    scale_N: float,
    a_param: float,
    kv: float,
    rp: RefineParams,
) -> tuple[float, str]:
    """(contrast, "contrast" or "") across a boundary inside one sliding contact (module doc):
    the larger of the stiffness contrast along the two sides' contact normals (3, 2) and the
    force jump at state x along their mean normal over FORCE_JUMP x the log's force scale; > 1
    (MERGE_FACTOR): a different constraint."""
    a, b = sides
    out = normal_contrast(a, b, normals, a_param, kv, motion, rp)
    mean = normals[:, 0] + normals[:, 1]
    norm = float(np.linalg.norm(mean))
    if scale_N > 0 and rp.FORCE_JUMP > 0 and norm > 0:
        out = max(out, normal_jump(a, b, x, mean / norm) / (rp.FORCE_JUMP * scale_N))
    return out, ("contrast" if out > rp.MERGE_FACTOR else "")


@njit(cache=True, nogil=True)
def _sliding_normals(p: NDArray[np.float64], f: NDArray[np.float64], period_s: float, k0: int, k: int,
                     k1: int, normal: NDArray[np.float64], slide_speed: float, share: float,
                     out: NDArray[np.float64]) -> bool:  # fmt: skip
    """``sliding_normals`` compiled: True with the two sides' normals in out (3, 2), False where
    it returns None. The fits of ``friction_residuals`` (its sums in one pass, the 4 x 4 normal
    equations solved as lstsq does: least squares, min-norm where u vanishes) and the axes of
    ``_push_direction`` (the 3 x 3 covariance's principal eigenvector, by Jacobi rotations)."""
    n_all = p.shape[0]
    lo, hi = max(k0, 1), min(k1, n_all - 1)
    m = hi - lo
    cut = k - lo
    if m < 5 or not 0 < cut < m:
        return False
    cols = np.empty((m, 5))  # f_n, f_t1, f_t2, u1, u2 of each sample
    pushed = np.empty((m, 3))  # the force less its fitted friction
    t1, t2, coef, _, _ = _friction_fit(p, f, period_s, lo, hi, normal, slide_speed, cols)
    mean = _push(f, lo, cols, t1, t2, coef, pushed, 0, m)
    again = _axis(pushed, 0, m, mean)  # the friction-free force's axis: fit again in its tangent plane
    t1, t2, coef, sum1, sum2 = _friction_fit(p, f, period_s, lo, hi, again, slide_speed, cols)
    mean1, mean2 = sum1 / m, sum2 / m  # the tangential force's mean
    variance = 0.0
    rss_a = 0.0
    rss_b = 0.0
    c0, c1, c2, c3 = coef[0], coef[1], coef[2], coef[3]
    for j in range(m):
        fn, ft1, ft2, u1, u2 = cols[j, 0], cols[j, 1], cols[j, 2], cols[j, 3], cols[j, 4]
        d1, d2 = ft1 - mean1, ft2 - mean2
        variance += d1 * d1 + d2 * d2
        w = c2 * fn + c3  # mu f_n + d
        r1, r2 = ft1 - c0 - w * u1, ft2 - c1 - w * u2
        if j < cut:
            rss_a += r1 * r1 + r2 * r2
        else:
            rss_b += r1 * r1 + r2 * r2
    variance /= m
    if not variance > 0:
        return False
    limit = (1.0 - share) * variance
    if not (rss_a / cut <= limit and rss_b / (m - cut) <= limit):
        return False
    for j0, j1, c in ((0, cut, 0), (cut, m, 1)):
        side = _push(f, lo, cols, t1, t2, coef, pushed, j0, j1)
        axis = _axis(pushed, j0, j1, side)
        for r in range(3):
            out[r, c] = axis[r]
    return True


@njit(cache=True, nogil=True)
def _friction_fit(p: NDArray[np.float64], f: NDArray[np.float64], period_s: float, lo: int, hi: int,
                  normal: NDArray[np.float64], slide_speed: float,
                  cols: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64],
                                                      NDArray[np.float64], float, float]:  # fmt: skip
    """(t1, t2, [c_t1, c_t2, mu, d], sum of f_t1, sum of f_t2) of ``friction_residuals``'s fit
    over samples lo .. hi-1, with f_n, f_t1, f_t2, u1, u2 of each sample into cols (hi - lo, 5)."""
    n0, n1, n2 = normal[0], normal[1], normal[2]
    t1 = _tangent(n0, n1, n2)
    a0, a1, a2 = t1[0], t1[1], t1[2]
    b0, b1, b2 = n1 * a2 - n2 * a1, n2 * a0 - n0 * a2, n0 * a1 - n1 * a0  # t2 = n x t1
    m = hi - lo
    vs2 = slide_speed * slide_speed
    two_t = 2.0 * period_s
    g02 = g03 = g12 = g13 = g22 = g23 = g33 = 0.0
    r0 = r1 = r2 = r3 = 0.0
    for j in range(m):
        i = lo + j
        fx, fy, fz = f[i, 0], f[i, 1], f[i, 2]
        ft1 = fx * a0 + fy * a1 + fz * a2
        ft2 = fx * b0 + fy * b1 + fz * b2
        fn = fx * n0 + fy * n1 + fz * n2  # f_n = n^T f
        dx, dy, dz = p[i + 1, 0] - p[i - 1, 0], p[i + 1, 1] - p[i - 1, 1], p[i + 1, 2] - p[i - 1, 2]
        vt1 = (dx * a0 + dy * a1 + dz * a2) / two_t  # v_t(k), central
        vt2 = (dx * b0 + dy * b1 + dz * b2) / two_t
        scale = 1.0 / math.sqrt(vt1 * vt1 + vt2 * vt2 + vs2)
        u1, u2 = vt1 * scale, vt2 * scale  # u = v_t / sqrt(|v_t|^2 + v_s^2)
        uu = u1 * u1 + u2 * u2
        ftu = ft1 * u1 + ft2 * u2  # u . f_t
        # the normal equations of the rows [e_j (c_t), f_n u_j (mu), u_j (d)] -> f_t,j
        g02 += fn * u1
        g03 += u1
        g12 += fn * u2
        g13 += u2
        g22 += fn * fn * uu
        g23 += fn * uu
        g33 += uu
        r0 += ft1
        r1 += ft2
        r2 += fn * ftu
        r3 += ftu
        cols[j, 0], cols[j, 1], cols[j, 2], cols[j, 3], cols[j, 4] = fn, ft1, ft2, u1, u2
    g = np.array([
        [m, 0.0, g02, g03],
        [0.0, m, g12, g13],
        [g02, g12, g22, g23],
        [g03, g13, g23, g33],
    ])  # fmt: skip
    rhs = np.array((r0, r1, r2, r3))
    return t1, np.array((b0, b1, b2)), _least_squares(g, rhs), r0, r1


@njit(cache=True, nogil=True)
def _tangent(n0: float, n1: float, n2: float) -> NDArray[np.float64]:
    """``_tangents``' t1: n x e_j / |n x e_j| with e_j the axis least along n."""
    a0, a1, a2 = abs(n0), abs(n1), abs(n2)
    if a0 <= a1 and a0 <= a2:
        t = np.array((0.0, n2, -n1))
    elif a1 <= a2:
        t = np.array((-n2, 0.0, n0))
    else:
        t = np.array((n1, -n0, 0.0))
    return t / math.sqrt(t[0] * t[0] + t[1] * t[1] + t[2] * t[2])


@njit(cache=True, nogil=True)
def _push(f: NDArray[np.float64], lo: int, cols: NDArray[np.float64], t1: NDArray[np.float64],
          t2: NDArray[np.float64], coef: NDArray[np.float64], pushed: NDArray[np.float64], j0: int,
          j1: int) -> NDArray[np.float64]:  # fmt: skip
    """pushed[j] = f[lo + j] - (mu f_n + d)(u1 t1 + u2 t2) for j0 <= j < j1: the force less its
    fitted friction; returns their mean (3,)."""
    a0, a1, a2, b0, b1, b2 = t1[0], t1[1], t1[2], t2[0], t2[1], t2[2]
    c2, c3 = coef[2], coef[3]
    s0 = s1 = s2 = 0.0
    for j in range(j0, j1):
        w = c2 * cols[j, 0] + c3  # mu f_n + d
        x, y = w * cols[j, 3], w * cols[j, 4]
        i = lo + j
        q0 = f[i, 0] - (x * a0 + y * b0)
        q1 = f[i, 1] - (x * a1 + y * b1)
        q2 = f[i, 2] - (x * a2 + y * b2)
        pushed[j, 0], pushed[j, 1], pushed[j, 2] = q0, q1, q2
        s0 += q0
        s1 += q1
        s2 += q2
    n = j1 - j0
    return np.array((s0 / n, s1 / n, s2 / n))


@njit(cache=True, nogil=True)
def _axis(x: NDArray[np.float64], j0: int, j1: int, mean: NDArray[np.float64]) -> NDArray[np.float64]:
    """``_push_direction`` of rows j0 .. j1-1 of x (m, 3), their mean given: the principal axis
    of their covariance, signed as their mean."""
    m0, m1, m2 = mean[0], mean[1], mean[2]
    c00 = c01 = c02 = c11 = c12 = c22 = 0.0
    for j in range(j0, j1):
        d0, d1, d2 = x[j, 0] - m0, x[j, 1] - m1, x[j, 2] - m2
        c00 += d0 * d0
        c01 += d0 * d1
        c02 += d0 * d2
        c11 += d1 * d1
        c12 += d1 * d2
        c22 += d2 * d2
    cov = np.array([[c00, c01, c02], [c01, c11, c12], [c02, c12, c22]])
    vals, vecs = _jacobi(cov)
    top = 0
    for r in range(1, 3):
        if vals[r] >= vals[top]:
            top = r
    axis = vecs[:, top].copy()
    if axis[0] * m0 + axis[1] * m1 + axis[2] * m2 < 0:
        axis = -axis
    return axis


@njit(cache=True, nogil=True)
def _least_squares(g: NDArray[np.float64], rhs: NDArray[np.float64]) -> NDArray[np.float64]:
    """The min-norm least-squares solution of g x = rhs for a symmetric g (n, n), as
    np.linalg.lstsq(g, rhs, rcond=None): singular values (here |eigenvalues|) at most
    n eps times the largest taken as 0."""
    vals, vecs = _jacobi(g)
    n = g.shape[0]
    top = 0.0
    for r in range(n):
        top = max(top, abs(vals[r]))
    cutoff = n * 2.220446049250313e-16 * top
    x = np.zeros(n)
    for c in range(n):
        if abs(vals[c]) > cutoff:
            proj = 0.0
            for r in range(n):
                proj += vecs[r, c] * rhs[r]
            proj /= vals[c]
            for r in range(n):
                x[r] += proj * vecs[r, c]
    return x


@njit(cache=True, nogil=True)
def _jacobi(a_in: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(eigenvalues (n,), eigenvectors (n, n) as columns) of the symmetric a (n, n), by cyclic
    Jacobi rotations (each zeroes one off-diagonal element: a' = J^T a J) until none is left
    above the rounding of its diagonal."""
    a = a_in.copy()
    n = a.shape[0]
    v = np.eye(n)
    for sweep in range(64):
        off = 0.0
        for r in range(n):
            for c in range(r + 1, n):
                off += abs(a[r, c])
        if off == 0.0:
            break
        for r in range(n - 1):
            for c in range(r + 1, n):
                arc = a[r, c]
                if arc == 0.0:
                    continue
                arr, acc = a[r, r], a[c, c]
                small = 100.0 * abs(arc)
                if sweep > 3 and abs(arr) + small == abs(arr) and abs(acc) + small == abs(acc):
                    a[r, c] = a[c, r] = 0.0  # below the rounding of both diagonal elements
                    continue
                _rotate(a, v, r, c)
    vals = np.empty(n)
    for r in range(n):
        vals[r] = a[r, r]
    return vals, v


@njit(cache=True, nogil=True)
def _rotate(a: NDArray[np.float64], v: NDArray[np.float64], r: int, c: int) -> None:
    """One Jacobi rotation J (in the plane r, c) zeroing a[r, c]: a <- J^T a J, v <- v J, with
    tan(phi) the smaller root of t^2 + 2 theta t - 1 = 0, theta = (a_cc - a_rr) / (2 a_rc)."""
    n = a.shape[0]
    theta = (a[c, c] - a[r, r]) / (2.0 * a[r, c])
    t = 1.0 / (abs(theta) + math.sqrt(theta * theta + 1.0))
    if theta < 0:
        t = -t
    cos = 1.0 / math.sqrt(t * t + 1.0)
    sin = t * cos
    for i in range(n):  # columns r, c: a J
        air, aic = a[i, r], a[i, c]
        a[i, r] = cos * air - sin * aic
        a[i, c] = sin * air + cos * aic
    for i in range(n):  # rows r, c: J^T (a J)
        ari, aci = a[r, i], a[c, i]
        a[r, i] = cos * ari - sin * aci
        a[c, i] = sin * ari + cos * aci
    a[r, c] = a[c, r] = 0.0
    for i in range(n):
        vir, vic = v[i, r], v[i, c]
        v[i, r] = cos * vir - sin * vic
        v[i, c] = sin * vir + cos * vic
