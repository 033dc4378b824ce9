"""segments_from_boundaries(..., reuse=): segments with the same samples and detection instant
are taken from an earlier table, and the table equals the one computed from scratch."""

from __future__ import annotations

import numpy as np

from impercept import Params, estimate
from impercept.segment.table import Segment, segments_from_boundaries
from impercept.simulate.weighing_machine import simulate_weighing_machine


def _key(s: Segment) -> tuple[object, ...]:
    batch = None if s.batch is None else (s.batch.theta_I.tobytes(), s.batch.band.tobytes())
    return (s.label, s.k_start, s.k_end, s.t_detected_s, s.motion, batch, repr(s.directions), repr(s.env),
            None if s.end is None else s.end.theta_I.tobytes())  # fmt: skip


def test_reused_segments_equal_fresh_ones() -> None:
    sim = simulate_weighing_machine(seed=2, period_s=2e-3)
    params, _ = Params().for_period(2e-3)
    res = estimate(sim.time_s, sim.p_r_m, sim.f_N, params)
    n = res.n_samples
    first = np.array([n // 5, 2 * n // 5, 3 * n // 5, 4 * n // 5])
    t_det = np.array([1.0, np.nan, 2.0, 3.0])
    old = segments_from_boundaries(res, first, t_det)
    # the second boundary moved, one added inside D
    moved = np.array([n // 5, 2 * n // 5 + 7, 3 * n // 5, 3 * n // 5 + 40, 4 * n // 5])
    t_new = np.array([1.0, np.nan, 2.0, np.nan, 3.0])
    fresh = segments_from_boundaries(res, moved, t_new)
    reused = segments_from_boundaries(res, moved, t_new, reuse=old)
    assert [_key(s) for s in reused] == [_key(s) for s in fresh]
    assert reused[0] is old[0]  # same samples, same instant: taken as it was
    assert reused[5].label == "F" and old[4].label == "E"  # the last segment, relabelled
    assert reused[5] is not old[4] and reused[5].batch is old[4].batch
    assert reused[4].batch is not old[3].batch  # D was split: computed afresh
    other = segments_from_boundaries(res, first, np.array([1.5, np.nan, 2.0, 3.0]), reuse=old)
    assert other[0] is not old[0] and other[0].t_detected_s == 1.5  # another detection instant: computed
