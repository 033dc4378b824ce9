"""The final segments cut at the contact phases' edges: a contact's onset and release are
constraint changes by definition, so no final segment straddles one.

The phases (segment/phases.py) are found from the refined segments; each contact phase's first
sample and its last are then boundaries: the nearest boundary within
``RefineParams.PHASE_SNAP_S`` of an edge moves onto it (each boundary serves one edge), and an
edge with none that near becomes a boundary of its own. The pieces' batch estimates are refitted
with the same functions as every segment (segment/table.segments_from_boundaries); a moved
boundary keeps its on-line detection instant (as a boundary the refinement places does), an
added one has none (NaN). The phases of the
cut segments are found again and cut again (at most ``RefineParams.PHASE_ROUNDS`` times): their
edges may move by a few samples once the segments beside them change (the phases read the
segments' median forces).

With ``RefineParams.PHASE_MERGE`` (the default), the boundaries inside each contact (between two
of its segments, its edges excepted) are then judged again by the refinement's own merge test
(segment/refine.merge_within: contrast, stiffness ratio where on, on-line boundaries the data
cannot judge kept), with the stiffness contrast along the contact frame (refine.contact_frame:
the two sides' normals and two tangents) instead of the fits' principal directions: a wiping
stroke turning changes how friction couples the push to a tangent (K_tn), which tilts the
principal directions but leaves n^T K n and t^T K t alone, while a surface turning soft or a
sponge met sideways changes one of them. A boundary the refinement placed a few tenths of a
second from an edge, on the contact's side, leaves a sliver between it and the edge; the sliver
is merged with the contact's next segment when the test cannot tell them apart. Where one
Coulomb law explains both sides' tangential force (``RefineParams.SLIDE_MERGE``, segment/sliding.py:
wiping strokes, a raster's reversals) the boundary is judged along the contact's normals alone.
The merged segments are cut again (their phases' edges may move).

The phases read nothing of a segment but its sample range, so the rounds work on boundaries
alone (``phase_cut_boundaries``) and the segment table is estimated once, from the last ones;
what a round computes about a range is kept for the next (``_Pieces``, phases.ForceMemo, and
the refinement's refine.RangeMemo for the merge): the same numbers as computing them again.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from impercept.estimate.result import EstimationResult
from impercept.params import PhaseParams
from impercept.read.levels import force_noise
from impercept.segment.factor import RowBlocks
from impercept.segment.medians import median_columns
from impercept.segment.phases import ForceMemo, contact_pieces
from impercept.segment.refine import RangeMemo, merge_within

__all__ = ["inside_contacts", "phase_cut_boundaries", "phase_edges", "snap_edges"]


def phase_edges(pieces: Sequence[tuple[int, int, bool]], n_samples: int) -> list[int]:
    """Sample indices where a contact (first, last, is contact) begins (its first sample) and
    ends (its last sample), inside the log (an edge at the log's first or last sample is no
    change)."""
    out = []
    for a, b, is_contact in pieces:
        if not is_contact:
            continue
        if a > 0:
            out.append(a)
        if b < n_samples - 1:
            out.append(b)
    return sorted(set(out))


def snap_edges(
    boundaries: NDArray[np.int64], edges: list[int], snap: int
) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """(new boundaries, for each the index of the old boundary it is, moved or not, or -1 where
    it was added): each edge takes the nearest old boundary within ``snap`` samples not yet
    taken (nearest pairs first), or is added; the rest stay. Sorted, unique."""
    old = [int(b) for b in boundaries]
    values = np.asarray(old, dtype=np.int64)
    order = np.argsort(values, kind="stable")
    ranked = values[order]
    near = []  # (distance, boundary, edge) within snap: each edge's boundaries are a range of ranked
    for j, e in enumerate(edges):
        lo = int(np.searchsorted(ranked, e - snap, side="left"))
        hi = int(np.searchsorted(ranked, e + snap, side="right"))
        near += [(abs(old[i] - e), i, j) for i in order[lo:hi].tolist()]
    pairs = sorted(near)
    taken_b: set[int] = set()
    taken_e: set[int] = set()
    moved: dict[int, int] = {}
    for _, i, j in pairs:
        if i in taken_b or j in taken_e:
            continue
        taken_b.add(i)
        taken_e.add(j)
        moved[i] = edges[j]
    source = {moved.get(i, b): i for i, b in enumerate(old)}
    for j, e in enumerate(edges):
        if j not in taken_e:
            source.setdefault(e, -1)
    new = sorted(source)
    return np.asarray(new, dtype=np.int64), np.array([source[b] for b in new], dtype=np.int64)


class _Pieces:
    """``contact_pieces`` of the segments between one log's boundaries, kept by the boundaries
    (the segments' sample ranges, all it reads of them), with the medians of the ranges in a
    ForceMemo: a round that leaves most segments alone, or the same boundaries asked again,
    costs no recomputation (the same numbers as computing them again)."""

    def __init__(self, result: EstimationResult, noise: NDArray[np.float64]) -> None:
        self.time_s, self.f_N, self.noise = result.time_s, result.f_N, noise
        self.n = result.n_samples
        self.prm: PhaseParams = result.params.phases
        self.memo = ForceMemo(result.f_N)
        self._pieces: dict[tuple[int, ...], list[tuple[int, int, bool]]] = {}

    def of(self, boundaries: NDArray[np.int64]) -> list[tuple[int, int, bool]]:
        """The phases' sample ranges (first, last, is contact) of the segments between
        ``boundaries`` (as segments_from_boundaries cuts them)."""
        key = tuple(int(b) for b in boundaries)
        got = self._pieces.get(key)
        if got is None:
            spans = [_Span(a, b) for a, b in zip((0, *key), (*key, self.n - 1), strict=True)]
            got = contact_pieces(self.time_s, self.f_N, spans, self.noise, self.prm, memo=self.memo)[0]
            self._pieces[key] = got
        return list(got)


class _Span(NamedTuple):
    """A segment's samples k_start .. k_end (inclusive), all contact_pieces reads of it."""

    k_start: int
    k_end: int


def phase_cut_boundaries(
    result: EstimationResult,
    boundaries: NDArray[np.int64],
    t_detected_s: NDArray[np.float64],
    *,
    blocks: RowBlocks | None = None,
    memo: RangeMemo | None = None,
) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
    """The final segments' boundaries and detection instants: ``boundaries`` (detected on-line
    at ``t_detected_s``) cut at the phases' edges (module doc); segment_log estimates the table
    from them. The phases read the segments' sample ranges alone, so no segment is estimated
    before the last cut.
    ``memo``: the refinement's RangeMemo of this log (its blocks the ones used), if kept."""
    phases = _Pieces(result, force_noise(result.f_N, median_columns))  # np.median's numbers
    boundaries, t_detected_s = _cut_rounds(result, boundaries, t_detected_s, phases)
    if not result.params.refinement.PHASE_MERGE:
        return boundaries, t_detected_s
    inside = inside_contacts(boundaries, phases.of(boundaries))
    if not inside:
        return boundaries, t_detected_s
    if memo is not None:
        blocks = memo.blocks
    blocks = blocks or RowBlocks(result.p_m, result.f_N, result.du, result.p_r_m[0])
    merged = merge_within(result, boundaries, inside, blocks=blocks, along_frame=True, memo=memo)
    if merged.size == boundaries.size:
        return boundaries, t_detected_s
    t_det = np.asarray(t_detected_s, dtype=np.float64)[np.searchsorted(boundaries, merged)]
    return _cut_rounds(result, merged, t_det, phases)


def inside_contacts(boundaries: NDArray[np.int64], pieces: Sequence[tuple[int, int, bool]]) -> frozenset[int]:
    """The boundaries strictly inside a contact piece (first, last, is contact): between two of
    its segments, not at its edges (its first sample, and its last, where ``phase_edges`` puts
    the release's boundary)."""
    b = np.asarray(boundaries, dtype=np.int64)
    out: set[int] = set()
    for first, last, is_contact in pieces:
        if is_contact:
            out.update(int(x) for x in b[(b > first) & (b < last)])
    return frozenset(out)


def _cut_rounds(
    result: EstimationResult,
    boundaries: NDArray[np.int64],
    t_detected_s: NDArray[np.float64],
    phases: _Pieces,
) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
    """Cut rounds (``_cut_once``) until every edge is a boundary, at most PHASE_ROUNDS."""
    boundaries = np.asarray(boundaries, dtype=np.int64)
    t_detected_s = np.asarray(t_detected_s, dtype=np.float64)
    for _ in range(int(result.params.refinement.PHASE_ROUNDS)):  # the cut segments' phases may move a little
        cut = _cut_once(result, boundaries, t_detected_s, phases)
        if cut is None:
            break
        boundaries, t_detected_s = cut
    return boundaries, t_detected_s


def _cut_once(
    result: EstimationResult,
    boundaries: NDArray[np.int64],
    t_detected_s: NDArray[np.float64],
    phases: _Pieces,
) -> tuple[NDArray[np.int64], NDArray[np.float64]] | None:
    """One round: the boundaries and detection instants cut at the phases' edges; None where
    every edge is a boundary already."""
    prm = result.params
    edges = phase_edges(phases.of(boundaries), result.n_samples)
    snap = max(0, round(prm.refinement.PHASE_SNAP_S / result.period_s))
    new, source = snap_edges(boundaries, edges, snap)
    if not edges or np.array_equal(new, boundaries):
        return None
    t_det = np.array([t_detected_s[i] if i >= 0 else np.nan for i in source.tolist()])
    return new, t_det
