"""The speed-ups of segspeed3 give the same bits as what they replace: the placement's two
sides rotated in turn (factor.rotate_in_two, _sweep_two) against one side after the other
(rotate_in, _sweep), the table's band widths made once against gathered per segment, the force
noise with the quick column medians, and the principal directions' sign flips in plain floats."""

from __future__ import annotations

import numpy as np

from impercept import Params, estimate
from impercept.read.levels import force_noise
from impercept.segment.directions import _flips
from impercept.segment.factor import NA, RowBlocks, _sweep, _sweep_two, rotate_in, rotate_in_two
from impercept.segment.medians import median_columns
from impercept.segment.table import _online, band_widths
from impercept.simulate.scenarios import suite


def _factor(rng: np.random.Generator) -> np.ndarray:
    u = np.triu(rng.normal(size=(NA, NA)))
    u[np.diag_indices(NA)] = np.abs(u[np.diag_indices(NA)]) + 0.1
    return u


def test_two_rotations_in_turn_are_each_rotation_alone() -> None:
    rng = np.random.default_rng(3)
    for _ in range(200):
        u, v = _factor(rng), _factor(rng)
        x, y = rng.normal(size=NA), rng.normal(size=NA)
        x[rng.random(NA) < 0.2] = 0.0  # zero entries: those steps are skipped
        y[rng.random(NA) < 0.2] = 0.0
        with_x, with_y = bool(rng.random() < 0.8), bool(rng.random() < 0.8)
        u1, v1, x1, y1 = u.copy(), v.copy(), x.copy(), y.copy()
        if with_x:
            rotate_in(u1, x1)
        if with_y:
            rotate_in(v1, y1)
        rotate_in_two(u, x, with_x, v, y, with_y)
        assert u.tobytes() == u1.tobytes() and v.tobytes() == v1.tobytes()
        assert x.tobytes() == x1.tobytes() and y.tobytes() == y1.tobytes()


def test_the_sweeps_in_turn_are_each_sweep_alone() -> None:
    rng = np.random.default_rng(4)
    n = 900
    p = np.cumsum(rng.standard_normal((n, 3)) * 1e-4, axis=0)
    f = rng.standard_normal((n, 3)) * 2.0 + 300.0 * p
    du = np.where(rng.random(n) < 0.2, 0.0, rng.random(n))
    p0 = p[0].copy()
    blocks = RowBlocks(p, f, du, p0)
    ranges = ((0, 1, 5, 40), (30, 200, 600, 900), (100, 101, 101, 102), (0, 0, 899, 900))
    for left_edge, lo, hi, right_edge in ranges:
        ul, nl0 = blocks.factor(left_edge, lo)
        ur, nr0 = blocks.factor(hi, right_edge)
        m = hi - lo + 1
        got = [np.empty(m), np.empty(m, dtype=np.int64), np.empty(m), np.empty(m, dtype=np.int64)]
        _sweep_two(ul, nl0, ur, nr0, p, f, du, p0, lo, m, 0.01, *got)
        want = [np.empty(m), np.empty(m, dtype=np.int64), np.empty(m), np.empty(m, dtype=np.int64)]
        _sweep(ul, nl0, p, f, du, p0, lo, m, 0.01, False, want[0], want[1])
        _sweep(ur, nr0, p, f, du, p0, lo, m, 0.01, True, want[2], want[3])
        assert all(a.tobytes() == b.tobytes() for a, b in zip(got, want, strict=True))


def test_the_band_widths_made_once_are_those_gathered_per_segment() -> None:
    sc = next(iter(suite("mousepad-sponge", "small")))
    sim = sc.simulate()
    params, _ = Params().for_period(float(sim.time_s[1] - sim.time_s[0]))
    for every in (1, 7):
        res = estimate(sim.time_s, sim.p_r_m, sim.f_N, params, every=every)
        widths = band_widths(res)
        rng = np.random.default_rng(every)
        for _ in range(50):
            k0 = int(rng.integers(0, res.n_samples - 1))
            k1 = int(rng.integers(k0, min(res.n_samples, k0 + 1500)))
            for a, b in zip(_online(res, k0, k1, widths), _online(res, k0, k1), strict=True):
                assert (a is None) == (b is None)
                if a is not None and b is not None:
                    got = (a.k, a.t_s, a.theta_I.tobytes(), a.band.tobytes())
                    assert got == (b.k, b.t_s, b.theta_I.tobytes(), b.band.tobytes())


def test_the_force_noise_with_the_quick_medians_is_numpys() -> None:
    """read.levels.force_noise with medians.median_columns (phase_cuts' call) against its
    np.median default: on noise, on quantised forces (zero second differences: the medians'
    np.median fallback) and on a log long enough to be sampled in blocks."""
    rng = np.random.default_rng(8)
    f = rng.normal(size=(5000, 3)) * [0.02, 0.05, 0.1] + np.linspace(0, 5, 5000)[:, None]
    for x in (f, np.round(f, 1), np.round(f, 3), rng.normal(size=(210_001, 3)), f[:3], f[:70]):
        assert force_noise(x, median_columns).tobytes() == force_noise(x).tobytes()


def test_the_flips_are_numpys_argmax_picks() -> None:
    """directions._flips against the numpy expression it replaces, with ties of |value|
    (the first wins), -0, infinities and NaN."""
    rng = np.random.default_rng(9)
    for _ in range(500):
        m = int(rng.integers(0, 4))
        o = rng.choice([-2.0, -1.0, -0.0, 0.0, 1.0, 2.0, np.inf, -np.inf, np.nan, 0.5], size=(3, m))
        if rng.random() < 0.5:
            o = rng.normal(size=(3, m))
        want = o[np.argmax(np.abs(o), axis=0), np.arange(m)] < 0 if m else np.zeros(0, dtype=bool)
        assert _flips(o) == want.tolist()
