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

__all__ = ["HAND_N_PER_M", "SPRING_N_PER_M", "simulate_weighing_machine"]

SPRING_N_PER_M = 312.0
BOTTOM_N = 4.9
HAND_N_PER_M = 1500.0
MAX_TRAVEL_M = 0.04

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


MIN_DWELL_S = 0.02
"""A bounce off the frame shorter than this (back to the phase it left) is no change: no
segmentation could place three changes within 20 ms, and the scale is still bottomed out."""


def _drop_bounces(phase: NDArray[np.str_], period_s: float) -> NDArray[np.str_]:
    """Relabel runs shorter than MIN_DWELL_S that return to the phase before them (C D C -> C C C)."""
    out = phase.copy()
    edges = np.flatnonzero(out[1:] != out[:-1]) + 1
    starts = np.concatenate(([0], edges))
    ends = np.concatenate((edges, [len(out)]))
    for i in range(1, len(starts) - 1):
        short = (ends[i] - starts[i]) * period_s < MIN_DWELL_S
        if short and out[starts[i - 1]] == out[ends[i]] if ends[i] < len(out) else False:
            out[starts[i] : ends[i]] = out[starts[i - 1]]
    return out


def _adapt_depths(
    wp_z: NDArray[np.float64], spring_N_per_m: float, hand_N_per_m: float
) -> NDArray[np.float64]:
    """The waypoints z [m] (designed for 312 N/m and a 1500 N/m hand) for another spring or hand:
    the hand aims at the same fraction of the bottom-out force on the spring, and at the same
    force beyond it on the frame; waypoints above the plate stay."""
    travel0 = BOTTOM_N / SPRING_N_PER_M
    depth0 = -wp_z * HAND_N_PER_M / (HAND_N_PER_M + SPRING_N_PER_M)  # where the tip rests
    force0 = np.where(  # the force [N] each waypoint holds the tip with, at the design values
        depth0 < travel0,
        SPRING_N_PER_M * depth0,
        BOTTOM_N + HAND_N_PER_M * (-wp_z - travel0 - BOTTOM_N / HAND_N_PER_M),
    )
    travel = _travel(spring_N_per_m)
    bottom = spring_N_per_m * travel
    force = np.where(force0 < BOTTOM_N, force0 / BOTTOM_N * bottom, force0 - BOTTOM_N + bottom)
    adapted: NDArray[np.float64] = -(np.minimum(force / spring_N_per_m, travel) + force / hand_N_per_m)
    return np.where(wp_z < 0.0, adapted, wp_z)


def _travel(spring_N_per_m: float) -> float:
    """The spring's travel [m] to the frame: 4.9 N / k, at most 40 mm (a softer spring bottoms
    out below 4.9 N: 2 N at 50 N/m)."""
    return min(BOTTOM_N / spring_N_per_m, MAX_TRAVEL_M)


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
    hand_N_per_m: float = HAND_N_PER_M,
    counts_per_rev: float | None = None,
) -> SimulatedLog:
    """Simulate Experiment I; ``speed`` > 1 runs the same procedure faster.

    ``hand_N_per_m`` is the hand's stiffness; ``counts_per_rev`` overrides the encoders'
    resolution (counts per joint revolution). For another spring or hand than the design's (312
    N/m, 1500 N/m) the hand's depths are adapted (``_adapt_depths``) so that the spring still
    bottoms out and is still released; the travel is 4.9 N / k, at most 40 mm.
    """
    rng = np.random.default_rng(seed)
    wp_t = np.array([w[0] for w in _Z_WAYPOINTS]) / speed
    wp_t = wp_t + np.concatenate(([0.0], rng.uniform(-0.05, 0.05, len(wp_t) - 2), [0.0])) / speed
    wp_z = np.array([w[1] for w in _Z_WAYPOINTS]) * 1e-3
    if spring_N_per_m != SPRING_N_PER_M or hand_N_per_m != HAND_N_PER_M:
        wp_z = _adapt_depths(wp_z, spring_N_per_m, hand_N_per_m)
    duration = float(wp_t[-1])
    dt = period_s / SUBSTEPS
    n_out = round(duration / period_s) + 1
    t_fine = np.arange(n_out * SUBSTEPS, dtype=np.float64) * dt
    lateral = np.zeros((len(wp_t), 3))
    in_contact = (
        np.array([w[1] for w in _Z_WAYPOINTS]) < 1.0
    )  # on the plate the hand barely moves sideways, as in the paper
    reach = np.where(in_contact, 0.2e-3, 3e-3)[:, None]
    lateral[:, :2] = reach * rng.uniform(-1.0, 1.0, size=(len(wp_t), 2))
    waypoints = lateral + np.column_stack([np.zeros_like(wp_z), np.zeros_like(wp_z), wp_z])
    x_d, v_d = minimum_jerk_path(t_fine, wp_t, waypoints)
    origin = np.array([0.25, 0.05, 0.12])  # the scale's plate, in the robot's base frame
    f_tremor = tremor(t_fine, rng, tremor_N)

    travel = _travel(spring_N_per_m)
    surface = Surface(spring_N_per_m=spring_N_per_m, travel_m=travel)
    p_true, f_true, depth_out = simulate_contact(x_d, v_d, f_tremor, period_s, surface, k_hand=hand_N_per_m)
    n_out = p_true.shape[0]

    time_s = np.arange(n_out, dtype=np.float64) * period_s
    p_r = origin + p_true
    counts = None
    if encoders:  # as the paper's encoders resolve the tip (simulate/encoders.py)
        p_r, counts = through_encoders(p_r, counts_per_rev)
    f_meas = f_true + rng.uniform(-bias_N, bias_N, size=3) + noise_N * rng.standard_normal((n_out, 3))

    phase = _drop_bounces(_label_phases(depth_out, travel), period_s)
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
        counts_per_rev=counts_per_rev,
    )  # fmt: skip
