"""How right a segmentation is against known change instants: precision, recall, F1, delay.

A boundary is a true positive when it lies within ``tolerance_s`` of a true change not already
matched (nearest pairs first); an unmatched boundary within ``tolerance_s`` of a neutral event
(a stick/slip switch) counts neither for nor against; any other boundary is a false positive,
any unmatched true change a miss.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterable, Sequence

import numpy as np
from numpy.typing import ArrayLike

__all__ = ["TOLERANCE_S", "Matching", "Score", "match_boundaries", "score_boundaries", "total"]

TOLERANCE_S = 0.15


@dataclasses.dataclass(frozen=True)
class Score:
    """Counts of one or more logs, and the signed placement error of each match [s]."""

    true_positives: int
    false_positives: int
    misses: int
    neutral: int
    """Boundaries near a stick/slip switch (neither for nor against)."""
    offsets_s: tuple[float, ...]
    """placed - true of each matched boundary [s], in time order."""

    @property
    def precision(self) -> float:
        found = self.true_positives + self.false_positives
        return self.true_positives / found if found else 1.0

    @property
    def recall(self) -> float:
        real = self.true_positives + self.misses
        return self.true_positives / real if real else 1.0

    @property
    def f1(self) -> float:
        p, r = self.precision, self.recall
        return 2 * p * r / (p + r) if p + r else 0.0

    @property
    def median_abs_offset_s(self) -> float:
        return float(np.median(np.abs(self.offsets_s))) if self.offsets_s else float("nan")


@dataclasses.dataclass(frozen=True)
class Matching:
    """What each boundary and each true change of one log became (``match_boundaries``)."""

    boundary_kind: tuple[str, ...]
    """Per boundary, in the order given: "tp", "neutral" (near a stick/slip switch) or "fp"."""
    matched_change: tuple[int, ...]
    """Per boundary, the index of the true change it matched (-1: none)."""
    missed: tuple[int, ...]
    """Indices of the true changes no boundary matched."""


def match_boundaries(
    boundaries_s: ArrayLike,
    changes_s: ArrayLike,
    neutral_s: ArrayLike = (),
    *,
    tolerance_s: float = TOLERANCE_S,
) -> Matching:
    """The matching ``score_boundaries`` counts: nearest (boundary, change) pairs within
    ``tolerance_s`` first, each used once; an unmatched boundary within ``tolerance_s`` of a
    neutral event is neutral, any other a false positive."""
    b = np.asarray(boundaries_s, dtype=np.float64).ravel()
    c = np.asarray(changes_s, dtype=np.float64).ravel()
    neutral = np.asarray(neutral_s, dtype=np.float64).ravel()
    pairs = sorted(
        (abs(float(bi) - float(cj)), i, j)
        for i, bi in enumerate(b)
        for j, cj in enumerate(c)
        if abs(bi - cj) <= tolerance_s
    )
    match = [-1] * b.size
    used_c: set[int] = set()
    for _, i, j in pairs:
        if match[i] >= 0 or j in used_c:
            continue
        match[i] = j
        used_c.add(j)
    kinds = []
    for i, t in enumerate(b.tolist()):
        if match[i] >= 0:
            kinds.append("tp")
        elif neutral.size and float(np.min(np.abs(neutral - t))) <= tolerance_s:
            kinds.append("neutral")
        else:
            kinds.append("fp")
    missed = tuple(j for j in range(c.size) if j not in used_c)
    return Matching(tuple(kinds), tuple(match), missed)


def score_boundaries(
    boundaries_s: ArrayLike,
    changes_s: ArrayLike,
    neutral_s: ArrayLike = (),
    *,
    tolerance_s: float = TOLERANCE_S,
) -> Score:
    """Score boundary times (B,) [s] against true change times (C,) [s] and neutral events [s]."""
    b = np.sort(np.asarray(boundaries_s, dtype=np.float64).ravel())
    c = np.sort(np.asarray(changes_s, dtype=np.float64).ravel())
    m = match_boundaries(b, c, neutral_s, tolerance_s=tolerance_s)
    matched = sorted((float(b[i]), j) for i, j in enumerate(m.matched_change) if j >= 0)
    return Score(
        true_positives=m.boundary_kind.count("tp"),
        false_positives=m.boundary_kind.count("fp"),
        misses=len(m.missed),
        neutral=m.boundary_kind.count("neutral"),
        offsets_s=tuple(t - float(c[j]) for t, j in matched),
    )


def total(scores: Iterable[Score]) -> Score:
    """The pooled score of several logs."""
    items: Sequence[Score] = list(scores)
    return Score(
        true_positives=sum(s.true_positives for s in items),
        false_positives=sum(s.false_positives for s in items),
        misses=sum(s.misses for s in items),
        neutral=sum(s.neutral for s in items),
        offsets_s=tuple(o for s in items for o in s.offsets_s),
    )
