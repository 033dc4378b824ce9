"""Family C's hand: a minimum-jerk reference through via points, plus a position tremor.

The reference is what the person means the tip to do; the PD hand (stepping.py) pulls the tip
towards it. Each leg between via points is a minimum-jerk move (Flash and Hogan 1985):
x(s) = x0 + (x1 - x0)(10 s^3 - 15 s^4 + 6 s^5), s = (t - t0) / (t1 - t0). Physiological tremor
rides on the reference as a displacement (families A and B add it as a force): Gaussian noise
band-limited around a centre frequency (8 to 12 Hz) by a Gaussian spectral window 1.5 Hz wide,
scaled to a given RMS per axis (sub-millimetre).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = ["min_jerk", "tremor_m"]


def min_jerk(
    t: NDArray[np.float64], via_s: NDArray[np.float64], via_m: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Reference position (N, 3) [m] and velocity (N, 3) [m/s] at times t (N,) through via
    points at times via_s (W,) [s], positions via_m (W, 3) [m]; held before and after."""
    leg = np.clip(np.searchsorted(via_s, t, side="right") - 1, 0, via_s.size - 2)
    t0, t1 = via_s[leg], via_s[leg + 1]
    s = np.clip((t - t0) / (t1 - t0), 0.0, 1.0)
    shape = s**3 * (10.0 - 15.0 * s + 6.0 * s * s)  # 10 s^3 - 15 s^4 + 6 s^5
    rate = 30.0 * s * s * (1.0 - s) ** 2 / (t1 - t0)  # d shape / dt
    rate = np.where((t < t0) | (t > t1), 0.0, rate)
    step = via_m[leg + 1] - via_m[leg]
    pos: NDArray[np.float64] = via_m[leg] + step * shape[:, None]
    vel: NDArray[np.float64] = step * rate[:, None]
    return pos, vel


def tremor_m(
    n: int, dt: float, rng: np.random.Generator, centre_hz: float, rms_m: float
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Tremor displacement (n, 3) [m] and its velocity (n, 3) [m/s]: white noise filtered in
    frequency by exp(-((f - centre) / 1.5 Hz)^2 / 2), each axis scaled to ``rms_m``."""
    white = rng.standard_normal((n, 3))
    freq = np.fft.rfftfreq(n, dt)
    window = np.exp(-0.5 * ((freq - centre_hz) / 1.5) ** 2)[:, None]
    spec = np.fft.rfft(white, axis=0) * window
    pos = np.fft.irfft(spec, n=n, axis=0)
    vel = np.fft.irfft(spec * (2j * np.pi * freq[:, None]), n=n, axis=0)  # d/dt in frequency
    scale = rms_m / np.sqrt(np.mean(pos**2, axis=0))
    return pos * scale, vel * scale
