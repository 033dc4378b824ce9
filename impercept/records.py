"""What a log is once read: the record types every reader produces and every later stage takes.

At the top of the package, below read and kinematics, so that neither imports the other for them.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["UNIFORM_RTOL", "Recording", "Streams"]

UNIFORM_RTOL = 1e-3
"""Sample intervals within 0.1% of their mean are a uniform clock whose stamps were rounded
(resampling leaves such samples as they are; the estimator requires it)."""


@dataclasses.dataclass(frozen=True)
class Streams:
    """What a reader found, before resampling: possibly non-uniform times.

    time_s (N,) [s] increasing; p_r_m (N, 3) [m] real tip position in the base frame; f_N (N, 3)
    [N] force applied by the tip to the environment in the base frame (ALGORITHM.md's sign).
    ``rows`` (N,) gives, for error messages, the row (CSV line, message number) of each sample.
    """

    source: Path
    time_s: NDArray[np.float64]
    p_r_m: NDArray[np.float64]
    f_N: NDArray[np.float64]
    rows: NDArray[np.int64]
    row_name: str = "line"
    details: dict[str, Any] = dataclasses.field(default_factory=dict)
    q: NDArray[np.float64] | None = None
    """Joint positions (N, 3) where the log has them instead of p_r_m; f_N is then in the sensor
    frame and the kinematics stage turns both into the base frame."""
    q_unit: str = ""
    """"counts" (encoder counts) or "rad"."""
    force_frame: str = "base"
    """"sensor": f_N is in the sensor frame and the kinematics stage rotates it into the base
    frame (the default where joint positions are given); "base": it already is."""


@dataclasses.dataclass(frozen=True)
class Recording:
    """A log ready for the estimator: uniform samples of period ``period_s``."""

    source: Path
    time_s: NDArray[np.float64]
    p_r_m: NDArray[np.float64]
    f_N: NDArray[np.float64]
    period_s: float
    details: dict[str, Any] = dataclasses.field(default_factory=dict)
    """How the log was read and resampled, for report.json."""

    @property
    def name(self) -> str:
        """The log's name for output folders: the file name without its extension."""
        return self.source.name.rsplit(".", 1)[0] if self.source.is_file() else self.source.name

    @property
    def n_samples(self) -> int:
        return int(self.time_s.shape[0])
