"""FENCED_PLACEMENT (segment/refine.fit_edges): after a merge, a boundary's placement fits each
side's model only up to the nearest boundary of before the merge beyond PLACE_WINDOW_U of it."""

from __future__ import annotations

import numpy as np

from impercept.segment.factor import placement_costs, segment_factor
from impercept.segment.refine import fit_edges


def test_fit_edges_take_the_nearest_fence_beyond_the_reach_within_the_neighbours() -> None:
    cu = np.cumsum(np.full(1800, 0.01))  # forgetting distance 0.01 per sample
    reach = 1.5  # 150 samples
    # b = 600 itself and 700 (1.0 from b, within the reach: it may have been b's own change)
    # are no fences; 900 (3.0 after b) and 200 (4.0 before) are, the left neighbour 300 nearer
    fences = np.array([200, 600, 700, 900, 1200], dtype=np.int64)
    assert fit_edges(cu, fences, 300, 600, 1800, reach) == (300, 900)
    assert fit_edges(cu, fences, 0, 600, 1800, reach) == (200, 900)
    assert fit_edges(cu, fences, 0, 600, 850, reach) == (200, 850)  # the neighbour is nearer
    assert fit_edges(cu, np.array([600, 700], dtype=np.int64), 0, 600, 1800, reach) == (0, 1800)


def test_a_model_averaged_over_two_regimes_misplaces_the_change_and_the_fence_mends_it() -> None:
    # K changes at sample 600 (the true change); at 900 the right side's regime changes back to
    # the left's stiffness with another offset (a stick/slip or hysteresis regime within one
    # constraint), and the merge removed the boundary at 900. A right-hand model over 750 .. 1800
    # is dominated by the rows after 900, which the left model fits as well, so the cost runs to
    # the window's edge (750); fitted up to the fence 900 (fit_edges), its minimum is at 600.
    rng = np.random.default_rng(1)
    n = 1800
    t = np.arange(n) * 1e-3
    p = 0.004 * np.sin(2 * np.pi * rng.uniform(0.5, 5, (3, 3))[None] * t[:, None, None]).sum(axis=2)
    k = np.arange(n)[:, None]
    f = np.where(
        k < 600, p * [300, 100, 50],
        np.where(k < 900, p * [100, 100, 250] + [0.3, -0.2, 0.5], p * [300, 100, 50] + [-0.5, 0.4, 0.1]),
    ) + 0.02 * rng.standard_normal((n, 3))  # fmt: skip
    du, p0, s0, lo, hi = np.full(n, 0.01), np.zeros(3), 0.05, 450, 750
    cu = np.cumsum(du)
    left, right = fit_edges(cu, np.array([0, 600, 900], dtype=np.int64), 0, 600, n, 2.0)
    assert (left, right) == (0, 900)
    ul, nl = segment_factor(p, f, du, p0, left, lo)
    merged = placement_costs(ul, nl, *segment_factor(p, f, du, p0, hi, n), p, f, du, p0, lo, hi, s0**2)
    fenced = placement_costs(ul, nl, *segment_factor(p, f, du, p0, hi, right), p, f, du, p0, lo, hi, s0**2)
    assert lo + int(np.argmin(merged)) >= 740  # at the window's edge, 140 samples late
    assert lo + int(np.argmin(fenced)) == 600
