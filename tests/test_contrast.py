"""What tells two segments apart (segment/contrast.py), on synthetic segments whose stiffness,
offset and passivity are known by construction."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.typing import NDArray

from impercept.params import RefineParams
from impercept.segment.batch import BatchEstimate, batch_estimate
from impercept.segment.contrast import (
    boundary_contrast,
    boundary_state,
    determined_directions,
    force_jump,
    force_scale,
    passivity_defect,
    principal_of,
    stiffness_contrast,
)
from impercept.segment.factor import segment_factor

T = 1e-3
A = 0.5
FORCE_JUMP = RefineParams().FORCE_JUMP
PASSIVITY = RefineParams().PASSIVITY
KV = math.inf  # virtual positions are given directly: the stiffness seen is the one written


def _segment(
    k_diag: tuple[float, float, float], c_N: tuple[float, float, float] = (0.0, 0.0, 0.0), *, seed: int = 0
) -> tuple[BatchEstimate, NDArray[np.float64]]:
    """A 2 s segment of smooth 3-D motion (a few mm, three tones per axis so that position,
    velocity and acceleration are not collinear) with f = K p + c + 0.01 N noise."""
    rng = np.random.default_rng(seed)
    t = np.arange(2000) * T
    freq = rng.uniform(0.5, 6.0, (3, 3))
    phase = rng.uniform(0, 2 * np.pi, (3, 3))
    p = 0.004 * np.sin(2 * np.pi * freq[None] * t[:, None, None] + phase[None]).sum(axis=2)
    f = p * np.asarray(k_diag) + np.asarray(c_N) + 0.01 * rng.standard_normal(p.shape)
    du = np.full(t.size, 0.01)
    u, n = segment_factor(p, f, du, np.zeros(3), 0, t.size)
    est = batch_estimate(u, n, period_s=T, p0_m=np.zeros(3), a_param=A, s0_N=0.01)
    assert est is not None
    return est, p


def test_a_passive_spring_has_no_passivity_defect() -> None:
    est, _ = _segment((300.0, 120.0, 0.0))
    assert passivity_defect(est, A) == 0.0


def test_a_negative_stiffness_is_a_defect_of_its_size() -> None:
    est, _ = _segment((300.0, -200.0, 0.0))
    # lambda_min = -200 N/m, its band a few N/m at this noise: the defect is 200 less the band
    assert 190.0 < passivity_defect(est, A) <= 200.0 + 1e-6


def test_non_passive_fits_do_not_separate_on_stiffness() -> None:
    # the same 200 N/m step along x, between passive fits and between fits with -250 N/m along y
    passive_a, _ = _segment((300.0, 0.0, 0.0), seed=1)
    passive_b, _ = _segment((100.0, 0.0, 0.0), seed=2)
    active_a, _ = _segment((300.0, -250.0, 0.0), seed=1)
    active_b, _ = _segment((100.0, -250.0, 0.0), seed=2)
    assert stiffness_contrast(passive_a, passive_b, A, KV) > 1.0
    # each side's standard error is at least PASSIVITY x ~250 N/m: 200 / (2 x 500) < 1
    contrast = stiffness_contrast(active_a, active_b, A, KV)
    assert contrast < 1.0
    assert contrast == pytest.approx(200.0 / (2 * PASSIVITY * 250.0), rel=0.1)


def test_a_constant_push_is_told_from_free_space_by_the_force_jump() -> None:
    free, p = _segment((0.0, 0.0, 0.0), seed=3)
    pushed, _ = _segment((0.0, 0.0, 0.0), (0.0, 0.0, -10.0), seed=4)
    assert stiffness_contrast(free, pushed, A, KV) < 1.0  # no stiffness anywhere
    x = boundary_state(p, T, 1000)
    assert force_jump(free, pushed, x) == pytest.approx(10.0, abs=0.05)
    scale = 10.0  # the log's force scale: 10 N between free space and the push
    contrast = boundary_contrast(free, pushed, A, KV, (5.0, 5.0), x, scale)
    assert contrast == pytest.approx(1 / FORCE_JUMP, rel=0.01)


def test_one_spring_cut_anywhere_has_no_force_jump() -> None:
    a, p = _segment((250.0, 250.0, 250.0), seed=5)
    b, _ = _segment((250.0, 250.0, 250.0), seed=6)
    for k in (2, 700, 1999):
        assert force_jump(a, b, boundary_state(p, T, k)) < 0.02  # noise only, of a several-N range


def test_boundary_state_is_the_regressors_physical_row() -> None:
    rng = np.random.default_rng(0)
    p = rng.standard_normal((5, 3))
    x = boundary_state(p, 0.01, 4)
    np.testing.assert_allclose(x[1:4], (p[4] + 2 * p[3] + p[2]) / 4)
    np.testing.assert_allclose(x[4:7], (p[4] - p[2]) / 0.02)
    np.testing.assert_allclose(x[7:10], (p[4] - 2 * p[3] + p[2]) / 1e-4)


def test_force_scale_is_the_spread_of_the_force_not_its_bias() -> None:
    rng = np.random.default_rng(1)
    f = rng.uniform(-1.0, 1.0, (10_000, 3)) * [0.0, 0.0, 5.0]
    base = force_scale(f)
    assert base == pytest.approx(0.98 * 5.0, rel=0.02)  # |U(-5, 5)|: its 98th percentile is 4.9
    assert force_scale(f + np.array([3.0, -40.0, 12.0])) == pytest.approx(base, rel=1e-9)


def _literal_contrast(
    a: BatchEstimate, b: BatchEstimate, a_param: float, kv: float, motion: tuple[float, float],
    rp: RefineParams,
) -> float:  # fmt: skip
    """stiffness_contrast's formula written out direction by direction (its docstring)."""
    out = 0.0
    ests = (a, b)
    ks = [e.theta_I[1:4, :].T for e in ests]
    eig = [np.linalg.eigh(0.5 * (k + k.T)) for k in ks]

    def band(e: BatchEstimate, v: NDArray[np.float64]) -> float:
        return math.sqrt(max(0.0, a_param * float(v @ e.s_eff @ v) * float(v @ e.g[1:4, 1:4] @ v)))

    def k_env(k: float) -> float:  # without a virtual effector (kv inf) the stiffness seen is the env's
        if not math.isfinite(kv):
            return k
        return math.inf if k >= kv else (k * kv / (kv - k) if k > 0 else k)

    defects = [max(0.0, -float(lam[0]) - band(e, vec[:, 0])) for e, (lam, vec) in zip(ests, eig, strict=True)]
    for _, vec in eig:
        for j in range(3):
            v = vec[:, j]
            k = [float(v @ kk @ v) for kk in ks]
            bands = [band(e, v) for e in ests]
            se = [
                max(bands[i] / max(motion[i], 1.0) ** (rp.MOTION_POWER / 2), rp.PASSIVITY * defects[i])
                for i in range(2)
            ]
            significance = abs(k[0] - k[1]) / max(se[0] + se[1], 1e-300)
            e = [k_env(k[i] + bands[i] if k[i] >= kv - bands[i] else k[i]) for i in range(2)]
            if math.isinf(e[0]) and math.isinf(e[1]):
                rel = 0.0
            elif math.isinf(e[0]) or math.isinf(e[1]):
                rel = 1.0
            else:
                top = max(abs(e[0]), abs(e[1]))
                rel = abs(e[0] - e[1]) / top if top > 0 else 0.0
            out = max(out, min(significance, rel / rp.RELATIVE_CHANGE))
    return out


@pytest.mark.parametrize("kv", [700.0, math.inf])
def test_the_compiled_contrast_is_its_formula(kv: float) -> None:
    rp = RefineParams()
    pairs = [
        ((300.0, 120.0, 0.0), (100.0, 120.0, 0.0)),
        ((300.0, -250.0, 0.0), (100.0, -250.0, 0.0)),
        ((650.0, 680.0, 20.0), (690.0, 40.0, 30.0)),
        ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0)),
    ]
    for seed, (ka, kb) in enumerate(pairs):
        a, _ = _segment(ka, seed=2 * seed)
        b, _ = _segment(kb, seed=2 * seed + 1)
        for motion in ((1.0, 1.0), (4.0, 9.0)):
            got = stiffness_contrast(a, b, A, kv, *motion, rp=rp)
            assert got == pytest.approx(_literal_contrast(a, b, A, kv, motion, rp), rel=1e-12, abs=1e-12)


def test_the_force_jump_is_the_norm_of_the_two_forces_difference() -> None:
    a, p = _segment((300.0, 100.0, 50.0), (1.0, -2.0, 0.5), seed=7)
    b, _ = _segment((100.0, 100.0, 250.0), seed=8)
    x = boundary_state(p, T, 900)
    direct = float(np.linalg.norm(x @ a.theta_I - x @ b.theta_I))
    assert force_jump(a, b, x) == pytest.approx(direct, rel=1e-12)


def test_along_the_contact_normals_a_tangential_change_keeps_no_boundary() -> None:
    # both sides press 5 N along -z on a 300 N/m contact; along x one side sticks (400 N/m), the
    # other slides (0): a friction change, all in the contact's tangent plane
    stick, _ = _segment((400.0, 0.0, 300.0), (0.0, 0.0, -5.0), seed=21)
    slide, _ = _segment((0.0, 0.0, 300.0), (0.0, 0.0, -5.0), seed=22)
    softer, _ = _segment((0.0, 0.0, 100.0), (0.0, 0.0, -5.0), seed=23)
    normals = np.array([[0.0, 0.0], [0.0, 0.0], [-1.0, -1.0]])
    assert stiffness_contrast(stick, slide, A, KV) > 1.0  # the principal directions see it
    assert stiffness_contrast(stick, slide, A, KV, directions=normals) < 0.1
    # a change of the contact's own stiffness is seen along its normal
    assert stiffness_contrast(slide, softer, A, KV, directions=normals) > 1.0


def test_the_factor_holds_each_segments_mean_force() -> None:
    # the contact normal is read off the factor: mean phi = U[0, 10:13] / U[0, 0]
    rng = np.random.default_rng(4)
    p = 0.004 * rng.standard_normal((500, 3)).cumsum(axis=0) / 20
    f = rng.standard_normal((500, 3)) + np.array([0.3, -1.0, 2.0])
    u, n = segment_factor(p, f, np.full(500, 0.01), np.zeros(3), 0, 500)
    phi = f[2:] + 2 * f[1:-1] + f[:-2]
    np.testing.assert_allclose(u[0, 10:13] / u[0, 0], phi.mean(axis=0), rtol=1e-10)
    assert n == 498


def _with_k(est: BatchEstimate, k: NDArray[np.float64]) -> BatchEstimate:
    """est with its stiffness rows theta_I[1:4] set so that K = k (3, 3)."""
    theta = est.theta_I.copy()
    theta[1:4, :] = k.T
    return BatchEstimate(theta, est.band, est.s_eff, est.g, est.n_samples)


def _rotation(rng: np.random.Generator) -> NDArray[np.float64]:
    q, r = np.linalg.qr(rng.standard_normal((3, 3)))
    out: NDArray[np.float64] = q * np.sign(np.diag(r))
    return out


@pytest.mark.parametrize("kv", [700.0, math.inf])
def test_a_repeated_stiffness_is_judged_along_the_other_sides_directions(kv: float) -> None:
    # b is a rigid hold, K = 650 I: every direction is a principal one, and eigh's vectors are
    # any rotation of the identity; a is anisotropic and rotated off the axes
    rng = np.random.default_rng(5)
    rot = _rotation(rng)
    a0, _ = _segment((300.0, 120.0, 40.0), seed=31)
    b0, _ = _segment((650.0, 650.0, 650.0), seed=32)
    a = _with_k(a0, rot @ np.diag([300.0, 120.0, 40.0]) @ rot.T)
    b = _with_k(b0, 650.0 * np.eye(3))
    rp = RefineParams()
    pa, (lam_b, _) = principal_of(a), principal_of(b)
    # the contrast's formula along a's principal directions alone (b's are a's once determined)
    a_only = _literal_contrast(a, _with_k(b0, 650.0 * np.eye(3)), A, kv, (2.0, 3.0), rp)
    raw = []
    for _ in range(6):
        vb = _rotation(rng)  # another equally valid eigenbasis of b's sym(K)
        got = stiffness_contrast(a, b, A, kv, 2.0, 3.0, rp=rp, principal=(pa, (lam_b, vb)))
        assert got == pytest.approx(a_only, rel=1e-12)
        raw.append(stiffness_contrast(a, b, A, kv, 2.0, 3.0, rp=rp, directions=vb))
    assert max(raw) - min(raw) > 1e-3 * max(raw)  # along b's arbitrary vectors, it would vary
    # the same, with the sides swapped
    got = stiffness_contrast(b, a, A, kv, 3.0, 2.0, rp=rp, principal=((lam_b, _rotation(rng)), pa))
    assert got == pytest.approx(a_only, rel=1e-12)


def test_a_twice_repeated_stiffness_is_made_determined_within_its_plane() -> None:
    # b: K = diag(200, 200, 500) in a rotated frame: its third direction is determined, the
    # first two are any pair in their plane; within it they become the directions of a's
    # extreme stiffness there (the eigenvectors of a's sym(K) restricted to the plane)
    rng = np.random.default_rng(9)
    rot = _rotation(rng)
    a0, _ = _segment((300.0, 120.0, 40.0), seed=33)
    rot_a = _rotation(rng)
    a = _with_k(a0, rot_a @ np.diag([300.0, 120.0, 40.0]) @ rot_a.T)
    b = _with_k(a0, rot @ np.diag([200.0, 200.0, 500.0]) @ rot.T)
    pa = principal_of(a)
    lam_b, _ = principal_of(b)
    plane = rot[:, :2]
    ka = a.theta_I[1:4, :].T
    w, e = np.linalg.eigh(plane.T @ (0.5 * (ka + ka.T)) @ plane)
    for _ in range(4):
        angle = rng.uniform(0.0, 2.0 * np.pi)
        c, s = np.cos(angle), np.sin(angle)
        turn = np.array([[c, -s], [s, c]])
        vb = np.concatenate((plane @ turn, rot[:, 2:]), axis=1)  # any basis of the plane, then the third
        (lam_a2, vec_a2), (lam_b2, vec_b2) = determined_directions(a, b, (pa, (lam_b, vb)))
        assert lam_a2 is pa[0] and vec_a2 is pa[1]  # a's stiffnesses are distinct: unchanged
        np.testing.assert_array_equal(lam_b2, lam_b)
        for j in range(2):  # up to sign, the restricted eigenvectors, ascending
            v = vec_b2[:, j]
            assert abs(abs(float(v @ (plane @ e[:, j]))) - 1.0) < 1e-12
            assert float(v @ ka @ v) == pytest.approx(w[j], rel=1e-12)
        np.testing.assert_array_equal(vec_b2[:, 2], vb[:, 2])
