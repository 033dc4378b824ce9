"""Faults in a recording that are not results: a force sensor that has flat-lined or sticks."""

from __future__ import annotations

import numpy as np

from impercept.errors import InputError
from impercept.records import Recording

__all__ = ["FLAT_WARN_S", "STUCK_MIN_S", "STUCK_WARN_SHARE", "check_force_alive"]

FLAT_WARN_S = 2.0
"""A force repeated exactly for longer than this is reported: real sensors always show noise."""
STUCK_MIN_S = 0.25
"""Stretches of exactly repeated force at least this long count towards the stuck share."""
STUCK_WARN_SHARE = 0.1
"""... and are reported, even when none is longer than FLAT_WARN_S, once they cover this share
of the log (a sensor that only updates now and then: sample-and-hold data)."""


def check_force_alive(rec: Recording) -> list[str]:
    """Refuse a log whose force never changes; warn about long stretches of repeated force."""
    f = rec.f_N
    same = np.all(f[1:] == f[:-1], axis=1)
    if same.all():
        fx, fy, fz = f[0].tolist()
        raise InputError(
            f"{rec.source}: the force never changes (fx, fy, fz = {fx:.6g}, {fy:.6g}, {fz:.6g} N in "
            f"all {rec.n_samples} samples): the sensor is flat-lined or disconnected; "
            "no impedance can be estimated"
        )
    # runs of exactly repeated samples: a run of L repeats spans L + 1 samples
    padded = np.concatenate(([False], same, [False]))
    edges = np.flatnonzero(np.diff(padded.astype(np.int8)))
    starts, ends = edges[::2], edges[1::2]
    lengths = ends - starts
    if lengths.size == 0:
        return []
    stuck = lengths[lengths * rec.period_s >= STUCK_MIN_S]
    share = float(stuck.sum()) / rec.n_samples
    i = int(np.argmax(lengths))
    run_s = float(lengths[i]) * rec.period_s
    if run_s <= FLAT_WARN_S and share < STUCK_WARN_SHARE:
        return []
    k0 = int(starts[i])
    message = (
        f"{rec.source}: the force repeats exactly for {run_s:.2f} s from t = {rec.time_s[k0]:.3f} s "
        f"({100 * lengths[i] / rec.n_samples:.0f}% of the log)"
    )
    if stuck.size > 1:
        message += (
            f", and in {stuck.size} stretches of {STUCK_MIN_S:g} s or more, "
            f"{100 * share:.0f}% of the log in all: "
            "the sensor may be stuck or only updating now and then; boundaries where those stretches "
            "begin or end are the sensor's, not the environment's"
        )
    else:
        message += ": the sensor may be stuck there; a boundary where that stretch ends is the sensor's"
    return [message]
