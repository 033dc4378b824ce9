"""The project's force-derived contact edges of the shared real wiping demonstrations: the one
ruler that bench/bench_real_demos.py, bench/bench_phases.py and tests/test_real_demos.py use.

Independent of the estimator: the tool is in contact where fz is more than PUSH_N below its
lifted-off value (pushing down shows as fz < 0): the larger of the medians of fz over the log's
first and last WINDOW_S, since a log may begin or end in contact but the tool is lifted off at
one of its ends at least (ruler "lifted end");
runs of contact closer than MERGE_GAP_S are one contact, contacts shorter than MIN_CONTACT_S are
dropped; each contact has an onset (its first sample) and a release (its last). An edge at or
before the instant the sensor comes alive (wiping-rim-4 repeats one value for its first 3.9 s)
is not counted, nor is the "release" of a contact still on at the log's last sample. The live
demonstrations (DEMOS) are the six whose sensor is neither flat-lined
(fender-2) nor sample-and-hold over 90% of samples (fender-1, rim-5).

Ruler "last 0.5 s" is the rule as it stood until 2026-12-15: the lifted-off value from the last
WINDOW_S only. wiping-rim-6 ends in contact (z 0.387 m, at the rim's height, fz -12.2 N over its
last 0.5 s against +0.2 N over its first), so by that rule its "contacts" are wherever the push
exceeds about 20 N. The benches print both rulers' totals side by side.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from impercept.read.records import Recording

__all__ = [
    "DATA",
    "DEMOS",
    "MERGE_GAP_S",
    "MIN_CONTACT_S",
    "PUSH_N",
    "RULERS",
    "TOLERANCE_S",
    "WINDOW_S",
    "contacts",
    "contacts_of",
    "counted_edges",
    "lifted_off_fz",
    "live_from_s",
]

DEMOS = ("fender-3", "rim-1", "rim-2", "rim-3", "rim-4", "rim-6")
DATA = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "real-demos"
PUSH_N = 8.0
MERGE_GAP_S = 1.0
MIN_CONTACT_S = 0.5
WINDOW_S = 0.5
TOLERANCE_S = 0.5
RULERS = ("lifted end", "last 0.5 s")
"""The lifted-off value from the larger median of both ends (the ruler), or from the last end only."""
"""An edge counts as found when a boundary (phase edge) lies within this of it."""


def contacts(rec: Recording, ruler: str = RULERS[0]) -> list[tuple[float, float]]:
    """(onset, release) [s] of each contact, from the force (module doc)."""
    return contacts_of(rec.time_s, rec.f_N[:, 2], rec.period_s, ruler)


def lifted_off_fz(fz: NDArray[np.float64], period_s: float, ruler: str = RULERS[0]) -> float:
    """fz [N] with the tool lifted off, by ``ruler`` (one of RULERS)."""
    w = max(1, int(WINDOW_S / period_s))
    last = float(np.median(fz[-w:]))
    if ruler == RULERS[1]:
        return last
    if ruler != RULERS[0]:
        raise ValueError(f"ruler {ruler!r} is not one of {RULERS}")
    return max(float(np.median(fz[:w])), last)


def contacts_of(
    t: NDArray[np.float64], fz: NDArray[np.float64], period_s: float, ruler: str = RULERS[0]
) -> list[tuple[float, float]]:
    """The same from time [s] and fz [N] (for a simulated demonstration's noiseless force)."""
    free = lifted_off_fz(fz, period_s, ruler)
    inside = fz < free - PUSH_N
    edges = np.flatnonzero(np.diff(inside.astype(np.int8))) + 1
    starts = [0, *edges.tolist()] if inside[0] else edges.tolist()
    runs = []
    for s in starts:
        if not inside[s]:
            continue
        e = s
        while e + 1 < len(inside) and inside[e + 1]:
            e += 1
        runs.append([float(t[s]), float(t[e])])
    merged: list[list[float]] = []
    for r in runs:
        if merged and r[0] - merged[-1][1] < MERGE_GAP_S:
            merged[-1][1] = r[1]
        else:
            merged.append(r)
    return [(a, b) for a, b in merged if b - a >= MIN_CONTACT_S]


def live_from_s(rec: Recording) -> float:
    """When the force first changes."""
    moved = np.flatnonzero(np.any(rec.f_N[1:] != rec.f_N[:-1], axis=1))
    return float(rec.time_s[moved[0] + 1])


def counted_edges(rec: Recording, ruler: str = RULERS[0]) -> tuple[list[float], list[float]]:
    """(onsets, releases) [s] of the contacts that are counted: those after the sensor comes alive."""
    live, end = live_from_s(rec), float(rec.time_s[-1]) - rec.period_s
    cs = contacts(rec, ruler)
    return [a for a, _ in cs if a > live], [b for _, b in cs if live < b < end]
