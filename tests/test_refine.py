"""The offline refinement: its numerical pieces against direct numpy evaluations, its results
on the simulated experiments, and the invariances it must keep."""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import ROOT
from numpy.typing import NDArray

from impercept import estimate
from impercept.estimate.regressors import regressors
from impercept.estimate.result import EstimationResult
from impercept.read import read_log
from impercept.segment import refine_boundaries, segment_log
from impercept.segment.batch import batch_estimate
from impercept.segment.contrast import stiffness_contrast
from impercept.segment.factor import RowBlocks, merge, placement_costs, segment_factor
from impercept.segment.placement import continuous_costs
from impercept.segment.refine import _running_min
from impercept.segment.score import match_boundaries, score_boundaries
from impercept.simulate.spring import simulate_constant_spring
from impercept.simulate.weighing_machine import simulate_weighing_machine
from impercept.tuning import load_truth

SAMPLES = ROOT / "sample_logs"


@pytest.fixture(scope="module")
def wm() -> EstimationResult:
    sim = simulate_weighing_machine(2)
    return estimate(sim.time_s, sim.p_r_m, sim.f_N)


def _rows(res: EstimationResult, k0: int, k1: int) -> NDArray[np.float64]:
    """[psi_s | phi] of the moving samples k0 .. k1-1, by the numpy regressors (independent code)."""
    psi, phi = regressors(res.p_r_m, res.p_m - res.p_r_m, res.f_N, res.p_r_m[0])
    k = np.arange(max(k0, 2), k1)
    k = k[res.du[k] > 0]
    return np.column_stack([psi[k], phi[k]])


def _gram_close(u: NDArray[np.float64], rows: NDArray[np.float64]) -> None:
    want = rows.T @ rows
    scale = np.sqrt(np.outer(np.diag(want), np.diag(want)))
    assert np.max(np.abs(u.T @ u - want) / scale) < 1e-11


def test_segment_factor_is_the_square_root_of_the_rows_gram(wm: EstimationResult) -> None:
    u, n = segment_factor(wm.p_m, wm.f_N, wm.du, wm.p_r_m[0], 1000, 3000)
    rows = _rows(wm, 1000, 3000)
    assert n == rows.shape[0] > 1500
    assert np.allclose(u, np.triu(u))
    _gram_close(u, rows)


def test_merge_and_blocks_give_the_factor_of_the_union(wm: EstimationResult) -> None:
    p0 = wm.p_r_m[0]
    u1, _ = segment_factor(wm.p_m, wm.f_N, wm.du, p0, 700, 2345)
    u2, _ = segment_factor(wm.p_m, wm.f_N, wm.du, p0, 2345, 5001)
    _gram_close(merge(u1, u2), _rows(wm, 700, 5001))
    blocks = RowBlocks(wm.p_m, wm.f_N, wm.du, p0)
    for a, b in ((0, 7201), (13, 300), (255, 257), (700, 5001), (4000, 4000)):
        u, n = blocks.factor(a, b)
        rows = _rows(wm, a, b)
        assert n == rows.shape[0]
        if n:
            _gram_close(u, rows)


def test_batch_estimate_from_the_factor_equals_least_squares(wm: EstimationResult) -> None:
    p0 = wm.p_r_m[0]
    u, n = segment_factor(wm.p_m, wm.f_N, wm.du, p0, 3300, 4400)  # on the frame (rigid)
    batch = batch_estimate(u, n, period_s=wm.period_s, p0_m=p0, a_param=0.5, s0_N=0.1)
    assert batch is not None
    rows = _rows(wm, 3300, 4400)
    theta_s, *_ = np.linalg.lstsq(rows[:, :10], rows[:, 10:], rcond=None)
    t = wm.period_s
    d = np.array([0.25] * 4 + [t / 4] * 3 + [t * t / 4] * 3)
    k = (d[:, None] * theta_s)[1:4].T  # K[a, b] = Theta_I[1 + b, a]
    np.testing.assert_allclose(batch.theta_I[1:4].T, k, rtol=1e-9, atol=1e-9 * np.abs(k).max())
    c = d[0] * theta_s[0] - k @ p0  # c = c0 - K p0 in the base frame
    np.testing.assert_allclose(batch.theta_I[0], c, rtol=1e-9, atol=1e-9)


def test_placement_costs_equal_two_direct_fits_at_every_split(wm: EstimationResult) -> None:
    p0 = wm.p_r_m[0]
    left, lo, hi, right = 1500, 2800, 2950, 4000  # around the bottoming-out at ~2.89 s
    ul, nl = segment_factor(wm.p_m, wm.f_N, wm.du, p0, left, lo)
    ur, nr = segment_factor(wm.p_m, wm.f_N, wm.du, p0, hi, right)
    s0 = 0.1
    cost = placement_costs(ul, nl, ur, nr, wm.p_m, wm.f_N, wm.du, p0, lo, hi, s0**2)

    def side(a: int, b: int) -> float:
        rows = _rows(wm, a, b)
        theta, *_ = np.linalg.lstsq(rows[:, :10], rows[:, 10:], rcond=None)
        r = rows[:, 10:] - rows[:, :10] @ theta
        n = rows.shape[0]
        return n * math.log(np.linalg.det(r.T @ r / n + s0**2 * np.eye(3)))

    for j in range(0, hi - lo + 1, 15):
        b = lo + j
        assert cost[j] == pytest.approx(side(left, b) + side(b, right), rel=1e-9, abs=1e-6)


def test_sample_logs_segment_at_their_true_changes() -> None:
    for name in ("weighing-machine", "mousepad-sponge"):
        rec = read_log(SAMPLES / f"{name}.csv")
        res = estimate(rec.time_s, rec.p_r_m, rec.f_N)
        segments, ref = segment_log(res)
        assert ref is not None
        truth = load_truth(SAMPLES / f"{name}.truth.csv")
        starts = [s.t_start_s for s in segments[1:]]
        score = score_boundaries(starts, truth.changes_s, truth.neutral_s)
        assert score.misses == 0 and score.false_positives == 0, (name, score, starts)


@pytest.mark.parametrize("seed", [0, 1])
def test_no_boundary_inside_a_minute_of_one_spring(seed: int) -> None:
    sim = simulate_constant_spring(seed, duration_s=60.0)
    res = estimate(sim.time_s, sim.p_r_m, sim.f_N)
    ref = refine_boundaries(res)
    assert ref.boundaries.size == 0, sim.time_s[ref.boundaries]


@pytest.mark.parametrize("seed", [3, 4])
def test_candidates_inside_one_spring_are_all_merged_away(seed: int) -> None:
    sim = simulate_constant_spring(seed, duration_s=30.0)
    res = estimate(sim.time_s, sim.p_r_m, sim.f_N)
    assert len(res.detections) == 0  # the on-line test never fires here: give it 40 candidates
    fake = np.sort(np.random.default_rng(seed).choice(np.arange(500, res.n_samples - 500), 40, replace=False))
    ref = refine_boundaries(res, fake)
    assert ref.candidates.size == 40
    assert ref.boundaries.size == 0, sim.time_s[ref.boundaries]


def test_contrast_tells_a_spring_from_free_space_and_not_from_itself(wm: EstimationResult) -> None:
    p0 = wm.p_r_m[0]

    def batch(a: int, b: int):
        u, n = segment_factor(wm.p_m, wm.f_N, wm.du, p0, a, b)
        out = batch_estimate(u, n, period_s=wm.period_s, p0_m=p0, a_param=0.5, s0_N=0.1)
        assert out is not None
        return out

    free, spring_a, spring_b = batch(100, 1000), batch(1300, 2000), batch(2000, 2700)
    assert stiffness_contrast(free, spring_a, 0.5, 700.0) > 1.0
    assert stiffness_contrast(spring_a, spring_b, 0.5, 700.0) < 1.0


def _rotation(rng: np.random.Generator) -> NDArray[np.float64]:
    q, _ = np.linalg.qr(rng.standard_normal((3, 3)))
    return q * np.sign(np.linalg.det(q))


def test_boundaries_do_not_depend_on_the_origin_or_the_frame() -> None:
    sim = simulate_weighing_machine(5)
    base = refine_boundaries(estimate(sim.time_s, sim.p_r_m, sim.f_N)).boundaries
    shifted = refine_boundaries(estimate(sim.time_s, sim.p_r_m + np.array([0.3, -0.2, 0.5]), sim.f_N))
    rot = _rotation(np.random.default_rng(7))
    rotated = refine_boundaries(estimate(sim.time_s, sim.p_r_m @ rot.T, sim.f_N @ rot.T))
    np.testing.assert_array_equal(shifted.boundaries, base)
    assert rotated.boundaries.shape == base.shape
    assert np.max(np.abs(rotated.boundaries - base)) <= 2  # rounding may move a flat optimum a sample


def test_every_n_keeps_detections_and_segments() -> None:
    rec = read_log(SAMPLES / "weighing-machine.csv")
    full = estimate(rec.time_s, rec.p_r_m, rec.f_N)
    thin = estimate(rec.time_s, rec.p_r_m, rec.f_N, every=10)
    np.testing.assert_array_equal(thin.sample_rows, np.arange(0, full.n_samples, 10))
    np.testing.assert_array_equal(thin.theta_I, full.theta_I[::10])
    np.testing.assert_array_equal(thin.band, full.band[::10])
    np.testing.assert_array_equal(thin.e, full.e)
    np.testing.assert_array_equal(thin.detections.kappa, full.detections.kappa)
    seg_full, _ = segment_log(full)
    seg_thin, _ = segment_log(thin)
    assert [s.k_start for s in seg_thin] == [s.k_start for s in seg_full]
    for a, b in zip(seg_thin, seg_full, strict=True):
        assert a.batch is not None and b.batch is not None
        np.testing.assert_array_equal(a.batch.theta_I, b.batch.theta_I)
        assert a.best is not None and a.best.k % 10 == 0  # chosen among the rows kept


def test_the_running_minimum_is_a_literal_window_scan() -> None:
    rng = np.random.default_rng(5)
    for m, half in ((1, 3), (7, 3), (50, 1), (200, 10), (333, 20)):
        x = rng.standard_normal(m)
        want = np.array([x[max(0, j - half) : j + half + 1].min() for j in range(m)])
        np.testing.assert_array_equal(_running_min(x, half), want)


def test_matching_names_each_boundary_and_miss_as_the_score_counts_them() -> None:
    # 1.0 and 1.12 both near the change at 1.1: the nearer takes it, the other is false; 5.0 is
    # near a stick/slip switch (neither way); the change at 3.0 has no boundary within 0.15 s
    b, c, neutral = [1.0, 1.12, 2.05, 5.0], [1.1, 2.0, 3.0], [5.05]
    m = match_boundaries(b, c, neutral)
    assert m.boundary_kind == ("fp", "tp", "tp", "neutral")
    assert m.matched_change == (-1, 0, 1, -1)
    assert m.missed == (2,)
    s = score_boundaries(b, c, neutral)
    assert (s.true_positives, s.false_positives, s.misses, s.neutral) == (2, 1, 1, 1)
    assert sorted(s.offsets_s) == pytest.approx([0.02, 0.05])


def test_continuous_placement_costs_are_the_constrained_least_squares() -> None:
    # at each split, the two fits with Theta_L^T x_b = Theta_R^T x_b imposed, solved directly
    # (a KKT system per force axis on the raw rows), against the sweep of the factors
    rng = np.random.default_rng(1)
    n = 900
    t = np.arange(n) * 1e-3
    p = 0.004 * np.sin(2 * np.pi * rng.uniform(0.5, 5, (3, 3))[None] * t[:, None, None]).sum(axis=2)
    f = np.where((np.arange(n) < 450)[:, None], p * [300, 100, 50], p * [100, 100, 250] + [0.3, -0.2, 0.5])
    f = f + 0.02 * rng.standard_normal((n, 3))
    du, p0, s0, lo, hi = np.full(n, 0.01), np.zeros(3), 0.05, 300, 600
    ul, nl = segment_factor(p, f, du, p0, 0, lo)
    ur, nr = segment_factor(p, f, du, p0, hi, n)
    got = continuous_costs(ul, nl, ur, nr, p, f, du, p0, lo, hi, s0**2)
    free = placement_costs(ul, nl, ur, nr, p, f, du, p0, lo, hi, s0**2)

    def rows(k0: int, k1: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        k = np.arange(max(k0, 2), k1)
        mean = 0.25 * (p[k] + p[k - 2]) + 0.5 * p[k - 1]
        x = np.column_stack([np.ones(k.size), mean, 0.5 * (p[k] - p[k - 2]), p[k] - 2 * p[k - 1] + p[k - 2]])
        return x, f[k] + 2 * f[k - 1] + f[k - 2]

    for b in (320, 450, 451, 520, 600):
        (xl, yl), (xr, yr) = rows(0, b), rows(b, n)
        x = rows(b, b + 1)[0][0]
        kkt = np.zeros((21, 21))
        kkt[:10, :10], kkt[10:20, 10:20] = 2 * xl.T @ xl, 2 * xr.T @ xr
        kkt[:10, 20], kkt[10:20, 20], kkt[20, :10], kkt[20, 10:20] = x, -x, x, -x
        rhs = np.zeros((21, 3))
        rhs[:10], rhs[10:20] = 2 * xl.T @ yl, 2 * xr.T @ yr
        sol = np.linalg.solve(kkt, rhs)
        res = (yl - xl @ sol[:10], yr - xr @ sol[10:20])
        want = sum(len(r) * np.linalg.slogdet(r.T @ r / len(r) + s0**2 * np.eye(3))[1] for r in res)
        assert got[b - lo] == pytest.approx(want, rel=1e-7)
        assert got[b - lo] >= free[b - lo] - 1e-6  # a constraint never fits better
