"""Offline refinement of the paper's on-line segmentation, with all the data of each segment.

The on-line test (eq. (29)-(33)) decides at each instant from the past only. A recorded log
offers more, so the final segments are built in three steps, each linear in the log's length:

1. **Candidates**: the on-line change instants kappa(k_c), and, with a looser threshold, every
   instant where e > ``LOOSE_E`` held throughout one U-window (the on-line rule at a lower
   threshold, read off the same e series: ``loose_candidates``).
2. **Placement**: each boundary moves to where one model on its left and one on its right fit
   best, anywhere between its neighbours: the minimum over b of the Gaussian log-likelihood
   cost n_L log det(S_L + S0^2 I) + n_R log det(S_R + S0^2 I) (``factor.placement_costs``, one
   forward and one backward sweep of Givens updates of the segments' square-root factors).
3. **Merging**: neighbours that are the same constraint are merged, weakest first, until every
   boundary left separates two different ones (``boundary_contrast`` > ``MERGE_FACTOR``,
   segment/contrast.py): along some principal direction, the stiffness differs by more than
   its uncertainty (which grows with the fit's distance from a passive environment) AND the
   environment's own stiffness (the virtual effector removed) changes by more than
   ``RELATIVE_CHANGE``; or the two models disagree about the force at the boundary by more
   than ``FORCE_JUMP`` of the log's force scale. A change of the offset c alone (friction
   changing sign with the stroke, a preload), of B or of M does not keep a boundary. Then the
   boundaries left are placed once more, and merged and placed again (``ROUNDS``).

No penalty is left to the user: the thresholds are the on-line method's (A, U, Kv) and the
constants below, chosen on the scenario suite (bench/bench_segmentation.py).
"""

from __future__ import annotations

import dataclasses
import itertools

import numpy as np
from numpy.typing import NDArray

from impercept.estimate.kernel import MIN_MOVING
from impercept.estimate.result import EstimationResult
from impercept.segment.batch import BatchEstimate, batch_estimate
from impercept.segment.contrast import boundary_contrast, boundary_state, force_scale
from impercept.segment.factor import RowBlocks, merge, placement_costs

__all__ = [
    "LOOSE_E",
    "MERGE_FACTOR",
    "Refinement",
    "loose_candidates",
    "refine_boundaries",
]

LOOSE_E = 0.5
"""Candidates also where e > LOOSE_E (instead of 1) held for one U-window."""
MERGE_FACTOR = 1.0
"""Neighbours merge when their contrast is at most this (``contrast.boundary_contrast``)."""
SECOND_MINIMUM = 0.5
"""A second local minimum of a placement cost within this fraction of the cost's range (median
minus minimum) of the best one becomes a candidate too: two changes close together (a contact
let go, then the tip sticking) leave two dips, and merging decides which stay."""
PLACE_WINDOW_U = 2.0
"""A candidate is placed within this many U of forgetting distance of where it was (and
between its neighbours); after merging, boundaries move within FINAL_WINDOW_U. Chosen on the
suite with the merging of its time (small: F1 0.984 / 0.951; full, 100 per family: 0.968 /
0.954; 4 and 4: 0.990 / 0.941 and 0.974 / 0.938); with today's merging a final window of 1.5
or 2 U loses mousepad-sponge changes (0.940, 0.939 against 0.962 on the small suite)."""
FINAL_WINDOW_U = 1.0
ROUNDS = 2
"""Merge-and-place rounds at most; a placement can leave a boundary at contrast <= 1, and one
left after the last round is reported as it is. With the force jump keeping the sponge
contacts, a second round removes false boundaries without losing changes (small suite, F1
weighing machine / mousepad-sponge: 1 round 0.979 / 0.962, 2 rounds 0.990 / 0.962; before the
force jump 3 rounds had cost the mousepad-sponge 0.941 -> 0.913)."""
MIN_SEGMENT_U = 0.25
"""A segment spans at least this fraction of U of forgetting distance (and MIN_MOVING samples)."""


@dataclasses.dataclass(frozen=True)
class Refinement:
    """Final boundaries (sample index of each segment's first sample after the first) and why."""

    boundaries: NDArray[np.int64]
    """(B,) sorted; segment i spans boundaries[i-1] .. boundaries[i] (the first from 0)."""
    candidates: NDArray[np.int64]
    """(C,) every candidate considered, on-line and loose."""
    contrast: NDArray[np.float64]
    """(B,) ``contrast.boundary_contrast`` between the neighbours of each final boundary (> 1:
    different constraints)."""
    t_detected_s: NDArray[np.float64]
    """(B,) when the on-line test detected the change each boundary stands for; NaN where the
    boundary comes from a loose candidate the on-line test never confirmed."""


def loose_candidates(result: EstimationResult, threshold: float) -> NDArray[np.int64]:
    """kappa(k) at the first k of every stretch where e > threshold held over kappa(k)+1 .. k.

    With threshold 1 and no reset this is the paper's detection rule; e is the series of the
    on-line run, so after a missed change it compares with an estimate that still remembers
    the old constraint, which is what a looser test wants to catch.
    """
    e = result.e
    n = e.shape[0]
    kap = result.kappa
    bad = ~(e > threshold)  # NaN counts as not above
    idx = np.arange(n)
    last_bad = np.maximum.accumulate(np.where(bad, idx, -1))
    holds = (kap >= 0) & (last_bad <= kap)
    starts = np.flatnonzero(holds & ~np.concatenate(([False], holds[:-1])))
    return np.unique(kap[starts]).astype(np.int64)


class _Segments:
    """Factors of the current segments, kept as boundaries move and merge."""

    def __init__(
        self,
        result: EstimationResult,
        blocks: RowBlocks,
        bounds: list[int],
        cu0: NDArray[np.float64],
        scale_N: float,
    ) -> None:
        self.res = result
        self.scale_N = scale_N
        self.p0 = result.p_r_m[0]
        self.bounds = bounds
        self.blocks = blocks
        edges = [0, *bounds, result.n_samples]
        self.cu0 = cu0  # (N + 1,): cu0[k] = du[0] + ... + du[k-1]
        self.motion = [float(cu0[b] - cu0[a]) for a, b in itertools.pairwise(edges)]
        self.factors = [blocks.factor(a, b) for a, b in itertools.pairwise(edges)]
        self._estimates: list[BatchEstimate | None] = [None] * len(self.factors)
        self._known = [False] * len(self.factors)
        self._distances: list[float | None] = [None] * len(bounds)

    def estimate(self, i: int) -> BatchEstimate | None:
        if not self._known[i]:
            u, n = self.factors[i]
            prm = self.res.params
            t, p0 = self.res.period_s, self.p0
            self._estimates[i] = batch_estimate(u, n, period_s=t, p0_m=p0, a_param=prm.A, s0_N=prm.S0)
            self._known[i] = True
        return self._estimates[i]

    def distance(self, i: int) -> float:
        """``boundary_contrast`` across boundary i (between segments i and i+1)."""
        cached = self._distances[i]
        if cached is not None:
            return cached
        a, b = self.estimate(i), self.estimate(i + 1)
        if a is None or b is None:
            out = 0.0  # one side cannot be estimated: nothing tells them apart
        else:
            x = boundary_state(self.res.p_m, self.res.period_s, self.bounds[i])
            prm = self.res.params
            motion = (self.motion[i], self.motion[i + 1])
            out = boundary_contrast(a, b, prm.A, prm.Kv, motion, x, self.scale_N)
        self._distances[i] = out
        return out

    def move(self, i: int, b: int) -> None:
        """Move boundary i to sample b (between its neighbours)."""
        left = self.bounds[i - 1] if i > 0 else 0
        right = self.bounds[i + 1] if i + 1 < len(self.bounds) else self.res.n_samples
        self.bounds[i] = b
        for j, (k0, k1) in ((i, (left, b)), (i + 1, (b, right))):
            self.factors[j] = self.blocks.factor(k0, k1)
            self.motion[j] = float(self.cu0[k1] - self.cu0[k0])
            self._estimates[j] = None
            self._known[j] = False
        for j in (i - 1, i, i + 1):
            if 0 <= j < len(self._distances):
                self._distances[j] = None

    def remove(self, i: int) -> None:
        """Merge segments i and i+1 (drop boundary i)."""
        (u1, n1), (u2, n2) = self.factors[i], self.factors[i + 1]
        self.factors[i : i + 2] = [(merge(u1, u2), n1 + n2)]
        self.motion[i : i + 2] = [self.motion[i] + self.motion[i + 1]]
        self._estimates[i : i + 2] = [None]
        self._known[i : i + 2] = [False]
        del self.bounds[i]
        del self._distances[i]
        for j in (i - 1, i):  # the boundaries on either side of the merged segment
            if 0 <= j < len(self._distances):
                self._distances[j] = None


def _place(
    result: EstimationResult,
    blocks: RowBlocks,
    bounds: list[int],
    cu: NDArray[np.float64],
    extra: list[int] | None = None,
    window_u: float = 0.0,
    which: set[int] | None = None,
) -> list[int]:
    """Move each boundary (each of ``which`` if given) to the best two-model split near it,
    between its neighbours (one pass, in order)."""
    prm = result.params
    n = result.n_samples
    p0 = result.p_r_m[0]
    out = list(bounds)
    reach = (window_u or PLACE_WINDOW_U) * prm.U
    for i in range(len(out)) if which is None else sorted(which):
        left_edge = out[i - 1] if i > 0 else 0
        right_edge = out[i + 1] if i + 1 < len(out) else n
        b = out[i]
        lo = max(left_edge + 2 * MIN_MOVING + 2, int(np.searchsorted(cu, cu[b] - reach)))
        hi = min(right_edge - 2 * MIN_MOVING, int(np.searchsorted(cu, cu[b] + reach)))
        if hi <= lo:
            continue
        ul, nl = blocks.factor(left_edge, lo)
        ur, nr = blocks.factor(hi, right_edge)
        cost = placement_costs(ul, nl, ur, nr, result.p_m, result.f_N, result.du, p0, lo, hi, prm.S0**2)
        if np.all(np.isfinite(cost)):
            best = int(np.argmin(cost))
            out[i] = lo + best
            if extra is not None and SECOND_MINIMUM > 0:
                extra.extend(lo + j for j in _second_minima(cost, best, 2 * MIN_MOVING))
    return out


def _next_to_removed(before: list[int], after: list[int]) -> set[int]:
    """Indices into ``after`` of the boundaries next to one that ``before`` had and it lost."""
    removed = np.setdiff1d(np.asarray(before, np.int64), np.asarray(after, np.int64))
    at = np.searchsorted(np.asarray(after, np.int64), removed)
    return {int(j) for j in np.concatenate((at - 1, at)) if 0 <= j < len(after)}


def _second_minima(cost: NDArray[np.float64], best: int, half_width: int) -> list[int]:
    """Local minima (over +-half_width) other than ``best`` within SECOND_MINIMUM of the range."""
    depth = float(np.median(cost) - cost[best])
    if not depth > 0:
        return []
    near = np.flatnonzero(cost <= cost[best] + SECOND_MINIMUM * depth)
    near = near[np.abs(near - best) > half_width]
    if near.size == 0:
        return []
    # running minimum over +-half_width: a point is a local minimum if it equals it
    width = 2 * half_width + 1
    padded = np.pad(cost, half_width, constant_values=np.inf)
    window_min = np.lib.stride_tricks.sliding_window_view(padded, width).min(axis=1)
    return [int(j) for j in near if cost[j] == window_min[j]]


def _thin(bounds: NDArray[np.int64], cu: NDArray[np.float64], min_u: float, n: int) -> list[int]:
    """Drop boundaries closer than min_u of forgetting distance (or MIN_MOVING samples) to the
    previous kept one or to the log's ends."""
    kept: list[int] = []
    prev = 0
    for b in np.sort(bounds).tolist():
        if b - prev < 2 * MIN_MOVING or cu[b] - cu[prev] < min_u or b > n - 2 * MIN_MOVING:
            continue
        kept.append(int(b))
        prev = int(b)
    return kept


def _merge_weak(segs: _Segments) -> None:
    """Merge across boundaries with contrast <= MERGE_FACTOR, weakest first, until none is left."""
    while segs.bounds:
        dist = np.array([segs.distance(i) for i in range(len(segs.bounds))])
        weak = dist <= MERGE_FACTOR
        if not np.any(weak):
            return
        # merge the local minima among the weak ones, from the weakest, one per neighbourhood
        taken = np.zeros(len(dist), dtype=bool)
        remove = []
        for i in np.argsort(dist):
            if not weak[i]:
                break
            if taken[max(i - 1, 0) : i + 2].any():
                continue
            taken[i] = True
            remove.append(int(i))
        for i in sorted(remove, reverse=True):
            segs.remove(i)


def refine_boundaries(
    result: EstimationResult,
    extra_candidates: NDArray[np.int64] | None = None,
    *,
    blocks: RowBlocks | None = None,
) -> Refinement:
    """Final boundaries from the on-line run's detections and e series (see the module doc);
    ``extra_candidates`` (sample indices, e.g. another detector's) are considered too;
    ``blocks``: the log's RowBlocks if already built."""
    prm = result.params
    n = result.n_samples
    cu0 = np.concatenate(([0.0], np.cumsum(result.du)))
    cu = cu0[1:]  # cu[k] = du[0] + ... + du[k]
    online = result.detections.kappa.astype(np.int64)
    loose = loose_candidates(result, LOOSE_E) if LOOSE_E < 1.0 else np.zeros(0, np.int64)
    extra_c = np.zeros(0, np.int64) if extra_candidates is None else np.asarray(extra_candidates, np.int64)
    cand = np.unique(np.concatenate([online, loose, extra_c]))
    blocks = blocks or RowBlocks(result.p_m, result.f_N, result.du, result.p_r_m[0])
    scale = force_scale(result.f_N)
    bounds = _thin(cand, cu, MIN_SEGMENT_U * prm.U, n)
    extra: list[int] = []
    bounds = _place(result, blocks, bounds, cu, extra)
    bounds = _thin(np.asarray(bounds + extra, dtype=np.int64), cu, MIN_SEGMENT_U * prm.U, n)
    segs = _Segments(result, blocks, bounds, cu0, scale)
    for round_ in range(int(ROUNDS)):  # merge, place again, until every boundary left is a change
        before = list(segs.bounds)
        _merge_weak(segs)
        # after the first round only the neighbours of a merge have anything new to be placed by
        which = None if round_ == 0 else _next_to_removed(before, segs.bounds)
        placed = _place(result, blocks, segs.bounds, cu, window_u=FINAL_WINDOW_U, which=which)
        final = _thin(np.asarray(placed, dtype=np.int64), cu, MIN_SEGMENT_U * prm.U, n)
        if which is not None and len(final) == len(segs.bounds):
            for i in which:
                if final[i] != segs.bounds[i]:
                    segs.move(i, final[i])
        else:
            segs = _Segments(result, blocks, final, cu0, scale)
        contrast = np.array([segs.distance(i) for i in range(len(final))])
        if not np.any(contrast <= MERGE_FACTOR):
            break
    bounds_arr = np.asarray(segs.bounds, dtype=np.int64)
    return Refinement(bounds_arr, cand.astype(np.int64), contrast, _detected(result, bounds_arr, cu))


def _detected(
    result: EstimationResult, bounds: NDArray[np.int64], cu: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Time of the on-line detection whose change instant lies nearest each boundary, within
    one U-window of forgetting distance; NaN if none does."""
    det = result.detections
    out = np.full(bounds.shape[0], np.nan)
    if len(det) == 0:
        return out
    for i, b in enumerate(bounds.tolist()):
        gap = np.abs(cu[det.kappa] - cu[b])
        j = int(np.argmin(gap))
        if gap[j] <= result.params.U:
            out[i] = det.t_detected_s[j]
    return out
