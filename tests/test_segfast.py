"""The compiled helpers that keep segment_log fast against literal numpy references: the batch
estimate (segment/batch.py) against the numpy code it replaced (equal up to rounding, and None
in the same cases), |f - f0| (segment/forcenorms.py) bit for bit, the log's force scale bit for
bit; and segment_log with the numpy batch estimate gives the same segments, their numbers equal
to a relative 1e-9."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.typing import NDArray

import impercept.segment.refine as refine_mod
import impercept.segment.table as table_mod
from impercept import Params, estimate
from impercept.estimate.kernel import MIN_MOVING
from impercept.estimate.model import N_REG, basis_scale, offset_band_weights
from impercept.estimate.result import EstimationResult
from impercept.segment import segment_log
from impercept.segment.batch import BatchEstimate, batch_estimate
from impercept.segment.contrast import force_scale
from impercept.segment.factor import segment_factor
from impercept.segment.forcenorms import deviation_norms
from impercept.segment.loose import loose_starts
from impercept.simulate.scenarios import suite


def _numpy_batch(
    u: NDArray[np.float64], n: int, *, period_s: float, p0_m: NDArray[np.float64], a_param: float, s0_N: float
) -> BatchEstimate | None:
    """batch_estimate as it was in numpy (main 9ba54bd), line for line."""
    if n < MIN_MOVING:
        return None
    ua = u[:N_REG, :N_REG]
    col = np.sqrt(np.sum(u[:, :N_REG] ** 2, axis=0))
    if not np.all(np.abs(ua.diagonal()) > 1e-12 * col):
        return None
    uinv = np.linalg.solve(ua, np.eye(N_REG))
    theta_s = uinv @ u[:N_REG, N_REG:]
    ub = u[N_REG:, N_REG:]
    s_eff = ub.T @ ub / n + s0_N**2 * np.eye(3)
    d = basis_scale(period_s)[:, None]
    w = offset_band_weights(period_s, p0_m)
    theta = d * theta_s
    theta[0] = w @ theta_s
    hu = d * uinv
    hu[0] = w @ uinv
    g = n * (hu @ hu.T)
    band = np.sqrt(np.maximum(0.0, a_param * np.outer(g.diagonal(), s_eff.diagonal())))
    return BatchEstimate(theta, band, s_eff, g, n)


def _close(a: BatchEstimate, b: BatchEstimate, rtol: float) -> None:
    """theta within rtol of max(|value|, its band); band, S and G within rtol of their scale."""
    assert a.n_samples == b.n_samples
    top = np.maximum(np.maximum(np.abs(a.theta_I), np.abs(b.theta_I)), a.band)
    assert np.all(np.abs(a.theta_I - b.theta_I) <= rtol * top)
    np.testing.assert_allclose(b.band, a.band, rtol=rtol, atol=0)
    for x, y in ((a.s_eff, b.s_eff), (a.g, b.g)):
        dg = np.sqrt(np.abs(np.diag(x)))
        assert np.all(np.abs(x - y) <= rtol * np.maximum(np.abs(x), np.outer(dg, dg)))


def _random_log(rng: np.random.Generator, n: int) -> tuple[NDArray[np.float64], ...]:
    p = np.cumsum(rng.normal(size=(n, 3)) * 1e-4, axis=0) + rng.normal(size=3) * 0.1
    f = -300.0 * (p - p.mean(axis=0)) + rng.normal(size=(n, 3)) * 0.05
    du = np.where(rng.random(n) < 0.9, rng.random(n), 0.0)
    return p, f, du


def test_compiled_batch_estimate_equals_the_numpy_one() -> None:
    rng = np.random.default_rng(11)
    p, f, du = _random_log(rng, 3000)
    p0 = p[0].copy()
    kw = {"period_s": 0.002, "p0_m": p0, "a_param": 4.0, "s0_N": 0.1}
    seen_none = 0
    for _ in range(60):
        a = int(rng.integers(0, 2900))
        b = int(rng.integers(a + 1, min(3000, a + 2000) + 1))
        u, n = segment_factor(p, f, du, p0, a, b)
        ref, got = _numpy_batch(u, n, **kw), batch_estimate(u, n, **kw)
        assert (ref is None) == (got is None)
        if ref is None:
            seen_none += 1
            continue
        assert got is not None
        _close(ref, got, 1e-12)
    assert seen_none > 0  # ranges of fewer than MIN_MOVING rows were among them


def test_compiled_batch_estimate_refuses_what_numpy_refused() -> None:
    rng = np.random.default_rng(5)
    p, f, du = _random_log(rng, 400)
    p0 = p[0].copy()
    kw = {"period_s": 0.001, "p0_m": p0, "a_param": 4.0, "s0_N": 0.1}
    u, n = segment_factor(p, f, du, p0, 0, 400)
    assert batch_estimate(u, MIN_MOVING - 1, **kw) is None  # too few rows
    flat = p.copy()
    flat[:, 2] = 0.3  # no motion along z: its K, B and M columns carry nothing
    u0, n0 = segment_factor(flat, f, du, p0, 0, 400)
    assert _numpy_batch(u0, n0, **kw) is None and batch_estimate(u0, n0, **kw) is None
    v = u.copy()
    v[4, 4] = 0.0  # a zero pivot
    assert _numpy_batch(v, n, **kw) is None and batch_estimate(v, n, **kw) is None
    w = np.asfortranarray(u)  # any layout
    ref, got = _numpy_batch(u, n, **kw), batch_estimate(w, n, **kw)
    assert ref is not None and got is not None
    _close(ref, got, 1e-12)


def test_deviation_norms_equal_numpy_bit_for_bit() -> None:
    rng = np.random.default_rng(2)
    x = rng.normal(size=(20000, 3)) * np.exp(rng.normal(size=(20000, 1)) * 6)
    x[3] = np.inf
    x[4, 1] = np.nan
    x[5] = -0.0
    x[6] = (1e-200, -1e-200, 3e-170)
    f0 = rng.normal(size=3)
    for f in (x, x[::7], np.asfortranarray(x), x[:0], x[:, :1], x[:, :2]):
        ref = np.linalg.norm(f - f0[: f.shape[1]], axis=1)
        got = deviation_norms(f, f0[: f.shape[1]])
        assert got.shape == ref.shape
        assert np.array_equal(got, ref, equal_nan=True)


def test_force_scale_equals_the_literal_formula() -> None:
    rng = np.random.default_rng(9)
    for n in (1, 2, 7, 5000, 2_000_001):  # the last one thinned to every second sample
        f = rng.random((n, 3)) * 3.0 + 1.0
        step = max(1, n // 1_000_000)
        g = f[::step]
        ref = float(np.percentile(np.linalg.norm(g - np.median(g, axis=0), axis=1), 98))
        assert force_scale(f, 98) == ref


def _log(family: str, index: int) -> EstimationResult:
    sc = list(suite(family, "small"))[index]
    sim = sc.simulate()
    params, _ = Params().for_period(float(sim.time_s[1] - sim.time_s[0]))
    return estimate(sim.time_s, sim.p_r_m, sim.f_N, params)


@pytest.mark.parametrize(("family", "index"), [("mousepad-sponge", 3), ("weighing-machine", 2)])
def test_segment_log_with_the_numpy_batch_gives_the_same_segments(
    family: str, index: int, monkeypatch: pytest.MonkeyPatch
) -> None:
    res = _log(family, index)
    got, _ = segment_log(res)
    monkeypatch.setattr(refine_mod, "batch_estimate", _numpy_batch)
    monkeypatch.setattr(table_mod, "batch_estimate", _numpy_batch)
    ref, _ = segment_log(res)
    assert len(got) == len(ref) >= 3
    for s, r in zip(got, ref, strict=True):
        assert (s.label, s.k_start, s.k_end, s.n_samples) == (r.label, r.k_start, r.k_end, r.n_samples)
        assert s.t_detected_s == r.t_detected_s or (s.t_detected_s is None and r.t_detected_s is None)
        assert [d.label for d in s.directions] == [d.label for d in r.directions]
        assert (s.batch is None) == (r.batch is None)
        if s.batch is not None and r.batch is not None:
            _close(r.batch, s.batch, 1e-9)
        if s.env is not None and r.env is not None:
            assert s.env.axis_labels == r.env.axis_labels
            for x, y in zip(s.env.k_env_axes, r.env.k_env_axes, strict=True):
                assert (x is None) == (y is None)
                if x is not None and y is not None:
                    assert x == y or math.isclose(x, y, rel_tol=1e-9)


def _loose_numpy(e: NDArray[np.float64], kap: NDArray[np.int64], threshold: float) -> NDArray[np.int64]:
    """refine.loose_candidates as it was in numpy (main 9ba54bd), line for line."""
    n = e.shape[0]
    bad = ~(e > threshold)
    idx = np.arange(n)
    last_bad = np.maximum.accumulate(np.where(bad, idx, -1))
    holds = (kap >= 0) & (last_bad <= kap)
    starts = np.flatnonzero(holds & ~np.concatenate(([False], holds[:-1])))
    out: NDArray[np.int64] = np.unique(kap[starts]).astype(np.int64)
    return out


def test_loose_starts_equal_the_numpy_scan() -> None:
    rng = np.random.default_rng(4)
    for n in (0, 1, 2, 50, 5000):
        e = rng.random(n) * 2.0
        e[rng.random(n) < 0.05] = np.nan
        kap = np.full(n, -1, dtype=np.int64)  # kappa(k): a recent instant, or -1 before any estimate
        for k in range(n):
            kap[k] = -1 if rng.random() < 0.1 else max(-1, k - int(rng.integers(0, 30)))
        for thr in (0.5, 1.0, 1.9):
            assert np.array_equal(loose_starts(e, kap, thr), _loose_numpy(e, kap, thr))
    e = np.full(10, 2.0)
    kap = np.arange(10, dtype=np.int64) - 3  # e above throughout: one stretch, from kappa = 0
    assert loose_starts(e, kap, 1.0).tolist() == _loose_numpy(e, kap, 1.0).tolist() == [0]
