"""The estimator against a 50-digit evaluation of ALGORITHM.md on an ill-conditioned 1 kHz log."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import group_relative_error
from mp_reference import mp_estimates

from impercept import Params, estimate
from impercept.estimate.model import tm_matrix
from impercept.simulate.weighing_machine import simulate_weighing_machine


@pytest.fixture(scope="module")
def contact_log() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The spring phase of a simulated weighing machine at 1 kHz (quantised, noisy, real-looking)."""
    sim = simulate_weighing_machine(seed=4)
    k0 = int(np.flatnonzero(sim.phase == "B")[0]) + 50
    sl = slice(k0, k0 + 1400)
    return sim.time_s[sl] - sim.time_s[k0], sim.p_r_m[sl], sim.f_N[sl]


@pytest.fixture(scope="module")
def mp_and_fast(contact_log):  # type: ignore[no-untyped-def]
    t, p, f = contact_log
    params = Params()
    res = estimate(t, p, f, params)
    assert len(res.detections) == 0  # the 50-digit evaluation covers a log without resets
    at = [300, 700, 1100, 1399]
    mp = mp_estimates(t, p, f, Kv=params.Kv, Bv=params.Bv, TH=params.TH, XH=params.XH, A=params.A,
                      S0=params.S0, at=at)  # fmt: skip
    return res, mp, at


def test_log_is_as_ill_conditioned_as_the_paper_says(mp_and_fast) -> None:  # type: ignore[no-untyped-def]
    _, mp, at = mp_and_fast
    assert min(float(mp[k]["cond_R"]) for k in at) > 1e10


def test_every_element_matches_50_digits(mp_and_fast) -> None:  # type: ignore[no-untyped-def]
    res, mp, at = mp_and_fast
    for k in at:
        assert res.valid[k]
        err = group_relative_error(res.theta_I[k], mp[k]["theta_I"], mp[k]["band"])
        assert err.max() < 1e-9, f"k={k}: worst element off by {err.max():.2e}"
        band_err = np.abs(res.band[k] - mp[k]["band"]) / mp[k]["band"]
        assert band_err.max() < 1e-9


def test_literal_float64_inverse_misses_by_orders_of_magnitude(mp_and_fast) -> None:  # type: ignore[no-untyped-def]
    """What the reparametrisation buys: inv(R) @ Q in the paper's basis, on the same R and Q."""
    res, mp, at = mp_and_fast
    worst_literal = 0.0
    worst_ours = 0.0
    for k in at:
        literal = np.linalg.solve(tm_matrix(res.period_s), np.linalg.inv(mp[k]["R"]) @ mp[k]["Q"])
        worst_literal = max(
            worst_literal, float(group_relative_error(literal, mp[k]["theta_I"], mp[k]["band"])[7:].max())
        )
        worst_ours = max(
            worst_ours, float(group_relative_error(res.theta_I[k], mp[k]["theta_I"], mp[k]["band"])[7:].max())
        )
    assert worst_literal > 1e-7
    assert worst_ours * 100 < worst_literal


def test_e_matches_50_digits(contact_log) -> None:  # type: ignore[no-untyped-def]
    t, p, f = contact_log
    params = Params()
    res = estimate(t, p, f, params)
    ks = [k for k in (900, 1200, 1399) if np.isfinite(res.e[k])]
    assert ks
    kap = [int(res.kappa[k]) for k in ks]
    mp = mp_estimates(t, p, f, Kv=params.Kv, Bv=params.Bv, TH=params.TH, XH=params.XH, A=params.A,
                      S0=params.S0, at=sorted(set(kap + ks)))  # fmt: skip
    for k, j in zip(ks, kap, strict=True):
        e_mp = mp[j]["e_of"](k)
        assert abs(res.e[k] - e_mp) <= 1e-9 * abs(e_mp)
