"""Contact edges of the real wiping demonstrations from the force alone, independent of the estimator.

As tests/test_real_demos.py: in contact where fz is more than PUSH_N below its lifted-off value
(the tool pushes down: fz < 0); here for several contacts per log. The lifted-off value is the
larger of the medians of fz over the first and the last 0.5 s with a live sensor (a log may end,
or its live part begin, in contact); samples in contact separated by less than GAP_S belong to
one contact (a stroke that briefly eases off); the contact runs from its first to its last such
sample. Logs whose sensor holds its value over most samples (sample-and-hold) or never changes
are not live and have no edges.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from impercept.read.records import Recording

__all__ = ["GAP_S", "HELD_FRACTION", "PUSH_N", "contacts_s", "edges_s", "is_live", "live_from_s"]

PUSH_N = 8.0
GAP_S = 2.0
HELD_FRACTION = 0.5
WINDOW_S = 0.5


def live_from_s(rec: Recording) -> float:
    """When the force first changes (rim-4's sensor repeats one value for its first 3.9 s)."""
    moved = np.flatnonzero(np.any(rec.f_N[1:] != rec.f_N[:-1], axis=1))
    return float(rec.time_s[moved[0] + 1]) if moved.size else float(rec.time_s[-1])


def is_live(rec: Recording) -> bool:
    """False where the force repeats its previous sample in more than HELD_FRACTION of samples."""
    held = np.all(rec.f_N[1:] == rec.f_N[:-1], axis=1)
    return bool(np.mean(held) <= HELD_FRACTION)


def contacts_s(rec: Recording) -> list[tuple[float, float]]:
    """(first, last) contact instant [s] of each contact, in time order."""
    t = rec.time_s
    fz = rec.f_N[:, 2]
    live = t >= live_from_s(rec)
    w = max(1, int(WINDOW_S / rec.period_s))
    fz_live = fz[live]
    free = max(float(np.median(fz_live[:w])), float(np.median(fz_live[-w:])))
    idx = np.flatnonzero(live & (fz < free - PUSH_N))
    if idx.size == 0:
        return []
    out: list[tuple[float, float]] = []
    start = prev = int(idx[0])
    for k in idx[1:].tolist():
        if t[k] - t[prev] > GAP_S:
            out.append((float(t[start]), float(t[prev])))
            start = k
        prev = k
    out.append((float(t[start]), float(t[prev])))
    return out


def edges_s(rec: Recording) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(onsets, releases) [s] that lie strictly inside the live part of the log (a contact under
    way when the sensor comes alive, or still on at the log's end, has no edge there)."""
    live0, t_end = live_from_s(rec), float(rec.time_s[-1])
    on, off = [], []
    for a, b in contacts_s(rec):
        if a > live0 + rec.period_s:
            on.append(a)
        if b < t_end - rec.period_s:
            off.append(b)
    return np.array(on), np.array(off)
