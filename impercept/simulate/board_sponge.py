"""Tip dynamics on a rubber board (below z = 0) beside a sponge (at y < y_s), at 10 substeps.

The tip (arm) is a mass driven by the hand's impedance, as in contact.py. The board pushes back
along +z with a stiff spring and damper, and holds the tip in the plane with the same stick-slip
bristle as contact.py (a bristle that slips beyond mu times the normal force). The sponge, standing
on the board with its face at y = y_s, pushes back along +y with a progressive spring,
k0 d (1 + (d / d0)^2) for an indentation d = y_s - y, and a damper; its face is frictionless.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from numba import njit
from numpy.typing import NDArray

from impercept.simulate.tip import arm_step, bristle

__all__ = ["BoardSponge", "BoardSpongeRun", "simulate_board_sponge", "sponge_force"]


@dataclasses.dataclass(frozen=True)
class BoardSponge:
    """The mouse pad and the sponge (all SI units)."""

    board_N_per_m: float = 3e4
    """Normal stiffness of the rubber board [N/m]."""
    board_N_s_per_m: float = 30.0
    bristle_N_per_m: float = 2e4
    """Tangential stiffness of the board's friction bristle while sticking [N/m]."""
    mu: float = 0.5
    sponge_face_m: float = -0.04
    """y of the sponge's face [m]: the sponge fills y < sponge_face_m."""
    sponge_N_per_m: float = 300.0
    """Base stiffness k0 of the sponge [N/m] (its stiffness at zero indentation)."""
    sponge_d0_m: float = 0.012
    """Indentation [m] at which the sponge's spring force has doubled over k0 d."""
    sponge_N_s_per_m: float = 2.0
    sponge_height_m: float = 0.03
    """Height [m] of the sponge above the board: above it the tip passes over the sponge."""


def sponge_force(surface: BoardSponge, d_m: NDArray[np.float64]) -> NDArray[np.float64]:
    """The sponge's spring force [N] (without damping) at indentations d (any shape) [m]."""
    d = np.maximum(d_m, 0.0)
    out: NDArray[np.float64] = surface.sponge_N_per_m * d * (1.0 + (d / surface.sponge_d0_m) ** 2)
    return out


@dataclasses.dataclass(frozen=True)
class BoardSpongeRun:
    """What the integrator gives at each output sample (the state after its first substep)."""

    p_m: NDArray[np.float64]
    """(n, 3) [m] true tip position."""
    f_N: NDArray[np.float64]
    """(n, 3) [N] what the sensor feels: force applied by the tip plus the ball's inertia."""
    board_depth_m: NDArray[np.float64]
    """(n,) [m] -z: indentation of the board (negative: above it)."""
    sponge_depth_m: NDArray[np.float64]
    """(n,) [m] y_s - y: indentation of the sponge (negative: in front of it)."""
    normal_N: NDArray[np.float64]
    """(n,) [N] the board's normal force on the tip (>= 0)."""
    friction_N: NDArray[np.float64]
    """(n, 2) [N] tangential force (x, y) applied by the tip to the board: the bristle's."""
    sponge_N: NDArray[np.float64]
    """(n,) [N] the sponge's force on the tip along +y, damping included (>= 0)."""
    slide_m: NDArray[np.float64]
    """(n,) [m] distance the bristle's anchor slid over the board since the previous sample:
    0 while sticking."""


@njit(cache=True)
def _integrate(
    x_d: NDArray[np.float64], v_d: NDArray[np.float64], f_ext: NDArray[np.float64], dt: float,
    surf: NDArray[np.float64], hand: NDArray[np.float64], substeps: int,
    p_out: NDArray[np.float64], f_out: NDArray[np.float64], state_out: NDArray[np.float64],
) -> None:  # fmt: skip
    k_b, b_b, k_br, mu = surf[0], surf[1], surf[2], surf[3]
    y_s, k0, d0, b_s, h_s = surf[4], surf[5], surf[6], surf[7], surf[8]
    m_ball = hand[4]
    x = x_d[0].copy()
    v = np.zeros(3)
    acc = np.zeros(3)
    anchor = x[:2].copy()
    f_env = np.zeros(3)
    slide = 0.0
    for i in range(x_d.shape[0]):
        depth = -x[2]
        d_s = y_s - x[1]
        f_env[:] = 0.0  # force applied BY the tip TO the environment
        normal = 0.0
        if depth > 0.0:
            normal = max(k_b * depth + b_b * (-v[2]), 0.0)
            f_env[2] = -normal
            tx, ty, slide = bristle(x, anchor, k_br, mu * normal, slide)
            f_env[0] = tx
            f_env[1] = ty
        else:
            anchor[0] = x[0]
            anchor[1] = x[1]
        f_sponge = 0.0
        if d_s > 0.0 and x[2] < h_s:
            f_sponge = max(k0 * d_s * (1.0 + (d_s / d0) ** 2) + b_s * (-v[1]), 0.0)
            f_env[1] -= f_sponge
        arm_step(x, v, acc, x_d, v_d, f_ext, i, f_env, hand, dt)
        if i % substeps == 0:
            k = i // substeps
            for a in range(3):
                p_out[k, a] = x[a]
                f_out[k, a] = f_env[a] + m_ball * acc[a]
            state_out[k, 0] = depth
            state_out[k, 1] = d_s
            state_out[k, 2] = normal
            state_out[k, 3] = f_env[0]
            state_out[k, 4] = f_env[1] + f_sponge
            state_out[k, 5] = f_sponge
            state_out[k, 6] = slide
            slide = 0.0


def simulate_board_sponge(
    x_d: NDArray[np.float64], v_d: NDArray[np.float64], f_tremor: NDArray[np.float64], substeps: int,
    period_s: float, surface: BoardSponge, *, m_tip: float = 0.5, k_hand: float = 1500.0,
    b_hand: float = 40.0, b_arm: float = 2.0, m_ball: float = 0.0027,
) -> BoardSpongeRun:  # fmt: skip
    """Integrate; inputs (desired position and velocity [m], [m/s], tremor force [N], each
    (n * substeps, 3)) are at ``substeps`` per sample of ``period_s`` [s]; the hand's impedance
    is ``k_hand`` [N/m], ``b_hand`` [N s/m] on the arm's mass ``m_tip`` [kg]."""
    n = x_d.shape[0] // substeps
    surf = np.array([
        surface.board_N_per_m, surface.board_N_s_per_m, surface.bristle_N_per_m, surface.mu,
        surface.sponge_face_m, surface.sponge_N_per_m, surface.sponge_d0_m, surface.sponge_N_s_per_m,
        surface.sponge_height_m,
    ])  # fmt: skip
    hand = np.array([m_tip, k_hand, b_hand, b_arm, m_ball])
    p = np.zeros((n, 3))
    f = np.zeros((n, 3))
    state = np.zeros((n, 7))
    _integrate(np.ascontiguousarray(x_d[: n * substeps]), np.ascontiguousarray(v_d[: n * substeps]),
               np.ascontiguousarray(f_tremor[: n * substeps]), period_s / substeps, surf, hand, substeps,
               p, f, state)  # fmt: skip
    return BoardSpongeRun(
        p_m=p, f_N=f, board_depth_m=state[:, 0], sponge_depth_m=state[:, 1], normal_N=state[:, 2],
        friction_N=state[:, 3:5], sponge_N=state[:, 5], slide_m=state[:, 6],
    )  # fmt: skip
