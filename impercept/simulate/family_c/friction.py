"""Coulomb friction with a Stribeck curve, solved per time step as an impulse (family C).

The friction coefficient falls from its static value at rest to the Coulomb (kinetic) value
with speed, exponentially (Stribeck exponent 1; family B's LuGre uses a Gaussian):

    mu(v) = mu_c + (mu_s - mu_c) exp(-|v| / v_s)

In a step of a time-stepping scheme the tip's tangential velocity before friction is v* (its
sliding speed at the start of the step, v0). The impulse that would stop it is -m v*; friction
can give at most mu(|v0|) times the normal impulse (mu_s from rest). If that is enough the tip
sticks (v = 0 exactly: the discrete Karnopp model, where in its stick band the friction takes
whatever holds the tip, up to the static limit); else it slips, the friction impulse opposing
v* at its limit. Friction therefore never does positive work on the tip.
"""

from __future__ import annotations

import math

from numba import njit

__all__ = ["friction_impulse", "stribeck_mu"]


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
