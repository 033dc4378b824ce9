"""Cases whose answer is known by hand."""

from __future__ import annotations

import math

import numpy as np
import pytest
from signals import multisine

from impercept import Params, estimate

# No virtual effector, no floor, and U beyond reach: noise-free data are fitted exactly, so S ~ 0
# and e would explode into detections that these cases are not about.
NO_VIRTUAL = Params(Kv=math.inf, S0=0.0, U=1e9)
K_TRUE = np.array([[300.0, 20.0, 0.0], [20.0, 500.0, -10.0], [0.0, -10.0, 200.0]])
B_TRUE = np.array([[8.0, 1.0, 0.0], [1.0, 5.0, 0.0], [0.0, 0.0, 3.0]])
M_TRUE = np.diag([0.4, 0.6, 0.5])


def _late(res, k0: int = 2000) -> np.ndarray:  # type: ignore[no-untyped-def]
    assert res.valid[k0:].all()
    return np.arange(k0, res.n_samples)


def test_pure_spring_is_recovered_exactly() -> None:
    """A spring fits the bilinear model exactly: phi = K (p_k + 2 p_k-1 + p_k-2) + 4 c."""
    t, p, _, _ = multisine(4000)
    p_eq = np.array([0.3, 0.1, 0.2])
    f = (p - p_eq) @ K_TRUE.T
    res = estimate(t, p, f, NO_VIRTUAL)
    ks = _late(res)
    np.testing.assert_allclose(res.K[ks], np.broadcast_to(K_TRUE, res.K[ks].shape), rtol=0, atol=1e-9 * 500)
    np.testing.assert_allclose(res.c[ks], np.broadcast_to(-K_TRUE @ p_eq, (len(ks), 3)), rtol=0, atol=1e-8)
    assert np.abs(res.B[ks]).max() < 1e-9 and np.abs(res.M[ks]).max() < 1e-11


@pytest.mark.parametrize("term", ["spring", "damper", "mass"])
def test_continuous_time_impedance_is_recovered(term: str) -> None:
    """f = K p, B dp/dt or M d2p/dt2 sampled at 1 kHz: only the bilinear (Tustin) error remains,
    (w T)^2 / 12 < 5e-5 at the highest excitation frequency of 3.7 Hz."""
    t, p, v, a = multisine(4000)
    mats = {"spring": (K_TRUE, p - p[0]), "damper": (B_TRUE, v), "mass": (M_TRUE, a)}
    mat, sig = mats[term]
    f = sig @ mat.T
    res = estimate(t, p, f, NO_VIRTUAL)
    ks = _late(res)
    got = {"spring": res.K, "damper": res.B, "mass": res.M}
    for name, est in got.items():
        if name == term:
            err = np.abs(est[ks] - mat).max() / np.abs(mat).max()
            assert err < 1e-3, f"{name}: {err:.1e}"
    # The other terms stay near zero: at most 1e-3 of what the true term contributes to f.
    f_scale = np.abs(f).max()
    p_scale, v_scale, a_scale = np.ptp(p, axis=0).max(), np.abs(v).max(), np.abs(a).max()
    for name, est, scale in (
        ("spring", res.K, p_scale),
        ("damper", res.B, v_scale),
        ("mass", res.M, a_scale),
    ):
        if name != term:
            assert np.abs(est[ks]).max() * scale < 1e-3 * f_scale, name


def test_rigid_contact_is_seen_as_the_virtual_effector() -> None:
    """The tip held still while the force varies: the model is the virtual effector itself."""
    t, _, v, _ = multisine(3000)
    p_r = np.broadcast_to(np.array([0.3, 0.1, 0.2]), (3000, 3)).copy()
    f = 2.0 * v / np.abs(v).max() - np.array([0.0, 0.0, 6.0])
    params = Params(Kv=700.0, Bv=5.0, S0=0.1)
    res = estimate(t, p_r, f, params)
    ks = _late(res)
    np.testing.assert_allclose(
        res.K[ks], np.broadcast_to(700.0 * np.eye(3), res.K[ks].shape), rtol=0, atol=1e-6
    )
    np.testing.assert_allclose(
        res.B[ks], np.broadcast_to(5.0 * np.eye(3), res.B[ks].shape), rtol=0, atol=1e-8
    )
    assert np.abs(res.M[ks]).max() < 1e-10


def test_spring_is_seen_in_series_with_the_virtual_effector() -> None:
    """312 N/m behind Kv = 700 N/m appears as 312 Kv / (312 + Kv) = 215.81 N/m."""
    t, p, _, _ = multisine(4000)
    f = np.zeros_like(p)
    f[:, 2] = 312.0 * (p[:, 2] - 0.21)  # pushing below 0.21 m: f_z < 0 (ALGORITHM.md's sign)
    res = estimate(t, p, f, Params(Kv=700.0, Bv=0.0, S0=0.0, U=1e9))
    ks = _late(res)
    k_app = 312.0 * 700.0 / (312.0 + 700.0)
    np.testing.assert_allclose(res.K[ks, 2, 2], k_app, rtol=1e-9)
    assert np.abs(res.K[ks][:, :2, :]).max() < 1e-6  # free x and y: zero stiffness
    # With the default Bv the series connection adds a little viscosity; K stays within 1%.
    res = estimate(t, p, f, Params(Kv=700.0, U=1e9))
    assert np.abs(res.K[ks, 2, 2] / k_app - 1).max() < 0.01


def test_free_direction_is_estimated_near_zero() -> None:
    """Free space with sensor noise: stiffness near 0, and within its band."""
    rng = np.random.default_rng(5)
    t, p, _, _ = multisine(6000)
    f = 0.02 * rng.standard_normal(p.shape) + np.array([0.1, -0.05, 0.2])
    res = estimate(t, p, f, Params())
    ks = _late(res)
    for a in range(3):
        k_aa = res.K[ks, a, a]
        band = res.band[ks, 1 + a, a]
        assert np.abs(k_aa).max() < 5.0
        assert np.mean(np.abs(k_aa) <= band) > 0.99
