"""Moving the origin, rotating the frame and scaling the force change the estimates as physics says."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import group_relative_error

from impercept import Params, estimate
from impercept.simulate.weighing_machine import simulate_weighing_machine


@pytest.fixture(scope="module")
def log() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    sim = simulate_weighing_machine(seed=2)
    return sim.time_s, sim.p_r_m, sim.f_N


def _rotation(rng: np.random.Generator) -> np.ndarray:
    q, r = np.linalg.qr(rng.standard_normal((3, 3)))
    q = q * np.sign(np.diag(r))
    return q if np.linalg.det(q) > 0 else -q


def _well_determined(res) -> np.ndarray:  # type: ignore[no-untyped-def]
    return res.valid & (res.cond < 1e8)


def _matrix_error(got: np.ndarray, want: np.ndarray, unit: float) -> float:
    """Largest |got - want| of each 3x3 matrix over the larger of its largest element and unit."""
    scale = np.maximum(np.abs(want).max(axis=(1, 2)), unit)[:, None, None]
    return float((np.abs(got - want) / scale).max())


UNITS = {"K": 1.0, "B": 1e-2, "M": 1e-4}  # N/m, N s/m, kg: smallest magnitudes of interest


def test_moving_the_origin_moves_only_c(log) -> None:  # type: ignore[no-untyped-def]
    t, p, f = log
    d = np.array([0.4, -1.3, 0.75])
    base = estimate(t, p, f)
    moved = estimate(t, p + d, f)
    np.testing.assert_array_equal(moved.detections.k_c, base.detections.k_c)
    ok = _well_determined(base) & _well_determined(moved)
    for name in "KBM":
        got, want = getattr(moved, name)[ok], getattr(base, name)[ok]
        assert _matrix_error(got, want, UNITS[name]) < 1e-9, name
    # f = c + K p = (c - K d) + K (p + d)
    c_expected = base.c[ok] - np.einsum("nab,b->na", base.K[ok], d)
    np.testing.assert_allclose(moved.c[ok], c_expected, rtol=1e-6, atol=1e-6 * np.abs(c_expected).max())


def test_rotating_the_frame_rotates_the_estimates(log) -> None:  # type: ignore[no-untyped-def]
    t, p, f = log
    rot = _rotation(np.random.default_rng(3))
    base = estimate(t, p, f)
    turned = estimate(t, p @ rot.T, f @ rot.T)
    np.testing.assert_array_equal(turned.detections.k_c, base.detections.k_c)
    ok = _well_determined(base) & _well_determined(turned)
    assert ok.mean() > 0.8
    for name in "KBM":
        got, want = getattr(turned, name)[ok], getattr(base, name)[ok]
        want_rot = np.einsum("ij,njk,lk->nil", rot, want, rot)  # R X R^T
        assert _matrix_error(got, want_rot, UNITS[name]) < 1e-9, name
    np.testing.assert_allclose(turned.c[ok], base.c[ok] @ rot.T, rtol=0, atol=1e-9 * np.abs(base.c[ok]).max())
    e_ok = np.isfinite(base.e) & np.isfinite(turned.e)
    np.testing.assert_allclose(turned.e[e_ok], base.e[e_ok], rtol=1e-6, atol=1e-9)


def test_scaling_the_force_scales_stiffness_and_its_band(log) -> None:  # type: ignore[no-untyped-def]
    """f -> a f with the virtual effector and the floor scaled alike (so p is unchanged)."""
    t, p, f = log
    a = 3.7
    params = Params()
    base = estimate(t, p, f, params)
    scaled = estimate(t, p, a * f, params.replace(Kv=a * params.Kv, Bv=a * params.Bv, S0=a * params.S0))
    np.testing.assert_array_equal(scaled.detections.k_c, base.detections.k_c)
    both = base.valid & scaled.valid
    err = group_relative_error(scaled.theta_I[both], a * base.theta_I[both], a * base.band[both])
    assert err.max() < 1e-9
    np.testing.assert_allclose(scaled.band[both], a * base.band[both], rtol=1e-9)
    e_ok = np.isfinite(base.e)
    np.testing.assert_allclose(scaled.e[e_ok], base.e[e_ok], rtol=1e-9, atol=1e-12)
