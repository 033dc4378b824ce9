"""The final segments cut at the contact phases' edges: a contact's onset and release are
constraint changes by definition, so no final segment straddles one.

The phases (segment/phases.py) are found from the refined segments; each contact phase's first
sample and its last are then boundaries: the nearest boundary within
``RefineParams.PHASE_SNAP_S`` of an edge moves onto it (each boundary serves one edge), and an
edge with none that near becomes a boundary of its own. The pieces' batch estimates are refitted
with the same functions as every segment (segment/table.segments_from_boundaries); a moved or
added boundary has no on-line detection instant (NaN) unless it kept its own. The phases of the
cut segments are found again and cut again (at most ROUNDS times): their edges may move by a few
samples once the segments beside them are refitted.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from impercept.estimate.result import EstimationResult
from impercept.read.levels import force_noise
from impercept.segment.factor import RowBlocks
from impercept.segment.phases import Phase, find_phases
from impercept.segment.table import Segment, segments_from_boundaries

__all__ = ["ROUNDS", "cut_at_phases", "phase_edges", "snap_edges"]

ROUNDS = 3
"""Cut rounds at most: the phases of the cut segments are found again, and their edges cut."""


def phase_edges(phases: tuple[Phase, ...], n_samples: int) -> list[int]:
    """Sample indices where a contact begins (its first sample) and ends (its last sample),
    inside the log (an edge at the log's first or last sample is no change)."""
    out = []
    for p in phases:
        if not p.is_contact:
            continue
        if p.k_start > 0:
            out.append(p.k_start)
        if p.k_end < n_samples - 1:
            out.append(p.k_end)
    return sorted(set(out))


def snap_edges(
    boundaries: NDArray[np.int64], edges: list[int], snap: int
) -> tuple[NDArray[np.int64], NDArray[np.bool_]]:
    """(new boundaries, whether each is one of the old ones unmoved): each edge takes the
    nearest old boundary within ``snap`` samples not yet taken (nearest pairs first), or is
    added; the rest stay. Sorted, unique."""
    old = [int(b) for b in boundaries]
    near = [(abs(b - e), i, j) for i, b in enumerate(old) for j, e in enumerate(edges)]
    pairs = sorted(x for x in near if x[0] <= snap)
    taken_b: set[int] = set()
    taken_e: set[int] = set()
    moved: dict[int, int] = {}
    for _, i, j in pairs:
        if i in taken_b or j in taken_e:
            continue
        taken_b.add(i)
        taken_e.add(j)
        moved[i] = edges[j]
    kept = {old[i] for i in range(len(old)) if i not in moved or moved[i] == old[i]}
    added = [e for j, e in enumerate(edges) if j not in taken_e]
    new = sorted({*(moved.get(i, b) for i, b in enumerate(old)), *added})
    return np.asarray(new, dtype=np.int64), np.array([b in kept for b in new], dtype=bool)


def cut_at_phases(
    result: EstimationResult,
    segments: tuple[Segment, ...],
    boundaries: NDArray[np.int64],
    t_detected_s: NDArray[np.float64],
    *,
    blocks: RowBlocks | None = None,
) -> tuple[Segment, ...]:
    """``segments`` (cut at ``boundaries``, detected on-line at ``t_detected_s``) cut again at
    their contact phases' edges (module doc); unchanged where every edge is a boundary already."""
    for _ in range(ROUNDS):  # the phases of the cut segments may move their edges a little
        cut = _cut_once(result, segments, boundaries, t_detected_s, blocks)
        if cut is None:
            break
        segments, boundaries, t_detected_s = cut
    return segments


def _cut_once(
    result: EstimationResult,
    segments: tuple[Segment, ...],
    boundaries: NDArray[np.int64],
    t_detected_s: NDArray[np.float64],
    blocks: RowBlocks | None,
) -> tuple[tuple[Segment, ...], NDArray[np.int64], NDArray[np.float64]] | None:
    """One round: the segments, boundaries and detection instants cut at the phases' edges;
    None where every edge is a boundary already."""
    prm = result.params
    phases = find_phases(result.time_s, result.f_N, segments, force_noise(result.f_N), kv=prm.Kv,
                         a_param=prm.A)  # fmt: skip
    edges = phase_edges(phases, result.n_samples)
    snap = max(0, round(prm.refinement.PHASE_SNAP_S / result.period_s))
    new, unmoved = snap_edges(boundaries, edges, snap)
    if not edges or np.array_equal(new, np.asarray(boundaries, dtype=np.int64)):
        return None
    at = np.asarray(t_detected_s, dtype=np.float64)
    detected = {int(b): float(t) for b, t in zip(boundaries, at, strict=True)}
    pairs = zip(new, unmoved, strict=True)
    t_det = np.array([detected.get(int(b), np.nan) if keep else np.nan for b, keep in pairs])
    return segments_from_boundaries(result, new, t_det, blocks=blocks), new, t_det
