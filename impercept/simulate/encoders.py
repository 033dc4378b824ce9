"""Positions as the paper's encoders resolve them: through the Mini-Robot's joints.

The true tip path goes through the closed-form inverse kinematics, each joint angle is rounded
to whole counts (500 P/R x4 through 1:8 gears: 16000 per revolution, 0.39 mrad, about 0.1 mm at
the tip), and the forward kinematics gives the recorded position. Every format written from the
log (Cartesian or counts) then holds the same recording.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from numpy.typing import NDArray

from impercept.kinematics import forward, load_profile
from impercept.kinematics.inverse import inverse

__all__ = ["through_encoders"]


def through_encoders(
    p_m: NDArray[np.float64], counts_per_rev: float | None = None
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(recorded tip positions (N, 3) [m], encoder counts (N, 3)) for true positions (N, 3).

    ``counts_per_rev`` overrides the profile's resolution (counts per joint revolution).
    """
    prof = load_profile()
    if counts_per_rev is not None:
        prof = dataclasses.replace(prof, counts_per_rev=float(counts_per_rev))
    counts = np.round(inverse(prof, p_m) / (2 * np.pi) * prof.counts_per_rev) + np.asarray(prof.zero_counts)
    p_r, _ = forward(prof, prof.counts_to_rad(counts))
    return p_r, counts
