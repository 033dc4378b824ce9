"""The look-ups that keep segment_log fast give the numbers computed afresh: contact_pieces with
one ForceMemo kept across segment tables that change (boundaries moved, added, dropped), as
the cut rounds use it, equals contact_pieces without one on each table."""

from __future__ import annotations

import numpy as np
import pytest

from impercept import Params, estimate
from impercept.estimate.result import EstimationResult
from impercept.read.levels import force_noise
from impercept.segment import segment_log
from impercept.segment.phases import ForceMemo, contact_pieces
from impercept.segment.table import segments_from_boundaries
from impercept.simulate.scenarios import suite


def _log(index: int) -> EstimationResult:
    sc = list(suite("mousepad-sponge", "small"))[index]
    sim = sc.simulate()
    params, _ = Params().for_period(float(sim.time_s[1] - sim.time_s[0]))
    return estimate(sim.time_s, sim.p_r_m, sim.f_N, params)


@pytest.mark.parametrize("index", [1, 4])
def test_contact_pieces_with_a_kept_memo_equal_fresh_ones(index: int) -> None:
    res = _log(index)
    segs, _ = segment_log(res)
    bounds = np.array([s.k_start for s in segs[1:]], dtype=np.int64)
    assert bounds.size >= 2
    noise = force_noise(res.f_N)
    prm = res.params.phases
    rng = np.random.default_rng(index)
    memo = ForceMemo(res.f_N)
    tables = [bounds]
    for _ in range(6):  # move one boundary, add one, drop one: most segments stay the same
        b = tables[-1].copy()
        b[rng.integers(b.size)] += int(rng.integers(-30, 31))
        b = np.append(b, rng.integers(50, res.n_samples - 50)) if rng.random() < 0.5 else np.delete(b, 0)
        tables.append(np.unique(b[(b > 10) & (b < res.n_samples - 10)]))
    for b in [*tables, *tables[::-1]]:  # and asked again, in the other order
        table = segments_from_boundaries(res, b, np.full(b.size, np.nan))
        kept, f_kept = contact_pieces(res.time_s, res.f_N, table, noise, prm, memo=memo)
        fresh, f_fresh = contact_pieces(res.time_s, res.f_N, table, noise, prm)
        assert kept == fresh
        assert f_kept.tobytes() == f_fresh.tobytes()
    a, b = int(bounds[0]), int(bounds[1])
    assert memo.median(a, b).tobytes() == np.median(res.f_N[a : b + 1], axis=0).tobytes()


def test_a_memo_serves_only_its_own_force() -> None:
    res = _log(1)
    segs, _ = segment_log(res)
    with pytest.raises(AssertionError):
        contact_pieces(res.time_s, res.f_N, segs, force_noise(res.f_N), memo=ForceMemo(res.f_N.copy()))
