"""k_env along the contact normal (segment/directions.py ``contact_normal``, ``k_env_from_apparent``,
segment/table.py ``env_stiffness``) against derivations made here (docs/k-env-normal.md), and the
truth family C's weighing machine gives for it (a quasi-static push in its simulator)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from impercept.segment.batch import batch_estimate
from impercept.segment.contrast import _k_env
from impercept.segment.directions import along, contact_normal, k_env_band, k_env_from_apparent
from impercept.segment.factor import segment_factor
from impercept.segment.table import env_stiffness
from impercept.simulate.family_c import stepping as stp
from impercept.simulate.family_c.experiments import PhysicsC, ScenarioC, _params

KV = 700.0


def _theta(k: np.ndarray) -> np.ndarray:
    """Theta_I (10, 3) holding K (3, 3): K[a, b] = Theta_I[1 + b, a]."""
    th = np.zeros((10, 3))
    th[1:4, :] = k.T
    return th


def _through_effector(k_env: np.ndarray, kv: float = KV) -> np.ndarray:
    """K_app = K_env (I + K_env / Kv)^-1: p = p_r + f / Kv with f = K_env (p_r - p_r0)."""
    return k_env @ np.linalg.inv(np.eye(3) + k_env / kv)


def test_one_k_env_formula_inverts_springs_in_series_and_its_compiled_twin_agrees() -> None:
    for k_true in (10.0, 312.0, 5000.0):
        apparent = k_true * KV / (k_true + KV)
        assert k_env_from_apparent(apparent, KV) == pytest.approx(k_true, rel=1e-12)
        h = 1e-4  # the band is the derivative's: a central difference
        slope = (k_env_from_apparent(apparent + h, KV) - k_env_from_apparent(apparent - h, KV)) / (2 * h)
        assert k_env_band(apparent, 1.0, KV) == pytest.approx(slope, rel=1e-6)
    assert k_env_from_apparent(KV, KV) == math.inf and k_env_band(KV, 1.0, KV) == math.inf
    assert k_env_from_apparent(123.0, math.inf) == 123.0 and k_env_band(123.0, 4.0, math.inf) == 4.0
    for k in (-50.0, 0.0, 1.0, 216.0, 699.9, 700.0, 900.0):  # contrast.py's numba-compiled twin
        for kv in (KV, math.inf):
            assert _k_env(k, kv) == k_env_from_apparent(k, kv)


@pytest.mark.parametrize("mode", ["stick", "slip"])
def test_the_normal_is_the_left_eigenvector_and_the_mean_force_overstates_a_stuck_spring(mode: str) -> None:
    # a 354 N/m spring along n = -z-ish (tilted 10 deg about x), friction along t with mu = 0.3
    k, mu = 354.0, 0.3
    a = math.radians(10)
    n = np.array([0.0, math.sin(a), -math.cos(a)])
    t = np.array([1.0, 0.0, 0.0])
    if mode == "stick":  # the tangents held (rigid, 1e9 N/m), the spring along n
        k_env = k * np.outer(n, n) + 1e9 * (np.eye(3) - np.outer(n, n))
    else:  # sliding along t: f_t = mu f_n, so the force grows along n + mu t with the push along n
        k_env = k * np.outer(n + mu * t, n)
    k_app = _through_effector(k_env)
    assert n @ k_app == pytest.approx(k * KV / (k + KV) * n, abs=1e-6)  # n^T K_app = k_app n^T
    mean_force = 2.0 * (n + mu * t)  # the push along n and friction at its limit: tilted atan(mu)
    got = contact_normal(_theta(k_app), mean_force)
    assert got is not None and float(got @ n) == pytest.approx(1.0, abs=1e-9)  # n, signed like the push
    assert k_env_from_apparent(float(got @ k_app @ got), KV) == pytest.approx(k, rel=1e-9)
    f = mean_force / np.linalg.norm(mean_force)
    tilted = k_env_from_apparent(float(f @ k_app @ f), KV)
    if mode == "stick":  # along the tilt: k_app cos^2 + Kv sin^2 (the stuck tangent reads as rigid)
        sin2 = mu**2 / (1 + mu**2)
        along_tilt = k * KV / (k + KV) * (1 - sin2) + KV * sin2
        assert tilted == pytest.approx(along_tilt * KV / (KV - along_tilt), rel=1e-5)
        assert tilted > 1.25 * k  # 449 N/m: 27 % over the spring
    else:  # sliding: f^T K f = k for f along n + mu t, so the mean force alone was right here
        assert tilted == pytest.approx(k, rel=1e-9)
    assert contact_normal(_theta(k_app), np.zeros(3)) is None
    axes = _theta(np.diag([100.0, 200.0, 300.0]))  # left eigenvectors x, y, z: 54.7 deg off (1, 1, 1)
    assert contact_normal(axes, np.ones(3)) is None
    assert contact_normal(axes, np.array([1.0, 0.0, 0.9])) is not None  # 42 deg off x


def test_env_stiffness_of_a_spring_under_stuck_friction_gives_the_spring_along_its_normal() -> None:
    # through the virtual effector: K_app = diag(Kv, Kv, k_app) (x, y stuck, z a 300 N/m spring),
    # the mean force tilted by friction (0.3 of the push along x): 17 deg off the normal
    k_true = 300.0
    k_app = np.diag([KV, KV, k_true * KV / (k_true + KV)])
    rng = np.random.default_rng(7)
    t = np.arange(4000) * 1e-3
    p = 0.003 * np.sin(2 * np.pi * rng.uniform(0.5, 5, (3, 3))[None] * t[:, None, None]).sum(axis=2)
    f = p @ k_app.T + np.array([0.6, 0.0, -2.0]) + 0.005 * rng.standard_normal((4000, 3))
    u, cnt = segment_factor(p, f, np.full(4000, 0.01), np.zeros(3), 0, 4000)
    est = batch_estimate(u, cnt, period_s=1e-3, p0_m=np.zeros(3), a_param=0.5, s0_N=0.01)
    assert est is not None
    env = env_stiffness(est, f.mean(axis=0), kv=KV, a_param=0.5)
    assert env.normal is not None and float(env.normal[2]) < -0.9999  # -z, not the mean force
    assert env.normal_dir is not None and env.normal_dir.label == "soft"
    assert env.normal_dir.k_env_N_per_m == pytest.approx(k_true, rel=0.01)
    assert env.k_env_normal_band is not None and env.k_env_normal_band < 0.05 * k_true
    tilt = f.mean(axis=0) / np.linalg.norm(f.mean(axis=0))  # what the mean force alone gives
    old = along(est.theta_I, est.s_eff, est.g, tilt, kv=KV, a_param=0.5)
    assert old.k_env_N_per_m is None or old.k_env_N_per_m > 1.3 * k_true


def _ramp(pull_x: str) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """Family C's weighing machine (k 400 N/m, hand 1500 N/m): the hand presses the plate from
    0.5 to 8 mm over 5 s while sliding along x at 20 mm/s (``slide``) or pulling 0.6 N along x
    (``stick``, under mu_s of the push). Returns x (M, 3), f (M, 3), state, dt."""
    k, kh, dt = 400.0, 1500.0, 2e-4
    prm = _params(ScenarioC("weighing-machine", seed=1, env_N_per_m=k, hand_N_per_m=kh))
    t = np.arange(0.0, 6.0, dt)
    d = np.interp(t, [0.0, 1.0, 6.0], [-0.002, 0.0005, 0.008])  # the indentation the hand aims at
    z = -d - k * np.maximum(d, 0.0) / kh  # the hand's z for a tip resting at d on the spring
    x = 0.02 * np.maximum(t - 1.0, 0.0) if pull_x == "slide" else np.where(t > 1.0, 0.6 / kh, 0.0)
    ref = np.column_stack([x, np.zeros_like(t), z])
    xs, _, fs, st = stp.integrate_c(ref, np.gradient(ref, dt, axis=0), np.array([0.0, 0.0, 0.002]), prm, dt)
    return xs, fs, st, dt


@pytest.mark.parametrize("pull_x", ["slide", "stick"])
def test_c_weighing_machine_normal_force_grows_at_k_whatever_friction_does(pull_x: str) -> None:
    # the truth of its spring phase: f_z = k z + b_p v_z (plate at constant speed: no inertia),
    # so df_z / dz = k with friction sliding (f_x = mu(v) f_z) or stuck (x still)
    xs, fs, st, dt = _ramp(pull_x)
    ts = np.arange(xs.shape[0]) * dt
    on = (ts > 2.0) & (ts < 5.8)
    assert np.all(np.abs(xs[on, 2] - st[on, stp.PLATE_Z]) < 1e-12)  # the tip rides the plate
    slope = np.polyfit(xs[on, 2], fs[on, 2], 1)[0]
    assert slope == pytest.approx(400.0, rel=1e-3)
    ratio = np.abs(fs[on, 0]) / np.abs(fs[on, 2])
    ph = PhysicsC()
    if pull_x == "slide":  # the mean force leans atan(mu) off the normal: friction, not the spring
        mu = ph.mu_c + (ph.mu_s - ph.mu_c) * np.exp(-st[on, stp.SLIP_SPEED] / ph.stribeck_m_per_s)
        assert np.allclose(ratio, mu, rtol=1e-6) and np.all(ratio > 0.29)
        assert np.polyfit(xs[on, 2], fs[on, 0], 1)[0] == pytest.approx(-0.3 * 400.0, rel=0.02)  # K_xz = mu k
    else:  # stuck: x does not move while f_x holds the hand's pull (a rigid tangent)
        assert np.all(st[on, stp.STICK] == 1.0) and np.ptp(xs[on, 0]) == 0.0
        assert np.all(ratio < ph.mu_s) and np.ptp(fs[on, 0]) < 1e-3
