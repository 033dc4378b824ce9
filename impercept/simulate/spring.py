"""One constant impedance for a whole log: the tip kept pressed on a frictionless spring.

For checking that nothing is detected where nothing changes: the hand pumps the tip between 3
and 12 mm deep (never leaving the spring, never bottoming out) and wanders sideways freely.
"""

from __future__ import annotations

import numpy as np

from impercept.simulate.contact import SUBSTEPS, Surface, simulate_contact
from impercept.simulate.encoders import through_encoders
from impercept.simulate.hand import minimum_jerk_path, tremor
from impercept.simulate.log import SimulatedLog

__all__ = ["simulate_constant_spring"]


def simulate_constant_spring(
    seed: int = 0,
    *,
    duration_s: float = 60.0,
    period_s: float = 1e-3,
    spring_N_per_m: float = 312.0,
    noise_N: float = 0.02,
    bias_N: float = 0.1,
    encoders: bool = True,
    tremor_N: float = 0.15,
) -> SimulatedLog:
    """A log of ``duration_s`` on one spring; its phase is "B" throughout and nothing changes."""
    rng = np.random.default_rng(seed)
    n_wp = max(3, int(duration_s / 0.45))
    jitter = np.concatenate(([0.0], rng.uniform(-0.1, 0.1, n_wp - 2), [0.0]))
    wp_t = np.linspace(0.0, duration_s, n_wp) + jitter
    depth = rng.uniform(3e-3, 12e-3, n_wp)
    wp = np.column_stack([rng.uniform(-5e-3, 5e-3, n_wp), rng.uniform(-5e-3, 5e-3, n_wp), -depth])
    n_fine = (round(duration_s / period_s) + 1) * SUBSTEPS
    t_fine = np.arange(n_fine, dtype=np.float64) * (period_s / SUBSTEPS)
    x_d, v_d = minimum_jerk_path(t_fine, wp_t, wp)
    f_tremor = tremor(t_fine, rng, tremor_N)
    surface = Surface(spring_N_per_m=spring_N_per_m, mu=0.0)
    p_true, f_true, _ = simulate_contact(x_d, v_d, f_tremor, period_s, surface)
    n = p_true.shape[0]
    p_r = np.array([0.25, 0.05, 0.12]) + p_true
    counts = None
    if encoders:  # as the paper's encoders resolve the tip (simulate/encoders.py)
        p_r, counts = through_encoders(p_r)
    f = f_true + rng.uniform(-bias_N, bias_N, size=3) + noise_N * rng.standard_normal((n, 3))
    return SimulatedLog(
        scenario="constant-spring", time_s=np.arange(n, dtype=np.float64) * period_s, p_r_m=p_r, f_N=f,
        phase=np.full(n, "B"), changes=(), phase_stiffness_N_per_m={"B": spring_N_per_m}, seed=seed,
        counts=counts,
    )  # fmt: skip
