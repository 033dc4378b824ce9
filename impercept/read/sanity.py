"""Faults in a recording that are not results: a force sensor that has flat-lined."""

from __future__ import annotations

import numpy as np

from impercept.errors import InputError
from impercept.read.records import Recording

__all__ = ["FLAT_WARN_S", "check_force_alive"]

FLAT_WARN_S = 2.0
"""A force repeated exactly for longer than this is reported: real sensors always show noise."""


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
    # longest run of exactly repeated samples
    padded = np.concatenate(([False], same, [False]))
    edges = np.flatnonzero(np.diff(padded.astype(np.int8)))
    starts, ends = edges[::2], edges[1::2]
    lengths = ends - starts
    if lengths.size == 0:
        return []
    i = int(np.argmax(lengths))
    run_s = float(lengths[i]) * rec.period_s
    if run_s <= FLAT_WARN_S:
        return []
    k0 = int(starts[i])
    return [
        f"{rec.source}: the force repeats exactly for {run_s:.2f} s from t = {rec.time_s[k0]:.3f} s "
        f"({100 * lengths[i] / rec.n_samples:.0f}% of the log): the sensor may be flat-lined there"
    ]
