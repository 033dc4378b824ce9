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

__all__ = ["TOLERANCE_S", "Score", "score_boundaries", "total"]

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
    """placed - true of each matched boundary [s]."""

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
    neutral = np.asarray(neutral_s, dtype=np.float64).ravel()
    pairs = sorted(
        (abs(float(bi) - float(cj)), i, j)
        for i, bi in enumerate(b)
        for j, cj in enumerate(c)
        if abs(bi - cj) <= tolerance_s
    )
    used_b: set[int] = set()
    used_c: set[int] = set()
    offsets = []
    for _, i, j in pairs:
        if i in used_b or j in used_c:
            continue
        used_b.add(i)
        used_c.add(j)
        offsets.append(float(b[i] - c[j]))
    rest = [float(b[i]) for i in range(b.size) if i not in used_b]
    near_neutral = sum(1 for t in rest if neutral.size and np.min(np.abs(neutral - t)) <= tolerance_s)
    return Score(
        true_positives=len(used_b),
        false_positives=len(rest) - near_neutral,
        misses=c.size - len(used_c),
        neutral=near_neutral,
        offsets_s=tuple(offsets),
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
