"""find_phases looks at each contact's own samples (its edge window), not the whole log: the
windowed pieces against the whole-log computation they replace, bit for bit."""

from __future__ import annotations

import dataclasses

import numpy as np

from impercept.segment import segment_log
from impercept.segment.phases import PhaseParams, _edges, _level, _Near, _overlap, _split_lifts
from impercept.simulate.scenarios import suite


def _log(n: int, rng: np.random.Generator) -> np.ndarray:
    """(n, 3) forces with presses of random depth and length on a noisy free level."""
    f = rng.normal(0.0, 0.05, size=(n, 3)) + np.array([0.2, -0.1, 0.3])
    k = 0
    while k < n:
        k += int(rng.integers(200, 3000))
        length = int(rng.integers(100, 4000))
        f[k : k + length] += rng.normal(0.0, 1.0, 3) * rng.uniform(1.0, 20.0)
        k += length
    return f


def _edges_whole_log(f_N, period_s, lo, hi, before, after, n, f0, sigma_n, crit_N, floor_N, prm):
    """The edges as computed before: the normal force of every sample of the log."""
    win = max(1, round(prm.edge_window_s / period_s))
    skip = max(0, round(prm.level_skip_s / period_s))
    local = round(prm.local_level_s / period_s)
    dev = (f_N - f0) @ n
    a, _, ref, own = before
    med, tol = _level((ref - f0) @ n, sigma_n, floor_N, prm)
    start = max(a, lo - win)
    above = np.flatnonzero(dev[start : hi + 1] - med > crit_N)
    k1 = start + int(above[0]) if above.size else lo
    if not own and local > 0 and k1 - skip - start >= 2:
        med, tol = _level(dev[max(start, k1 - skip - local) : k1 - skip], sigma_n, floor_N, prm)
    quiet = np.flatnonzero(dev[start:k1] - med <= tol)
    onset = start + int(quiet[-1]) + 1 if quiet.size else start
    _, b, ref, own = after
    med, tol = _level((ref - f0) @ n, sigma_n, floor_N, prm)
    stop = min(b, hi + win)
    above = np.flatnonzero(dev[lo : stop + 1] - med > crit_N)
    k2 = lo + int(above[-1]) if above.size else hi
    if not own and local > 0 and stop - (k2 + skip) >= 2:
        med, tol = _level(dev[k2 + skip + 1 : min(stop, k2 + skip + local) + 1], sigma_n, floor_N, prm)
    quiet = np.flatnonzero(dev[k2 + 1 : stop + 1] - med <= tol)
    release = k2 + int(quiet[0]) if quiet.size else stop
    return onset, max(onset, release)


def test_edges_from_the_window_are_those_from_the_whole_log() -> None:
    rng = np.random.default_rng(5)
    n_samples, period = 40_000, 1e-3
    f = _log(n_samples, rng)
    f0 = np.median(f[:150], axis=0)
    prms = (
        PhaseParams(),
        PhaseParams(edge_window_s=0.05, level_skip_s=0.002, local_level_s=0.004),
    )  # short windows: every sample counts
    for case in range(600):
        prm = prms[case % 2]
        lo = (
            int(rng.integers(0, n_samples - 1)) if case % 5 else int(rng.integers(0, 50))
        )  # some at the start
        hi = (
            min(n_samples - 1, lo + int(rng.integers(0, 5000)))
            if case % 7
            else n_samples - 1 - int(rng.integers(0, 50))
        )
        lo = min(lo, hi)
        a = int(rng.integers(0, lo + 1))
        b = int(rng.integers(hi, n_samples))
        own = bool(case % 3)  # a free run of its own on both sides, or not (the local level)
        before = (a, a, f[a : a + 200], own)
        after = (b, b, f[max(0, b - 200) : b + 1], own)
        n = rng.normal(size=3)
        n /= np.linalg.norm(n)
        sigma_n, crit = float(rng.uniform(0.01, 0.3)), float(rng.uniform(0.1, 5.0))
        floor = float(rng.uniform(0.0, 0.2))
        args = (f, period, lo, hi, before, after, n, f0, sigma_n, crit, floor, prm)
        assert _edges(*args) == _edges_whole_log(*args)


def test_lifts_split_from_the_window_are_those_from_the_whole_log() -> None:
    rng = np.random.default_rng(6)
    f = _log(30_000, rng)
    f0 = np.median(f[:150], axis=0)
    for _ in range(200):
        n = rng.normal(size=3)
        n /= np.linalg.norm(n)
        on = int(rng.integers(0, 29_000))
        off = int(rng.integers(on, 30_000))
        med, tol, min_len = (
            float(rng.normal(0.0, 0.1)),
            float(rng.uniform(0.05, 2.0)),
            int(rng.integers(1, 800)),
        )
        whole = (f - f0) @ n
        window = (f[on : off + 1] - f0) @ n
        assert np.array_equal(whole[on : off + 1], window)  # the same numbers, bit for bit
        got = [(on + a, on + b) for a, b in _split_lifts(window - med, 0, off - on, tol, min_len)]
        assert got == _split_lifts(whole - med, on, off, tol, min_len)


def test_near_keeps_every_segment_a_phase_takes() -> None:
    sc = suite("weighing-machine", "small")[0]
    sim = sc.simulate()
    from impercept import Params, estimate  # noqa: PLC0415

    res = estimate(sim.time_s, sim.p_r_m, sim.f_N, Params().for_period(1e-3)[0])
    real, _ = segment_log(res)
    rng = np.random.default_rng(7)
    n = sim.time_s.shape[0]
    # many segments of every length, zero (k_end < k_start) included, in and out of order
    segments = []
    for i in range(400):
        k0 = int(rng.integers(0, n))
        k1 = k0 + int(rng.integers(-3, 900))
        segments.append(
            dataclasses.replace(real[i % len(real)], k_start=k0, k_end=k1, n_samples=max(0, k1 - k0 + 1))
        )
    near = _Near(segments)
    for _ in range(300):
        a = int(rng.integers(0, n))
        b = int(rng.integers(a, n))

        def takes(s, a=a, b=b):  # _phase's rule
            return _overlap(s, a, b) >= 0.25 * min(s.n_samples, b - a + 1)

        assert [id(s) for s in near.around(a, b) if takes(s)] == [id(s) for s in segments if takes(s)]
