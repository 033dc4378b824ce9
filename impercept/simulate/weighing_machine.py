"""The paper's Experiment I: a hand pushes the tip onto a weighing machine and lets go.

Phases (the paper's Fig. 3(a)(b)): A free approach in -z; B on the scale's spring (312 N/m);
C bottomed out above 4.9 N, rigid; D back on the spring; E free again, moving up.

The tip is a 0.5 kg arm driven by a hand impedance (1500 N/m, 40 N s/m) along a minimum-jerk
path, with 8-12 Hz tremor. The scale's moving part (50 g, 1 N s/m) rests on the spring and
stops on its frame after 4.9 N / 312 N/m = 15.7 mm; on the plate, tangential force comes from a
stick-slip bristle model (mu = 0.6). The sensor, between arm and ball, reads the contact force
plus the 2.7 g ball's inertia, with white noise and a constant bias of a small 6-axis sensor;
positions are what the paper's encoders resolve: the tip through the Mini-Robot's joints, each
rounded to 1/16000 of a revolution (simulate/encoders.py; about 0.1 mm at the tip).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from impercept.simulate.contact import SUBSTEPS, Surface, simulate_contact
from impercept.simulate.encoders import through_encoders
from impercept.simulate.hand import minimum_jerk_path, tremor
from impercept.simulate.log import Change, SimulatedLog

__all__ = ["SPRING_N_PER_M", "simulate_weighing_machine"]

SPRING_N_PER_M = 312.0
BOTTOM_N = 4.9

# Waypoints of the hand's desired tip position: (time s, z mm); x, y wander on top.
_Z_WAYPOINTS = (
    (0.0, 30.0), (1.0, 0.5), (1.4, -7.0), (1.8, -3.0), (2.2, -11.0), (2.6, -6.0), (3.0, -22.0),
    (3.4, -24.0), (3.8, -21.5), (4.2, -25.0), (4.7, -12.0), (5.1, -6.0), (5.5, -11.0), (5.9, -3.0),
    (6.4, 6.0), (7.2, 30.0),
)  # fmt: skip


def _label_phases(
    depth_m: NDArray[np.float64], travel_m: float, hysteresis_m: float = 0.1e-3
) -> NDArray[np.str_]:
    """Phase letter per sample; a bounce on the frame or the plate within 0.1 mm is no change."""
    level = 0  # 0 free, 1 spring, 2 rigid
    seen_rigid = False
    out = np.empty(len(depth_m), dtype="<U1")
    for k, d in enumerate(depth_m):
        if level == 0 and d > 0.0:
            level = 1
        elif level == 1 and d > travel_m:
            level = 2
        elif level == 1 and d < -hysteresis_m:
            level = 0
        elif level == 2 and d < travel_m - hysteresis_m:
            level = 1
        seen_rigid = seen_rigid or level == 2
        if level == 2:
            out[k] = "C"
        elif level == 1:
            out[k] = "D" if seen_rigid else "B"
        else:
            out[k] = "E" if seen_rigid else "A"
    return out


def simulate_weighing_machine(
    seed: int = 0,
    *,
    period_s: float = 1e-3,
    spring_N_per_m: float = SPRING_N_PER_M,
    noise_N: float = 0.02,
    bias_N: float = 0.1,
    encoders: bool = True,
    tremor_N: float = 0.15,
    speed: float = 1.0,
) -> SimulatedLog:
    """Simulate Experiment I; ``speed`` > 1 runs the same procedure faster."""
    rng = np.random.default_rng(seed)
    wp_t = np.array([w[0] for w in _Z_WAYPOINTS]) / speed
    wp_t = wp_t + np.concatenate(([0.0], rng.uniform(-0.05, 0.05, len(wp_t) - 2), [0.0])) / speed
    wp_z = np.array([w[1] for w in _Z_WAYPOINTS]) * 1e-3
    duration = float(wp_t[-1])
    dt = period_s / SUBSTEPS
    n_out = round(duration / period_s) + 1
    t_fine = np.arange(n_out * SUBSTEPS, dtype=np.float64) * dt
    lateral = np.zeros((len(wp_t), 3))
    in_contact = wp_z < 1e-3  # on the plate the hand barely moves sideways, as in the paper
    reach = np.where(in_contact, 0.2e-3, 3e-3)[:, None]
    lateral[:, :2] = reach * rng.uniform(-1.0, 1.0, size=(len(wp_t), 2))
    waypoints = lateral + np.column_stack([np.zeros_like(wp_z), np.zeros_like(wp_z), wp_z])
    x_d, v_d = minimum_jerk_path(t_fine, wp_t, waypoints)
    origin = np.array([0.25, 0.05, 0.12])  # the scale's plate, in the robot's base frame
    f_tremor = tremor(t_fine, rng, tremor_N)

    travel = BOTTOM_N / spring_N_per_m
    surface = Surface(spring_N_per_m=spring_N_per_m, travel_m=travel)
    p_true, f_true, depth_out = simulate_contact(x_d, v_d, f_tremor, period_s, surface)
    n_out = p_true.shape[0]

    time_s = np.arange(n_out, dtype=np.float64) * period_s
    p_r = origin + p_true
    counts = None
    if encoders:  # as the paper's encoders resolve the tip (simulate/encoders.py)
        p_r, counts = through_encoders(p_r)
    f_meas = f_true + rng.uniform(-bias_N, bias_N, size=3) + noise_N * rng.standard_normal((n_out, 3))

    phase = _label_phases(depth_out, travel)
    changes = []
    events = {("A", "B"): "contact", ("B", "C"): "bottom-out", ("C", "D"): "lift-off-frame",
              ("D", "E"): "release"}  # fmt: skip
    for k in np.flatnonzero(phase[1:] != phase[:-1]) + 1:
        key = (str(phase[k - 1]), str(phase[k]))
        changes.append(Change(float(time_s[k]), events.get(key, "change"), key[0], key[1]))
    k_app = {"A": 0.0, "B": spring_N_per_m, "C": math.inf, "D": spring_N_per_m, "E": 0.0}
    return SimulatedLog(
        scenario="weighing-machine", time_s=time_s, p_r_m=p_r, f_N=f_meas, phase=phase,
        changes=tuple(changes), phase_stiffness_N_per_m=k_app, seed=seed, counts=counts,
    )  # fmt: skip
