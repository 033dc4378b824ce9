"""Tip dynamics against a contact surface below z = 0, integrated at 10 substeps per sample.

The tip (arm) is a mass driven by the hand's impedance; below z = 0 the surface pushes back with
a spring that may bottom out on a stiff stop, a plate mass and damping, and stick-slip
tangential friction (a bristle that slips beyond mu times the normal force).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

from impercept.simulate.tip import arm_step, bristle

__all__ = ["Surface", "simulate_contact"]

SUBSTEPS = 10


@dataclasses.dataclass(frozen=True)
class Surface:
    """What lies below z = 0 (all SI units); travel_m = inf: the spring never bottoms out."""

    spring_N_per_m: float = 312.0
    travel_m: float = math.inf
    plate_kg: float = 0.05
    plate_N_s_per_m: float = 1.0
    stop_N_per_m: float = 2e5
    stop_N_s_per_m: float = 60.0
    bristle_N_per_m: float = 2e4
    mu: float = 0.6


@njit(cache=True)
def _integrate(
    x_d: NDArray[np.float64], v_d: NDArray[np.float64], f_ext: NDArray[np.float64], dt: float,
    surf: NDArray[np.float64], hand: NDArray[np.float64], substeps: int,
    p_out: NDArray[np.float64], f_out: NDArray[np.float64], depth_out: NDArray[np.float64],
) -> None:  # fmt: skip
    k_s, travel, m_p, b_p = surf[0], surf[1], surf[2], surf[3]
    k_stop, b_stop, k_br, mu = surf[4], surf[5], surf[6], surf[7]
    m_ball = hand[4]
    x = x_d[0].copy()
    v = np.zeros(3)
    acc = np.zeros(3)
    anchor = x[:2].copy()
    f_env = np.zeros(3)
    for i in range(x_d.shape[0]):
        depth = -x[2]
        f_env[:] = 0.0  # force applied BY the tip TO the environment
        if depth > 0.0:
            normal = k_s * min(depth, travel) + b_p * (-v[2]) + m_p * (-acc[2])
            if depth > travel:
                normal += k_stop * (depth - travel) + b_stop * (-v[2])
            normal = max(normal, 0.0)
            f_env[2] = -normal
            tx, ty, _ = bristle(x, anchor, k_br, mu * normal, 0.0)
            f_env[0] = tx
            f_env[1] = ty
        else:
            anchor[0] = x[0]
            anchor[1] = x[1]
        arm_step(x, v, acc, x_d, v_d, f_ext, i, f_env, hand, dt)
        if i % substeps == 0:
            k = i // substeps
            for a in range(3):
                p_out[k, a] = x[a]
                f_out[k, a] = f_env[a] + m_ball * acc[a]
            depth_out[k] = depth


def simulate_contact(
    x_d: NDArray[np.float64], v_d: NDArray[np.float64], f_tremor: NDArray[np.float64], period_s: float,
    surface: Surface, *, m_tip: float = 0.5, k_hand: float = 1500.0, b_hand: float = 40.0,
    b_arm: float = 2.0, m_ball: float = 0.0027,
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:  # fmt: skip
    """Integrate; inputs are at ``SUBSTEPS`` per sample. Returns p (n, 3), f (n, 3), depth (n,).

    f is what the sensor between arm and ball feels: the contact force plus the ball's inertia.
    """
    n = x_d.shape[0] // SUBSTEPS
    surf = np.array([
        surface.spring_N_per_m, surface.travel_m, surface.plate_kg, surface.plate_N_s_per_m,
        surface.stop_N_per_m, surface.stop_N_s_per_m, surface.bristle_N_per_m, surface.mu,
    ])  # fmt: skip
    hand = np.array([m_tip, k_hand, b_hand, b_arm, m_ball])
    p = np.zeros((n, 3))
    f = np.zeros((n, 3))
    depth = np.zeros(n)
    _integrate(np.ascontiguousarray(x_d[: n * SUBSTEPS]), np.ascontiguousarray(v_d[: n * SUBSTEPS]),
               np.ascontiguousarray(f_tremor[: n * SUBSTEPS]), period_s / SUBSTEPS, surf, hand, SUBSTEPS,
               p, f, depth)  # fmt: skip
    return p, f, depth
