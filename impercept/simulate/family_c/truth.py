"""Family C's truth: contact levels from the simulated contact forces, the minimum dwell, and
the changes in the conventions of family B (SimulatedLog.changes).

A contact is active in a step where its force is positive: the LCP's normal impulse for the
rigid contacts (plate top, stop, pad), the sponge's force for the sponge. A change of the set
of active contacts lasting less than MIN_DWELL_S is no change (it takes the level before it).
Stick-slip: the tip's tangential speed crosses SLIP_M_PER_S while on the plate or pad (with the
same dwell rule); such switches count neither way in the scores.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from impercept.simulate.family_c import stepping as stp
from impercept.simulate.log import Change

__all__ = ["MIN_DWELL_S", "SLIP_M_PER_S", "contact_levels", "debounce", "truth_changes"]

MIN_DWELL_S = 0.02
SLIP_M_PER_S = 2e-3
EVENTS = {
    "weighing-machine": {(0, 1): "touch the plate", (1, 2): "bottom out", (2, 1): "leave the stop",
                         (1, 0): "lift off", (0, 2): "touch the plate bottomed", (2, 0): "lift off the stop"},
    "mousepad-sponge": {(0, 1): "touch the pad", (1, 2): "meet the sponge", (2, 1): "leave the sponge",
                        (1, 0): "lift off", (0, 2): "touch the sponge", (2, 0): "lift off the sponge"},
}  # fmt: skip
"""The truth's event name of each change of contact level (family B's names)."""


def contact_levels(state: NDArray[np.float64]) -> NDArray[np.int64]:
    """Level per step: weighing 0 free, 1 on the spring, 2 bottomed on the stop; mousepad 0 free,
    1 on the pad, 2 against the sponge (on the pad or not)."""
    first = state[:, stp.SURFACE_N] > 0.0
    second = state[:, stp.SECOND_N] > 0.0
    return np.where(second, 2, np.where(first, 1, 0)).astype(np.int64)


def debounce(level: NDArray[np.int64], dt: float) -> NDArray[np.int64]:
    """Runs shorter than MIN_DWELL_S (except the last) take the level before them."""
    out = level.copy()
    edges = np.flatnonzero(out[1:] != out[:-1]) + 1
    starts = np.concatenate(([0], edges))
    ends = np.concatenate((edges, [out.size]))
    for a, b in zip(starts[1:], ends[1:], strict=True):
        if (b - a) * dt < MIN_DWELL_S and b < out.size:
            out[a:b] = out[a - 1]
    return out


def truth_changes(
    family: str, time_s: NDArray[np.float64], level: NDArray[np.int64], slipping: NDArray[np.bool_]
) -> tuple[NDArray[np.str_], list[Change]]:
    """(phase letter per sample, changes in time order) from the debounced level and slipping
    flag at the samples: a new letter at the first sample of each new level."""
    n = time_s.size
    letters = np.empty(n, dtype="<U1")
    changes: list[Change] = []
    letter = 0
    for k in range(n):
        if k > 0 and level[k] != level[k - 1]:
            letter += 1
            pair = (int(level[k - 1]), int(level[k]))
            event = EVENTS[family].get(pair, f"level {pair[0]} -> {pair[1]}")
            changes.append(Change(float(time_s[k]), event, chr(64 + letter), chr(65 + letter)))
        letters[k] = chr(65 + letter)
    for k in (np.flatnonzero(slipping[1:] != slipping[:-1]) + 1).tolist():
        ph = str(letters[k])
        event = "slip" if slipping[k] else "stick"
        changes.append(Change(float(time_s[k]), event, ph, ph, kind="stick-slip"))
    changes.sort(key=lambda c: c.t_s)
    return letters, changes
