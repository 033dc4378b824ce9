"""The uncertainty bands: wider where the data say less, and covering the truth as A implies."""

from __future__ import annotations

import math

import mpmath as mp
import numpy as np
from signals import multisine

from impercept import Params, estimate
from impercept.simulate.weighing_machine import simulate_weighing_machine

N_PARAM = 10


def test_unexcited_direction_has_a_much_wider_band() -> None:
    rng = np.random.default_rng(0)
    t, p, _, _ = multisine(5000)
    p[:, 1] = 0.1 + (p[:, 1] - 0.1) * 0.01  # y barely moves: 1% of x's motion
    k = np.diag([300.0, 300.0, 300.0])
    f = (p - p[0]) @ k.T + 0.02 * rng.standard_normal(p.shape)
    res = estimate(t, p, f, Params(Kv=math.inf, U=1e9))
    ks = np.arange(2500, 5000)
    _, band_xx = res.element("K_xx")
    _, band_yy = res.element("K_yy")
    assert np.min(band_yy[ks] / band_xx[ks]) > 10.0


def _white_phi_log(seed: int, n: int, theta_c: np.ndarray, mats: tuple[np.ndarray, ...], sigma: float):  # type: ignore[no-untyped-def]
    """Positions, and forces whose phi = f_k + 2 f_k-1 + f_k-2 is the model plus white noise.

    phi is written out from eq. (5)-(9) by hand; f follows by f_k = phi_k - 2 f_k-1 - f_k-2
    (it grows, but the estimator only ever sees phi). The regression noise is then exactly the
    white noise the ellipsoid of eq. (20) is derived for, and the positions are stationary
    (independent from sample to sample), so that sum w^2 psi psi^T = R / n_eff holds and the
    band is the confidence interval it stands for. (With smooth motion slower than the
    forgetting window the band is conservative: the estimate varies less than R^-1 / n_eff.)
    """
    rng = np.random.default_rng(seed)
    period = 1e-3
    t = np.arange(n) * period
    p = rng.uniform(-0.1, 0.1, 3) + 0.01 * rng.standard_normal((n, 3))
    k_m, b_m, m_m = mats
    phi = np.zeros((n, 3))
    s = p[2:] + 2 * p[1:-1] + p[:-2]
    d1 = (2 / period) * (p[2:] - p[:-2])
    d2 = (4 / period**2) * ((p[2:] - p[1:-1]) - (p[1:-1] - p[:-2]))
    phi[2:] = 4 * theta_c + s @ k_m.T + d1 @ b_m.T + d2 @ m_m.T + sigma * rng.standard_normal((n - 2, 3))
    f = np.zeros((n, 3))
    for k in range(2, n):
        f[k] = phi[k] - 2 * f[k - 1] - f[k - 2]
    return t, p, f


def _implied_coverage(a_param: float, n_eff: float) -> float:
    """P(|t_nu| <= sqrt(A nu)), nu = n_eff - 10: a band of eq. (21) under white regression noise.

    With weights of total 1 and n_eff = 1/sum(w^2) effective samples, S estimates the noise
    covariance times (n_eff - 10)/n_eff and R^-1/n_eff is the estimate's covariance, so the
    half-width sqrt(A S_aa G_ii) is sqrt(A nu) standard errors of a Student t with nu dof.
    """
    nu = n_eff - N_PARAM
    x2 = a_param * nu
    return float(1 - mp.betainc(nu / 2, 0.5, 0, nu / (nu + x2), regularized=True).real)


def test_bands_cover_the_truth_at_the_rate_a_implies() -> None:
    period, n_eff = 1e-3, 60.0
    r = (n_eff - 1) / (n_eff + 1)  # steady state: n_eff = (1 + r) / (1 - r)
    th = period / -math.log2(r)
    theta_c = np.array([0.5, -1.0, 2.0])
    k_m = np.array([[300.0, 20.0, 0.0], [20.0, 500.0, -10.0], [0.0, -10.0, 200.0]])
    b_m = np.diag([8.0, 5.0, 3.0])
    m_m = np.diag([0.4, 0.6, 0.5])
    truth = np.zeros((10, 3))
    truth[0] = theta_c
    for g, mat in enumerate((k_m, b_m, m_m)):
        truth[1 + 3 * g : 4 + 3 * g] = mat.T  # Theta_I[1 + 3g + b, a] = X[a, b]
    for target in (0.9, 0.5):
        # the A whose band is the `target` quantile: sqrt(A nu) = t quantile
        lo, hi = 1e-6, 10.0
        for _ in range(60):
            mid = math.sqrt(lo * hi)
            lo, hi = (mid, hi) if _implied_coverage(mid, n_eff) < target else (lo, mid)
        a_param = math.sqrt(lo * hi)
        params = Params(Kv=math.inf, S0=0.0, TH=th, XH=1e-7, A=a_param, U=1e9)
        inside = []
        for seed in range(40):
            t, p, f = _white_phi_log(seed, 4000, theta_c, (k_m, b_m, m_m), sigma=0.5)
            res = estimate(t, p, f, params)
            ks = np.arange(1000, 4000, 150)  # past the start-up, ~2.5 n_eff apart
            assert res.valid[ks].all()
            inside.append(np.abs(res.theta_I[ks] - truth) <= res.band[ks])
        rate = float(np.mean(inside))
        assert abs(rate - target) < 0.03, (
            f"A={a_param:.4f}: truth inside the band {rate:.3f} of the time, A implies {target}"
        )


def test_default_a_covers_the_truth_on_the_simulated_spring() -> None:
    """With the defaults (A = 0.5, TH = 0.5 s at 1 kHz: n_eff ~ 1440) the band is ~27 standard
    errors, so A implies the truth is always inside it; on the simulated weighing machine, with
    sensor noise, quantised encoders and a hand, the apparent spring is inside K_zz's band."""
    k_app = 312.0 * 700.0 / 1012.0
    assert _implied_coverage(Params().A, 1440.0) > 1 - 1e-12
    for seed in range(4):
        sim = simulate_weighing_machine(seed)
        res = estimate(sim.time_s, sim.p_r_m, sim.f_N)
        k_zz, band = res.element("K_zz")
        # the spring phase well inside: 0.3 s after contact until 0.1 s before bottoming out
        t_b = next(c.t_s for c in sim.changes if c.event == "contact")
        t_c = next(c.t_s for c in sim.changes if c.event == "bottom-out")
        sel = (sim.time_s > t_b + 0.3) & (sim.time_s < t_c - 0.1) & res.valid
        assert sel.sum() > 500
        assert np.mean(np.abs(k_zz[sel] - k_app) <= band[sel]) > 0.99
