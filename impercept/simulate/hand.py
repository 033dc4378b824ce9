"""A human hand guiding the tip: minimum-jerk moves between waypoints, impedance, tremor."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = ["minimum_jerk_path", "tremor"]


def minimum_jerk_path(
    time_s: NDArray[np.float64], waypoints_s: NDArray[np.float64], waypoints_m: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Desired position (N, 3) [m] and velocity (N, 3) [m/s] through waypoints (W,) and (W, 3).

    Each leg is a minimum-jerk move, 10 s^3 - 15 s^4 + 6 s^5, as people move their hands.
    """
    leg = np.clip(np.searchsorted(waypoints_s, time_s, side="right") - 1, 0, len(waypoints_s) - 2)
    t0, t1 = waypoints_s[leg], waypoints_s[leg + 1]
    s = np.clip((time_s - t0) / (t1 - t0), 0.0, 1.0)
    shape = 10 * s**3 - 15 * s**4 + 6 * s**5
    dshape = (30 * s**2 - 60 * s**3 + 30 * s**4) / (t1 - t0)
    dshape = np.where((time_s < t0) | (time_s > t1), 0.0, dshape)
    x0, x1 = waypoints_m[leg], waypoints_m[leg + 1]
    pos: NDArray[np.float64] = x0 + (x1 - x0) * shape[:, None]
    vel: NDArray[np.float64] = (x1 - x0) * dshape[:, None]
    return pos, vel


def tremor(
    time_s: NDArray[np.float64], rng: np.random.Generator, amplitude_N: float, centre_hz: float = 9.0
) -> NDArray[np.float64]:
    """Physiological tremor as a force (N, 3) [N]: a random sum of sines around 8-12 Hz."""
    freqs = rng.uniform(centre_hz - 2.0, centre_hz + 3.0, size=(6, 3))
    phases = rng.uniform(0, 2 * np.pi, size=(6, 3))
    amps = rng.uniform(0.5, 1.0, size=(6, 3))
    out = np.zeros((len(time_s), 3))
    for j in range(6):
        out += amps[j] * np.sin(2 * np.pi * freqs[j] * time_s[:, None] + phases[j])
    scaled: NDArray[np.float64] = amplitude_N * out / np.sqrt(np.sum(amps**2, axis=0) / 2.0)
    return scaled
