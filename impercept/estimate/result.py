"""What the estimator returns: every per-sample array, the detections, and the parameters used."""

from __future__ import annotations

import dataclasses

import numpy as np
from numpy.typing import NDArray

from impercept.estimate.model import ELEMENT_NAMES, element_index
from impercept.params import Params

__all__ = ["Detections", "EstimationResult"]


@dataclasses.dataclass(frozen=True)
class Detections:
    """The paper's on-line detections, eq. (33): change at kappa(k_c), detected at k_c."""

    k_c: NDArray[np.int64]
    """Sample index of each detection (D,)."""
    kappa: NDArray[np.int64]
    """kappa(k_c): sample index where each change is placed (D,)."""
    t_detected_s: NDArray[np.float64]
    """Time of each detection [s] (D,)."""
    t_change_s: NDArray[np.float64]
    """Time of kappa(k_c) [s] (D,)."""

    def __len__(self) -> int:
        return int(self.k_c.shape[0])


@dataclasses.dataclass(frozen=True)
class EstimationResult:
    """Per-sample estimates of one log (N samples, uniform period ``period_s``).

    ``theta_I[k]`` is Theta_I = [c, K, B, M]^T (10x3) in the base frame: ``theta_I[k, 0, a] = c_a``
    and ``theta_I[k, 1 + b, a] = K[a, b]`` (rows 4-6: B, rows 7-9: M). ``band`` has the same
    shape: the half-width sqrt(A (S + S0^2 I)_aa G_ii) of each element. Both are NaN where the
    estimate is not valid; ``e`` is NaN where it is not evaluated.

    Theta_I and its bands may be kept at some samples only (``estimate(..., every=N)`` for long
    logs): row j of ``theta_I``, ``band`` (and of K, B, M, c, ``element``) is sample
    ``sample_rows[j]``. Every other array is per sample.
    """

    time_s: NDArray[np.float64]
    """Sample times [s] (N,)."""
    period_s: float
    """Sample period T [s]."""
    p_r_m: NDArray[np.float64]
    """Real end-effector position [m] (N, 3)."""
    p_m: NDArray[np.float64]
    """Virtual position p = p_r + dp [m] (N, 3)."""
    f_N: NDArray[np.float64]
    """Force applied by the end-effector to the environment [N] (N, 3)."""
    du: NDArray[np.float64]
    """Distance on the forgetting scale, eq. (25) (N,)."""
    kappa: NDArray[np.int64]
    """kappa(k), eq. (29); -1 where none exists (N,)."""
    e: NDArray[np.float64]
    """Difference measure e_{k|kappa(k)}, eq. (33) (N,)."""
    theta_I: NDArray[np.float64]
    """Estimates of Theta_I (R, 10, 3) at samples ``sample_rows`` (R = N unless decimated)."""
    band: NDArray[np.float64]
    """Half-width of the band of each element of Theta_I (R, 10, 3)."""
    valid: NDArray[np.bool_]
    """Whether the estimate at k is valid (N,)."""
    cond: NDArray[np.float64]
    """Condition number (Frobenius) of the column-equilibrated R_s at k; inf before one exists (N,)."""
    detections: Detections
    params: Params
    rows: NDArray[np.int64] | None = None
    """Sample index of each row of theta_I and band; None: every sample (use ``sample_rows``)."""

    @property
    def sample_rows(self) -> NDArray[np.int64]:
        """Sample index of each row of theta_I and band (R,)."""
        if self.rows is None:
            return np.arange(self.n_samples, dtype=np.int64)
        return self.rows

    @property
    def n_samples(self) -> int:
        return int(self.time_s.shape[0])

    @property
    def K(self) -> NDArray[np.float64]:  # noqa: N802 - the paper's symbol
        """Stiffness estimates K[j, a, b] [N/m] at ``sample_rows`` (R, 3, 3)."""
        return np.ascontiguousarray(self.theta_I[:, 1:4, :].transpose(0, 2, 1))

    @property
    def B(self) -> NDArray[np.float64]:  # noqa: N802
        """Viscosity estimates B[j, a, b] [N s/m] (R, 3, 3)."""
        return np.ascontiguousarray(self.theta_I[:, 4:7, :].transpose(0, 2, 1))

    @property
    def M(self) -> NDArray[np.float64]:  # noqa: N802
        """Inertia estimates M[j, a, b] [kg] (R, 3, 3)."""
        return np.ascontiguousarray(self.theta_I[:, 7:10, :].transpose(0, 2, 1))

    @property
    def c(self) -> NDArray[np.float64]:
        """Offset estimates c[j, a] [N] in the base frame (R, 3)."""
        return self.theta_I[:, 0, :]

    def element(self, name: str) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """(value, band) (R,) of one element by name, e.g. ``K_zz`` or ``c_x``, at ``sample_rows``."""
        i, a = element_index(name)
        return self.theta_I[:, i, a], self.band[:, i, a]

    @staticmethod
    def element_names() -> tuple[str, ...]:
        return ELEMENT_NAMES
