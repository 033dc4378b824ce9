"""The compiled square-root kernel against the literal direct least-squares reference."""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import group_relative_error

from impercept import Params, estimate
from impercept.estimate.estimator import ImpedanceEstimator
from impercept.estimate.reference import estimate_reference
from impercept.simulate.weighing_machine import simulate_weighing_machine

PREFIX = 4700
"""Samples the literal reference runs on: the weighing machine's first three changes (1.1 s,
2.9 s, 4.5 s: free to frame, frame to spring, spring to free) and every case's detection of
them, and the held rigid contact; the log goes on to repeat the first change."""


@pytest.fixture(scope="module")
def weighing() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    sim = simulate_weighing_machine(seed=0)
    return sim.time_s, sim.p_r_m, sim.f_N


@pytest.fixture(scope="module")
def references(weighing):  # type: ignore[no-untyped-def]
    """The literal reference of each case on the prefix, computed once (it is slow), on demand."""
    t, p, f = (x[:PREFIX] for x in weighing)
    done: dict[str, object] = {}

    def get(name: str):  # type: ignore[no-untyped-def]
        if name not in done:
            done[name] = estimate_reference(t, p, f, CASES[name])
        return done[name]

    return get


CASES = {
    "defaults": Params(),
    "paper (S0=0)": Params(S0=0.0),
    "reseed": Params(reseed=True),
    "no virtual effector": Params(Kv=float("inf"), S0=0.05),
    "fast forgetting": Params(TH=0.05, U=1.0, A=0.25),
}


@pytest.mark.parametrize("name", list(CASES))
def test_fast_and_reference_agree(weighing, references, name: str) -> None:  # type: ignore[no-untyped-def]
    t, p, f = (x[:PREFIX] for x in weighing)
    params = CASES[name]
    fast = estimate(t, p, f, params)
    ref = references(name)
    assert len(ref.detections) >= (1 if math.isinf(params.Kv) else 2)  # the agreement is about resets too
    np.testing.assert_array_equal(fast.detections.k_c, ref.detections.k_c)
    np.testing.assert_array_equal(fast.detections.kappa, ref.detections.kappa)
    np.testing.assert_array_equal(fast.kappa, ref.kappa)
    assert np.count_nonzero(fast.valid != ref.valid) <= 0.001 * len(t)
    both = fast.valid & ref.valid
    # without the virtual effector, a held contact (and a hand holding still) has no estimate
    assert both.sum() > (0.35 if math.isinf(params.Kv) else 0.8) * len(t)
    fitted = ~_exact_fit(ref)[both][:, None, :]  # (n, 1, 3): force components not fitted exactly
    assert fitted.mean() > 0.75
    err = group_relative_error(fast.theta_I[both], ref.theta_I[both], ref.band[both])
    assert np.max(err, where=fitted, initial=0.0) < 1e-9, f"worst Theta_I element {err[fitted].max():.2e}"
    band_err = np.abs(fast.band[both] - ref.band[both]) / ref.band[both]
    assert np.max(band_err, where=fitted, initial=0.0) < 1e-9
    e_both = np.isfinite(fast.e) & np.isfinite(ref.e)
    assert np.count_nonzero(np.isfinite(fast.e) != np.isfinite(ref.e)) <= 0.001 * len(t)
    # e is compared with its threshold 1: relative above it, to 1e-9 of the threshold below it
    # (an exact fit gives e ~ 1e-27, pure rounding, that no two implementations share).
    # Beyond 1e6 (S at kappa nearly singular, with S0 = 0) e is far past the threshold in both,
    # and only that is compared: its digits are the conditioning of S, not the estimator's.
    huge = e_both & (ref.e > 1e6)
    assert np.all(fast.e[huge] > 1e5)
    e_both &= ~huge
    e_err = np.abs(fast.e[e_both] - ref.e[e_both]) / np.maximum(ref.e[e_both], 1.0)
    assert e_err.max() < 1e-9
    np.testing.assert_allclose(fast.p_m, ref.p_m, rtol=0, atol=1e-15)


def _exact_fit(res) -> np.ndarray:  # type: ignore[no-untyped-def]
    """(N, 3): force components the model fits exactly at each instant: a rigid direction seen
    only through the virtual effector with S0 = 0, where S_aa is rounding noise and so are the
    bands of that column of Theta_I (all below 1e-3 N/m)."""
    widest = np.max(np.nan_to_num(res.band[:, 1:4, :], nan=np.inf), axis=1)
    return res.valid[:, None] & (widest < 1e-3)


def test_exact_fit_is_kv_in_both(weighing, references) -> None:  # type: ignore[no-untyped-def]
    """With S0 = 0 a held rigid contact is fitted exactly: K = Kv I and B = Bv I in both."""
    t, p, f = (x[:PREFIX] for x in weighing)
    params = CASES["paper (S0=0)"]
    for res in (estimate(t, p, f, params), references("paper (S0=0)")):
        # Not within 50 samples of a (re)start: there 10 samples fit 10 parameters exactly too.
        k = np.arange(len(t))
        restart = np.concatenate(([0], res.detections.k_c))[np.searchsorted(res.detections.k_c, k, "right")]
        exact = _exact_fit(res) & (k - restart > 50)[:, None]
        assert exact[:, 2].sum() > 200  # z on the frame
        for a in range(3):
            rows = exact[:, a]
            want_k = np.broadcast_to(params.Kv * np.eye(3)[a], (rows.sum(), 3))
            want_b = np.broadcast_to(params.Bv * np.eye(3)[a], (rows.sum(), 3))
            np.testing.assert_allclose(res.K[rows, a, :], want_k, rtol=0, atol=1e-9 * params.Kv)
            np.testing.assert_allclose(res.B[rows, a, :], want_b, rtol=0, atol=1e-9 * params.Kv)


def test_detections_happen_in_these_cases(weighing) -> None:  # type: ignore[no-untyped-def]
    """The agreement above is about something: resets occur, with and without reseeding."""
    t, p, f = weighing
    assert len(estimate(t, p, f, Params()).detections) >= 3
    assert len(estimate(t, p, f, Params(reseed=True)).detections) >= 3


@pytest.mark.parametrize("chunk", [1, 7, 500, 4096])
def test_chunked_updates_equal_one_call(weighing, chunk: int) -> None:  # type: ignore[no-untyped-def]
    t, p, f = weighing
    whole = estimate(t, p, f)
    est = ImpedanceEstimator(Params(), whole.period_s, ring_capacity=16)
    parts = [est.update(p[i : i + chunk], f[i : i + chunk]) for i in range(0, len(t), chunk)]
    theta = np.concatenate([q.theta_I for q in parts])
    e = np.concatenate([q.e for q in parts])
    np.testing.assert_array_equal(theta, whole.theta_I)
    np.testing.assert_array_equal(e, whole.e)
    np.testing.assert_array_equal(est.detections(t).k_c, whole.detections.k_c)
    assert est.ring_capacity >= 16
