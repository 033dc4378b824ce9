"""One sliding contact judged along its normals (RefineParams.SLIDE_MERGE, segment/sliding.py).

Analytic cases: a tip circling on a surface with Coulomb friction f_t = -mu f_n v/|v| has a
tangential force that one friction law explains exactly (share 1), while an elastic tangential
spring f_t = -k (p - centre) on the same circle is radial, orthogonal to the sliding direction
(share 0), and a tip at rest has no sliding direction. On a simulated wiping log the boundaries
inside the one surface's contact merge with the rule and stay without it; a surface turning
soft under the same wiping keeps its boundary. On a tilted raster with a sensor offset the
friction-free force's axis is the surface normal, which the mean force is not, and a sponge met
sideways is no sliding contact."""

from __future__ import annotations

import dataclasses
import itertools
import math

import numpy as np
import pytest
from numpy.typing import NDArray

from impercept import Params, estimate
from impercept.estimate.result import EstimationResult
from impercept.params import RefineParams
from impercept.segment.batch import BatchEstimate, batch_estimate
from impercept.segment.factor import RowBlocks
from impercept.segment.refine import merge_within
from impercept.segment.sliding import (
    _jacobi,
    _least_squares,
    _push_direction,
    friction_residuals,
    friction_share,
    normal_contrast,
    normals_determined,
    sliding_normals,
)
from impercept.simulate.hand_wiping import raster_path

T = 0.01
W = 2 * np.pi * 0.8  # circles of 3 cm at 0.8 Hz
Z = np.array([0.0, 0.0, 1.0])


def _circle(n: int) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """(t, positions (n, 3), unit velocity (n, 2)) of a tip circling in the x-y plane."""
    t = np.arange(n) * T
    p = np.column_stack([0.03 * np.cos(W * t), 0.03 * np.sin(W * t), np.zeros(n)])
    v = np.column_stack([-np.sin(W * t), np.cos(W * t)])
    return t, p, v


def test_coulomb_friction_on_a_circle_is_explained_and_a_tangential_spring_is_not() -> None:
    t, p, v = _circle(600)
    push = 20.0 * (1.0 + 0.25 * np.sin(2 * np.pi * 0.6 * t))  # a hand's varying push
    offset = np.array([0.4, -0.7, 0.9])
    friction = np.column_stack([-0.3 * push[:, None] * v, push]) + offset
    assert friction_share(p, friction, T, 0, 600, Z, 0.005) == pytest.approx(1.0, abs=1e-4)
    spring = np.column_stack([-500.0 * p[:, :2], push]) + offset  # radial: orthogonal to v
    assert friction_share(p, spring, T, 0, 600, Z, 0.005) == pytest.approx(0.0, abs=1e-2)
    still = np.zeros_like(p)  # no sliding: u fades to 0, nothing explained
    rng = np.random.default_rng(0)
    noisy = np.column_stack([rng.normal(0, 1.0, (600, 2)), push])
    assert friction_share(still, noisy, T, 0, 600, Z, 0.005) < 0.05
    assert friction_share(p, friction, T, 0, 3, Z, 0.005) == 0.0  # too few samples


def _wiping(k_after: float, slide: float, seed: int = 0) -> EstimationResult:
    """12 s of wiping circles on a surface of stiffness 20 kN/m (k_after from 6 s on), pushed
    at 20 N +- 25 % with an ease-off to 1 N around 6 s, Coulomb friction mu = 0.3, estimated
    with SLIDE_MERGE = slide."""
    n = 1200
    t, p, v = _circle(n)
    ease = 1.0 - 0.95 * np.exp(-0.5 * ((t - 6.0) / 0.15) ** 2)
    push = 20.0 * (1.0 + 0.25 * np.sin(2 * np.pi * 0.6 * t)) * ease
    k = np.where(t < 6.0, 20_000.0, k_after)
    p = p + np.column_stack([np.zeros((n, 2)), 0.35 - push / k])  # the tip sits push / k deep
    rng = np.random.default_rng(seed)
    f = np.column_stack([-0.3 * push[:, None] * v, -push]) + np.array([0.4, -0.7, 0.9])
    f = f + rng.normal(0.0, 0.02, f.shape)
    used, _ = Params().for_period(T)
    used = dataclasses.replace(used, refinement=dataclasses.replace(used.refinement, SLIDE_MERGE=slide))
    return estimate(t, p, f, used)


def _merged(res: EstimationResult, bounds: list[int]) -> list[int]:
    blocks = RowBlocks(res.p_m, res.f_N, res.du, res.p_r_m[0])
    b = np.asarray(bounds, dtype=np.int64)
    out: list[int] = merge_within(res, b, frozenset(bounds), blocks=blocks, along_frame=True).tolist()
    return out


def test_one_sliding_surface_merges_and_a_surface_turning_soft_stays() -> None:
    bounds = [250, 430, 600, 780, 950]  # inside one contact, none a change
    assert len(_merged(_wiping(20_000.0, 0.0), bounds)) >= 2  # without the rule the tangents keep some
    assert _merged(_wiping(20_000.0, 1.0), bounds) == []
    assert _merged(_wiping(2_000.0, 1.0), bounds) == [600]  # the stiffness along the normal changes there


def test_the_normal_is_the_friction_free_axis_and_a_sponge_met_sideways_is_no_sliding() -> None:
    # a raster (strokes back and forth, the tip stopping at each reversal) on a surface tilted
    # 20 degrees about y, pushed at 15 N +- 30 %, friction mu = 0.4, a sensor offset of 3 N
    # across the surface: the mean force leans by atan(3 / 15) and more, the axis does not
    n = 1500
    t = np.arange(n) * T
    path = raster_path(t, 0.03, 2.0, 0.01, 0.06, 0.3)
    tilt = np.deg2rad(20.0)
    normal = np.array([np.sin(tilt), 0.0, np.cos(tilt)])
    t1 = np.array([np.cos(tilt), 0.0, -np.sin(tilt)])
    t2 = np.array([0.0, 1.0, 0.0])
    p = path[:, :1] * t1 + path[:, 1:] * t2
    v = np.gradient(path, T, axis=0)
    u = v / np.sqrt(np.sum(v * v, axis=1, keepdims=True) + 0.002**2)
    push = 15.0 * (1.0 + 0.3 * np.sin(2 * np.pi * 1.7 * t))
    friction = -0.4 * push[:, None] * (u[:, :1] * t1 + u[:, 1:] * t2)
    f = push[:, None] * normal + friction + 3.0 * t2
    rp = RefineParams()
    mean = f.mean(axis=0) / np.linalg.norm(f.mean(axis=0))
    assert np.degrees(np.arccos(mean @ normal)) > 5.0  # what the mean force says
    got = sliding_normals(p, f, T, 0, 700, n, mean, rp)
    assert got is not None
    assert np.degrees(np.arccos(np.clip(got.T @ normal, -1, 1))).max() < 0.5
    # from sample 700 on a sponge beside the pad pushes back along t1 as the tip goes into it
    sponge = f.copy()
    into = np.maximum(path[700:, 0] - 0.0, 0.0)
    sponge[700:] -= 300.0 * into[:, None] * t1
    assert sliding_normals(p, sponge, T, 0, 700, n, mean, rp) is None


def _literal_sliding_normals(
    p: NDArray[np.float64], f: NDArray[np.float64], bounds: tuple[int, int, int], n: NDArray[np.float64]
) -> NDArray[np.float64] | None:
    """sliding_normals as its doc composes it, from friction_residuals and _push_direction (numpy)."""
    k0, k, k1 = bounds
    rp = RefineParams()
    r2, _, lo, friction = friction_residuals(p, f, T, k0, k1, n, rp.SLIDE_SPEED)
    if r2.size == 0:
        return None
    n = _push_direction(f[lo : lo + r2.size] - friction)
    r2, variance, lo, friction = friction_residuals(p, f, T, k0, k1, n, rp.SLIDE_SPEED)
    cut = k - lo
    if not variance > 0 or not 0 < cut < r2.size:
        return None
    limit = (1.0 - rp.SLIDE_SHARE) * variance
    if not (np.mean(r2[:cut]) <= limit and np.mean(r2[cut:]) <= limit):
        return None
    pushed = f[lo : lo + r2.size] - friction
    return np.column_stack([_push_direction(pushed[:cut]), _push_direction(pushed[cut:])])


def test_the_compiled_fit_is_the_numpy_one() -> None:
    # circles with friction, a sensor offset and noise (accepted), a tangential spring and a
    # still tip (refused), a boundary too near an edge, too few samples
    t, p, v = _circle(900)
    rng = np.random.default_rng(3)
    push = 20.0 * (1.0 + 0.25 * np.sin(2 * np.pi * 0.6 * t))
    tilt = np.array([0.1, -0.05, 1.0]) / np.linalg.norm([0.1, -0.05, 1.0])
    friction = np.column_stack([-0.3 * push[:, None] * v, push]) + np.array([0.4, -0.7, 0.9])
    friction += rng.normal(0.0, 0.05, friction.shape)
    spring = np.column_stack([-500.0 * p[:, :2], push])
    rp = RefineParams()
    cases = [
        (p, friction, (0, 400, 900), Z),
        (p, friction, (100, 520, 880), tilt),
        (p, spring, (0, 400, 900), Z),
        (np.zeros_like(p), friction, (0, 400, 900), Z),
        (p, friction, (0, 1, 900), Z),
        (p, friction, (0, 2, 4), Z),
    ]
    outcomes = []
    for pos, force, bounds, n in cases:
        want = _literal_sliding_normals(pos, force, bounds, n)
        got = sliding_normals(pos, force, T, *bounds, n, rp)
        outcomes.append(got is not None)
        assert (got is None) == (want is None)
        if got is not None and want is not None:
            np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)
    assert outcomes == [True, True, False, False, False, False]


def test_the_compiled_least_squares_and_eigenvectors_are_numpys() -> None:
    rng = np.random.default_rng(5)
    a = rng.normal(size=(4, 6))
    g = a @ a.T
    rhs = rng.normal(size=4)
    np.testing.assert_allclose(_least_squares(g, rhs), np.linalg.solve(g, rhs), rtol=1e-10)
    singular = np.diag([3.0, 3.0, 0.0, 0.0])  # u = 0: the friction columns vanish, min-norm
    singular[0, 1] = singular[1, 0] = 1.0
    want = np.linalg.lstsq(singular, rhs, rcond=None)[0]
    np.testing.assert_allclose(_least_squares(singular, rhs), want, rtol=1e-12, atol=1e-15)
    c = rng.normal(size=(3, 3))
    c = c @ c.T
    vals, vecs = _jacobi(c)
    np.testing.assert_allclose(np.sort(vals), np.linalg.eigvalsh(c), rtol=1e-12)
    np.testing.assert_allclose(c @ vecs, vecs * vals, atol=1e-12)
    np.testing.assert_allclose(vecs.T @ vecs, np.eye(3), atol=1e-14)


def _literal_band(est: BatchEstimate, v: NDArray[np.float64], a_param: float) -> float:
    return math.sqrt(max(0.0, a_param * float(v @ est.s_eff @ v) * float(v @ est.g[1:4, 1:4] @ v)))


def _literal_k_env(k: float, kv: float) -> float:
    if not math.isfinite(kv):
        return k
    if k >= kv:
        return math.inf
    return k * kv / (kv - k) if k > 0 else k


def _literal_relative(k1: float, k2: float) -> float:
    if math.isinf(k1) and math.isinf(k2):
        return 0.0
    if math.isinf(k1) or math.isinf(k2):
        return 1.0
    top = max(abs(k1), abs(k2))
    return abs(k1 - k2) / top if top > 0 else 0.0


def _literal_contrast(
    a: BatchEstimate,
    b: BatchEstimate,
    normals: NDArray[np.float64],
    a_param: float,
    kv: float,
    motion: tuple[float, float],
) -> float:
    """normal_contrast as its doc states it, in numpy and plain floats."""
    rp = RefineParams()
    sides = []
    for est, mot in ((a, motion[0]), (b, motion[1])):
        k = est.theta_I[1:4, :].T
        vals = [float(v @ k @ v) for v in normals.T]
        bands = [_literal_band(est, v, a_param) for v in normals.T]
        defect = max(max(0.0, -kj - bj) for kj, bj in zip(vals, bands, strict=True))
        root = max(mot, 1.0) ** (rp.MOTION_POWER / 2)
        sides.append((vals, bands, [max(bj / root, rp.PASSIVITY * defect) for bj in bands]))
    (k1, b1, se1), (k2, b2, se2) = sides
    out = 0.0
    for j in range(normals.shape[1]):
        significance = abs(k1[j] - k2[j]) / max(se1[j] + se2[j], 1e-300)
        e1 = _literal_k_env(k1[j] + b1[j] if k1[j] >= kv - b1[j] else k1[j], kv)
        e2 = _literal_k_env(k2[j] + b2[j] if k2[j] >= kv - b2[j] else k2[j], kv)
        out = max(out, min(_literal_relative(e1, e2) / rp.RELATIVE_CHANGE, significance))
    return out


def _literal_determined(
    est: BatchEstimate, v: NDArray[np.float64], a_param: float, kv: float, limit: float
) -> bool:
    k = float(v @ est.theta_I[1:4, :].T @ v)
    return _literal_band(est, v, a_param) <= limit * (kv if math.isfinite(kv) else max(1.0, abs(k)))


def test_the_compiled_normal_evidence_is_the_literal_one() -> None:
    # fits of stretches of a wiping log whose surface turns soft at 6 s, along their own normals
    res = _wiping(2_000.0, 1.0)
    blocks = RowBlocks(res.p_m, res.f_N, res.du, res.p_r_m[0])
    prm = res.params
    fits = []
    for k0, k1 in ((100, 400), (400, 590), (610, 900), (900, 1150)):
        est = batch_estimate(
            *blocks.factor(k0, k1), period_s=T, p0_m=res.p_r_m[0], a_param=prm.A, s0_N=prm.S0
        )
        assert est is not None
        fits.append(est)
    tilt = np.array([0.1, 0.0, 1.0]) / np.linalg.norm([0.1, 0.0, 1.0])
    normals = np.column_stack([Z, tilt])
    rp = RefineParams()
    contrasts = []
    for a, b in itertools.pairwise(fits):
        for kv in (prm.Kv, math.inf):
            for motion in ((0.5, 3.0), (40.0, 7.0)):
                want = _literal_contrast(a, b, normals, prm.A, kv, motion)
                got = normal_contrast(a, b, normals, prm.A, kv, motion, rp)
                assert got == pytest.approx(want, rel=1e-10)
                contrasts.append(got)
            for limit in (0.5, 1e-6):
                strict = dataclasses.replace(rp, DETERMINED=limit)
                want_det = all(_literal_determined(e, v, prm.A, kv, limit) for e in (a, b) for v in normals.T)
                assert normals_determined((a, b), normals, prm.A, kv, strict) == want_det
    assert max(contrasts) > 1.0 > min(contrasts)  # the soft surface tells, the one surface does not
    assert normals_determined((fits[0], None), normals, prm.A, prm.Kv, rp) is False
