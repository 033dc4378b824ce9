"""segment_log's second thread (segment/factor.py RowBlocks with threads=2): the placement costs
against a literal least-squares reference, and threads=2 giving the same bits as threads=1,
run after run (each thread writes its own outputs; nothing is summed across them)."""

from __future__ import annotations

import pickle

import numpy as np
import pytest
from numpy.typing import NDArray

from impercept import Params, estimate
from impercept.segment import segment_log
from impercept.segment.factor import RowBlocks, placement_costs
from impercept.simulate.scenarios import suite


def _data(n: int, seed: int) -> tuple[NDArray[np.float64], ...]:
    rng = np.random.default_rng(seed)
    p = np.cumsum(rng.standard_normal((n, 3)) * 1e-4, axis=0)
    f = rng.standard_normal((n, 3)) * 2.0 + 300.0 * p
    du = np.where(rng.random(n) < 0.2, 0.0, rng.random(n))  # a fifth of the samples not moving
    return p, f, du, p[0].copy()


def _residual_logdet(p: NDArray[np.float64], f: NDArray[np.float64], du: NDArray[np.float64],
                     p0: NDArray[np.float64], ks: range, s0_sq: float) -> tuple[float, int]:  # fmt: skip
    """n log det(S + S0^2 I) and n of the moving samples ks, by numpy's least squares on the
    regressors of estimate/model.py written out: 1, the bilinear position about p0, the central
    and second differences; phi = f[k] + 2 f[k-1] + f[k-2]; S = the residuals' covariance."""
    rows, phis = [], []
    for k in ks:
        if k < 2 or not du[k] > 0.0:
            continue
        q = p[k - 2 : k + 1] - p0
        rows.append(np.concatenate(([1.0], 0.25 * (q[2] + q[0]) + 0.5 * q[1], 0.5 * (p[k] - p[k - 2]),
                                    p[k] - 2.0 * p[k - 1] + p[k - 2])))  # fmt: skip
        phis.append(f[k] + 2.0 * f[k - 1] + f[k - 2])
    n = len(rows)
    if n == 0:
        return 0.0, 0
    x, y = np.array(rows), np.array(phis)
    theta = np.linalg.lstsq(x, y, rcond=None)[0]
    r = y - x @ theta
    s = r.T @ r / n
    return n * float(np.linalg.slogdet(s + s0_sq * np.eye(3))[1]), n


def test_placement_costs_are_the_two_models_log_likelihood() -> None:
    p, f, du, p0 = _data(700, 1)
    blocks = RowBlocks(p, f, du, p0)
    left_edge, lo, hi, right_edge, s0_sq = 3, 150, 460, 700, 0.05**2
    ul, nl = blocks.factor(left_edge, lo)
    ur, nr = blocks.factor(hi, right_edge)
    got = placement_costs(ul, nl, ur, nr, p, f, du, p0, lo, hi, s0_sq)
    assert got.shape == (hi - lo + 1,)
    for j in range(0, hi - lo + 1, 7):
        b = lo + j
        a, _ = _residual_logdet(p, f, du, p0, range(left_edge, b), s0_sq)
        c, _ = _residual_logdet(p, f, du, p0, range(b, right_edge), s0_sq)
        assert got[j] == pytest.approx(a + c, rel=1e-9, abs=1e-9 * (abs(a) + abs(c)))
    # RowBlocks' own (factors and sweeps, in one or two threads) is the same, bit for bit, every time
    want = (got, nl, nr)
    threaded = RowBlocks(p, f, du, p0, threads=2)
    assert threaded.threads == 1  # too short a log to take up the second thread
    threaded.threads, threaded.THREAD_ROWS = 2, 1
    for _ in range(20):
        cost, a, b = threaded.placement(left_edge, lo, hi, right_edge, s0_sq)
        assert np.array_equal(cost, got) and (a, b) == want[1:]
    cost, a, b = blocks.placement(left_edge, lo, hi, right_edge, s0_sq)
    assert np.array_equal(cost, got) and (a, b) == want[1:]


def test_the_block_factors_in_two_threads_are_the_same_bits(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(RowBlocks, "THREAD_SAMPLES", 1)
    p, f, du, p0 = _data(RowBlocks.SIZE * 2 * RowBlocks.THREAD_BLOCKS + 77, 2)
    one = RowBlocks(p, f, du, p0)
    assert one.us.shape[0] == 2 * RowBlocks.THREAD_BLOCKS + 1
    for _ in range(5):
        two = RowBlocks(p, f, du, p0, threads=2)
        assert np.array_equal(two.us, one.us) and np.array_equal(two.counts, one.counts)


def test_segment_log_in_two_threads_is_the_same(monkeypatch: pytest.MonkeyPatch) -> None:
    sc = list(suite("mousepad-sponge", "small"))[3]
    sim = sc.simulate()
    params, _ = Params().for_period(float(sim.time_s[1] - sim.time_s[0]))
    res = estimate(sim.time_s, sim.p_r_m, sim.f_N, params)
    one = pickle.dumps(segment_log(res, threads=1), protocol=5)
    monkeypatch.setattr(RowBlocks, "THREAD_ROWS", 1)  # every placement in two threads
    monkeypatch.setattr(RowBlocks, "THREAD_BLOCKS", 1)  # and the block factors
    monkeypatch.setattr(RowBlocks, "THREAD_SAMPLES", 1)  # on this short log
    for _ in range(3):
        assert pickle.dumps(segment_log(res, threads=2), protocol=5) == one
