"""Family C's time stepping: the tip, the hand's pull, and rigid unilateral contacts solved as a
linear complementarity problem (LCP) in every step (numba).

Family A and B push back through penalty springs; here the plate's top, the frame's stop and
the mouse pad are rigid: in each step of length dt (semi-implicit Euler) the normal impulses
lambda >= 0 are those for which the gaps at the end of the step, w = g + dt dg/dt+ >= 0, with
lambda w = 0 (Stewart-Trinkle / Anitescu-Potra, impacts perfectly plastic). For the weighing
machine, the tip (mass m) on the plate (mass m_p, spring k, damper b_p), the plate on its stop
at -travel, with g1 = z_tip - z_plate and g2 = z_plate + travel:

    w = M lambda + q,  M = dt [[1/m + 1/m_p, -1/m_p], [-1/m_p, 1/m_p]],
    q = [g1 + dt (vz* - vp*), g2 + dt vp*]        (v*: velocities before the impulses)

M is positive definite, so the LCP has one solution; with two contacts it is found by trying
the four active sets. The mouse pad (z >= 0) is one such contact against the ground. Friction
follows the normal impulse; the sponge (sponge.py) is a force, not a constraint.

Friction: Coulomb with a Stribeck curve, solved per step as an impulse. The coefficient falls
from its static value at rest to the Coulomb (kinetic) value with speed, exponentially (Stribeck
exponent 1; family B's LuGre uses a Gaussian):

    mu(v) = mu_c + (mu_s - mu_c) exp(-|v| / v_s)

In a step of a time-stepping scheme the tip's tangential velocity before friction is v* (its
sliding speed at the start of the step, v0). The impulse that would stop it is -m v*; friction
can give at most mu(|v0|) times the normal impulse (mu_s from rest). If that is enough the tip
sticks (v = 0 exactly: the discrete Karnopp model, where in its stick band the friction takes
whatever holds the tip, up to the static limit); else it slips, the friction impulse opposing
v* at its limit. Friction therefore never does positive work on the tip.

Every kernel is here, in one file, so that numba's cache (which watches only the file of the
function it compiled) never keeps a stale copy of one inside another.

All forces are per step: an impulse p gives the force p / dt over it.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

__all__ = ["N_PRM", "N_STATE", "friction_impulse", "integrate_c", "solve_lcp2", "sponge_step", "stribeck_mu"]

# parameter vector layout (``integrate_c``'s ``prm``)
TIP_KG, HAND_K, HAND_B, MU_S, MU_C, V_S = range(6)
PLATE_KG, SPRING_K, SPRING_B, TRAVEL = range(6, 10)
SPONGE_Y, SPONGE_K0, SPONGE_D0, SPONGE_TAU = range(10, 14)
MODE = 14
"""0: weighing machine (plate, spring, stop); 1: mouse pad (rigid top at z = 0) and sponge."""
N_PRM = 15
# state columns (``integrate_c``'s fourth output)
SURFACE_N, SECOND_N, PLATE_Z, SLIP_SPEED, STICK, SPONGE_D, SPONGE_U = range(7)
"""Normal force of the plate's top or the pad [N]; of the stop or the sponge [N]; the plate's
top z [m] (weighing); tangential speed of the tip after the step [m/s]; 1 where friction stuck;
the tip's indentation of the sponge and its face's [m] (mousepad)."""
N_STATE = 7


@njit(cache=True)
def solve_lcp2(m11: float, m12: float, m22: float, q1: float, q2: float) -> tuple[float, float]:
    """(lambda1, lambda2) >= 0 with w = M lambda + q >= 0 and lambda w = 0, for a symmetric
    positive definite 2 x 2 M: the active set that satisfies all four conditions."""
    if q1 >= 0.0 and q2 >= 0.0:
        return 0.0, 0.0
    l1 = -q1 / m11  # contact 1 only
    if l1 >= 0.0 and m12 * l1 + q2 >= 0.0:
        return l1, 0.0
    l2 = -q2 / m22  # contact 2 only
    if l2 >= 0.0 and m12 * l2 + q1 >= 0.0:
        return 0.0, l2
    det = m11 * m22 - m12 * m12  # both: M lambda = -q
    return (-q1 * m22 + q2 * m12) / det, (-q2 * m11 + q1 * m12) / det


@njit(cache=True)
def stribeck_mu(speed: float, mu_s: float, mu_c: float, v_s: float) -> float:
    """mu(v) = mu_c + (mu_s - mu_c) exp(-|v| / v_s) [-] at a tangential speed [m/s]."""
    return mu_c + (mu_s - mu_c) * math.exp(-abs(speed) / v_s)


@njit(cache=True)
def friction_impulse(
    vx: float, vy: float, sliding: float, mass: float, normal_impulse: float, mu_s: float, mu_c: float,
    v_s: float,
) -> tuple[float, float, bool]:
    """(px, py, sticking): the tangential friction impulse [N s] on a point mass [kg] whose
    tangential velocity before friction is (vx, vy) [m/s], sliding at ``sliding`` [m/s] at the
    step's start, pressed with ``normal_impulse`` [N s]."""
    speed = math.sqrt(vx * vx + vy * vy)
    limit = stribeck_mu(sliding, mu_s, mu_c, v_s) * normal_impulse  # |p| <= mu(v0) lambda_n
    need = mass * speed  # |p| that stops the tip in this step
    if need <= limit:
        return -mass * vx, -mass * vy, True  # stick: v+ = v* + p / m = 0
    return -limit * vx / speed, -limit * vy / speed, False  # slip: p = -mu(v) lambda_n v / |v|


@njit(cache=True)
def sponge_step(d: float, d_rate: float, u: float, k0: float, d0: float, tau: float, dt: float,
                ) -> tuple[float, float]:  # fmt: skip
    """(force on the tip [N] along the sponge's outward normal, the face's indentation u after
    the step [m]) for the tip's indentation d [m] and its rate [m/s], the face at u before."""
    free = u
    if u > 0.0:  # where the face gets to on its own in this step, creeping back with F = 0
        free = max(0.0, u - dt * (d0 / tau) * (1.0 - math.exp(-u / d0)))
    if d > 0.0 and d >= free:  # the tip is at (or has pressed past) the face: the face follows it
        k = k0 * math.exp(d / d0)
        force = k0 * d0 * (math.exp(d / d0) - 1.0) + tau * k * d_rate  # F_s + tau k dd/dt
        if force > 0.0:
            return force, d
    return 0.0, free


@njit(cache=True)
def integrate_c(  # noqa: PLR0915 - one time step reads best in one place
    x_ref: NDArray[np.float64], v_ref: NDArray[np.float64], x0: NDArray[np.float64],
    prm: NDArray[np.float64], dt: float,
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:  # fmt: skip
    """Step through the hand's reference x_ref (M, 3) [m], v_ref (M, 3) [m/s] from rest at x0.

    Returns the tip's x (M, 3) [m] and v (M, 3) [m/s] after each step, f (M, 3) [N] the force
    the tip applies to the environment over each step, and the state (M, N_STATE).
    """
    n = x_ref.shape[0]
    m = prm[TIP_KG]
    mode = int(prm[MODE])
    x = x0.copy()
    v = np.zeros(3)
    zp = 0.0  # the plate's top [m] (its spring is at rest at 0)
    vp = 0.0
    u = 0.0  # the sponge's face indentation [m]
    xs = np.empty((n, 3))
    vs = np.empty((n, 3))
    fs = np.empty((n, 3))
    st = np.zeros((n, N_STATE))
    for k in range(n):
        f_env = np.zeros(3)  # force of the environment on the tip over this step [N]
        f_hand = prm[HAND_K] * (x_ref[k] - x) + prm[HAND_B] * (v_ref[k] - v)  # PD hand
        if mode == 1:  # the sponge: y < SPONGE_Y, pushing along +y
            d = prm[SPONGE_Y] - x[1]
            fsp, u = sponge_step(d, -v[1], u, prm[SPONGE_K0], prm[SPONGE_D0], prm[SPONGE_TAU], dt)
            f_env[1] += fsp
            st[k, SECOND_N] = fsp
            st[k, SPONGE_D] = max(d, 0.0)
            st[k, SPONGE_U] = u
        v_star = v + dt * (f_hand + f_env) / m
        if mode == 0:
            vp_star = vp + dt * (-prm[SPRING_K] * zp - prm[SPRING_B] * vp) / prm[PLATE_KG]
            mp = prm[PLATE_KG]
            l1, l2 = solve_lcp2(
                dt * (1.0 / m + 1.0 / mp), -dt / mp, dt / mp,
                (x[2] - zp) + dt * (v_star[2] - vp_star), (zp + prm[TRAVEL]) + dt * vp_star,
            )  # fmt: skip
            vp = vp_star + (l2 - l1) / mp
            zp += dt * vp
            st[k, SECOND_N] = l2 / dt
            st[k, PLATE_Z] = zp
        else:
            l1 = max(0.0, -(x[2] + dt * v_star[2]) * m / dt)  # the pad: z + dt vz+ >= 0
        v_star[2] += l1 / m
        px, py, stick = 0.0, 0.0, False
        if l1 > 0.0:
            sliding = np.sqrt(v[0] ** 2 + v[1] ** 2)
            px, py, stick = friction_impulse(
                v_star[0], v_star[1], sliding, m, l1, prm[MU_S], prm[MU_C], prm[V_S]
            )
        v_new = v_star.copy()
        v_new[0] += px / m
        v_new[1] += py / m
        f_env[0] += px / dt
        f_env[1] += py / dt
        f_env[2] += l1 / dt
        v = v_new
        x += dt * v
        xs[k] = x
        vs[k] = v
        fs[k] = -f_env
        st[k, SURFACE_N] = l1 / dt
        st[k, SLIP_SPEED] = np.sqrt(v[0] ** 2 + v[1] ** 2)
        st[k, STICK] = 1.0 if stick else 0.0
    return xs, vs, fs, st
