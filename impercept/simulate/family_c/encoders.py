"""Family C's positions: the tip through the Mini-Robot's three incremental encoders.

The true tip path goes through the closed-form inverse kinematics (impercept/kinematics); each
joint's count is the number of encoder edges passed, the floor of its angle in counts (family A
rounds to the nearest count; family B records Cartesian positions); the recorded position is the
profile's forward kinematics of those counts, as the Mini-Robot's software computes it.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from impercept.kinematics import forward, load_profile
from impercept.kinematics.inverse import inverse

__all__ = ["tip_through_encoders"]


def tip_through_encoders(p_m: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(recorded tip positions (N, 3) [m], counts (N, 3)) for true tip positions (N, 3) [m],
    at the default profile's resolution."""
    prof = load_profile()
    exact = inverse(prof, p_m) / (2 * np.pi) * prof.counts_per_rev + np.asarray(prof.zero_counts)
    counts = np.floor(exact)  # edges passed
    p_r, _ = forward(prof, prof.counts_to_rad(counts))
    return p_r, counts
