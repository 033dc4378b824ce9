"""The look-ups that keep segment_log fast give the numbers computed afresh: contact_pieces with
one ForceMemo kept across segment tables that change (boundaries moved, added, dropped), as
the cut rounds use it, equals contact_pieces without one on each table."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.typing import NDArray

from impercept import Params, estimate
from impercept.estimate.result import EstimationResult
from impercept.read.levels import force_noise
from impercept.segment import segment_log
from impercept.segment.contrast import force_scale
from impercept.segment.factor import RowBlocks
from impercept.segment.phase_cuts import inside_contacts, phase_cut_boundaries, phase_edges, snap_edges
from impercept.segment.phases import ForceMemo, contact_pieces
from impercept.segment.refine import (
    RangeMemo,
    _cross,
    _Segments,
    _weak_in_order,
    contact_frame,
    merge_within,
    refine_boundaries,
)
from impercept.segment.table import Segment, segments_from_boundaries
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


def test_the_contact_frames_cross_products_are_numpys() -> None:
    rng = np.random.default_rng(3)
    for _ in range(200):
        a, b = rng.normal(size=3) * 10.0 ** rng.integers(-8, 8), rng.normal(size=3)
        assert _cross(a, b).tobytes() == np.cross(a, b).tobytes()
        normals = rng.normal(size=(3, 2))
        normals /= np.linalg.norm(normals, axis=0)
        frame = contact_frame(normals)
        mean = normals.sum(axis=1) / np.linalg.norm(normals.sum(axis=1))
        tangents = frame[:, 2:]
        assert np.allclose(tangents.T @ tangents, np.eye(2))
        assert np.allclose(mean @ tangents, 0.0)


def _merged_judging_every_boundary(
    res: EstimationResult, bounds: list[int], only: frozenset[int]
) -> list[int]:
    """merge_within's merge as it was first written: every boundary judged, the weak ones (in
    ``only``) taken in np.argsort's order of every boundary's contrast."""
    blocks = RowBlocks(res.p_m, res.f_N, res.du, res.p_r_m[0])
    cu0 = np.concatenate(([0.0], np.cumsum(res.du)))
    scale = force_scale(res.f_N, res.params.refinement.FORCE_SCALE_PERCENTILE)
    segs = _Segments(res, RangeMemo(res, blocks), list(bounds), cu0, scale, None)
    segs.along_frame = True
    segs.slide = res.params.refinement.SLIDE_MERGE > 0  # as merge_within
    segs.set_guard(True)
    while segs.bounds:
        judged = [segs.judge(i) for i in range(len(segs.bounds))]
        dist = np.array([j[0] for j in judged])
        weak = [not j[2] and b in only for j, b in zip(judged, segs.bounds, strict=True)]
        if not any(weak):
            break
        taken = np.zeros(len(dist), dtype=bool)
        remove = []
        for i in np.argsort(dist).tolist():
            if weak[i] and not taken[max(i - 1, 0) : i + 2].any():
                taken[i] = True
                remove.append(i)
        for i in sorted(remove, reverse=True):
            segs.remove(i)
    return list(segs.bounds)


@pytest.mark.parametrize("index", [0, 1, 4, 5])
def test_merging_within_contacts_judges_as_when_every_boundary_was_judged(index: int) -> None:
    res = _log(index)
    ref = refine_boundaries(res)
    segs = segments_from_boundaries(res, ref.boundaries, ref.t_detected_s)
    pieces, _ = contact_pieces(res.time_s, res.f_N, segs, force_noise(res.f_N), res.params.phases)
    bounds = [int(b) for b in ref.boundaries]
    for only in (inside_contacts(ref.boundaries, pieces), frozenset(bounds[::2]), frozenset(bounds)):
        blocks = RowBlocks(res.p_m, res.f_N, res.du, res.p_r_m[0])
        got = merge_within(res, ref.boundaries, only, blocks=blocks, along_frame=True).tolist()
        assert got == _merged_judging_every_boundary(res, bounds, only)


class _Judged:
    """Boundaries with given (contrast, why) judgements, for the ordering alone."""

    def __init__(self, dist: list[float], why: list[str]) -> None:
        self.bounds = list(range(10, 10 + 10 * len(dist), 10))
        self._judged = [(d, 0.0, w) for d, w in zip(dist, why, strict=True)]

    def judge(self, i: int) -> tuple[float, float, str]:
        return self._judged[i]


@pytest.mark.parametrize("seed", range(40))
def test_the_weak_boundaries_come_in_argsorts_order_ties_included(seed: int) -> None:
    rng = np.random.default_rng(seed)
    m = int(rng.integers(1, 40))
    dist = rng.choice([0.0, 0.25, 0.5, 1.5, math.nan], size=m) if seed % 2 else rng.random(m)
    why = rng.choice(["", "", "contrast"], size=m).tolist()
    segs = _Judged(dist.tolist(), why)
    only = frozenset(b for b in segs.bounds if rng.random() < 0.6)
    expected = [i for i in np.argsort(dist).tolist() if not why[i] and segs.bounds[i] in only]
    assert _weak_in_order(segs, only) == expected  # type: ignore[arg-type]
    assert _weak_in_order(segs, None) == [i for i in np.argsort(dist).tolist() if not why[i]]  # type: ignore[arg-type]


def _cut_with_tables(res: EstimationResult, bounds: NDArray[np.int64], t_det: NDArray[np.float64]) -> tuple[
    NDArray[np.int64], NDArray[np.float64]
]:  # fmt: skip
    """The phase cuts as first written: each round's segment table estimated, its phases found
    afresh (segment/phase_cuts.py's module doc)."""
    rp, noise = res.params.refinement, force_noise(res.f_N)
    snap = max(0, round(rp.PHASE_SNAP_S / res.period_s))

    def rounds(b: NDArray[np.int64], t: NDArray[np.float64]) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
        for _ in range(int(rp.PHASE_ROUNDS)):
            table = segments_from_boundaries(res, b, t)
            edges = phase_edges(
                contact_pieces(res.time_s, res.f_N, table, noise, res.params.phases)[0], res.n_samples
            )
            new, source = snap_edges(b, edges, snap)
            if not edges or np.array_equal(new, b):
                break
            b, t = new, np.array([t[i] if i >= 0 else np.nan for i in source.tolist()])
        return b, t

    bounds, t_det = rounds(bounds, t_det)
    table = segments_from_boundaries(res, bounds, t_det)
    pieces, _ = contact_pieces(res.time_s, res.f_N, table, noise, res.params.phases)
    inside = inside_contacts(bounds, pieces)
    blocks = RowBlocks(res.p_m, res.f_N, res.du, res.p_r_m[0])
    merged = merge_within(res, bounds, inside, blocks=blocks, along_frame=True) if inside else bounds
    if merged.size == bounds.size:
        return bounds, t_det
    return rounds(merged, t_det[np.searchsorted(bounds, merged)])


def _digest(s: Segment) -> tuple[object, ...]:
    batch = None if s.batch is None else (s.batch.theta_I.tobytes(), s.batch.band.tobytes())
    return (s.label, s.k_start, s.k_end, s.t_detected_s, s.motion, batch, repr(s.directions), repr(s.env))


@pytest.mark.parametrize("index", [1, 3, 4])
def test_the_cut_segments_equal_those_of_cuts_that_estimate_every_round(index: int) -> None:
    res = _log(index)
    segs, ref = segment_log(res)
    assert ref is not None
    alone = refine_boundaries(res)  # with a RangeMemo of its own
    assert ref.boundaries.tolist() == alone.boundaries.tolist()
    assert ref.contrast.tobytes() == alone.contrast.tobytes() and ref.reason == alone.reason
    bounds, t_det = _cut_with_tables(res, ref.boundaries, ref.t_detected_s)
    assert [_digest(s) for s in segs] == [_digest(s) for s in segments_from_boundaries(res, bounds, t_det)]
    no_memo = phase_cut_boundaries(res, ref.boundaries, ref.t_detected_s)
    cut = segments_from_boundaries(res, *no_memo)
    assert [_digest(s) for s in cut] == [_digest(s) for s in segs]
