"""Simulator family B's physics (written apart from family A: impercept/simulate/contact.py).

One numba integrator (semi-implicit Euler at ``SUBSTEP_S``) for both experiments:

- the tip is a point mass m driven by a hand modelled as an impedance tracking a reference
  trajectory: F_hand = K_h (x_ref - x) + B_h (v_ref - v) + tremor (family A drives the tip with
  a trajectory through an arm);
- contact by penalty with Hunt-Crossley damping, F_n = k_c delta (1 + lambda d(delta)/dt) >= 0
  (family A: a constraint integrator);
- friction by the LuGre bristle model per unit normal force,
  dz/dt = v - sigma0 |v| z / g(v), g(v) = mu_c + (mu_s - mu_c) exp(-(v / v_s)^2),
  F_t = F_n (sigma0 z + sigma1 dz/dt + sigma2 v) (family A: switching stick-slip);
- the weighing machine's plate: a mass on a spring and damper that stops on its frame through a
  stiff penalty contact; the sponge: a standard linear solid (spring k0 in parallel with a
  Maxwell arm k1, c1: hysteresis) plus a viscosity c_s, pushing only (never pulling).

All forces here are those the environment applies to the tip; ``f`` returned is the force the
tip applies to the environment (minus it), the sign ALGORITHM.md's logs use.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

__all__ = ["SUBSTEP_S", "integrate"]

SUBSTEP_S = 1e-4
"""Integration step [s] (10 kHz; the stiffest mode, the frame stop on the plate, has w dt < 0.1)."""

# parameter vector layout (``integrate``'s ``prm``)
TIP_KG, HAND_K, HAND_B, CONTACT_K, HC_LAMBDA, MU_C, MU_S, V_S, SIGMA0, SIGMA1, SIGMA2 = range(11)
PLATE_KG, SPRING_K, SPRING_B, TRAVEL, STOP_K, STOP_B = range(11, 17)
SPONGE_Y, SPONGE_K0, SPONGE_K1, SPONGE_C1, SPONGE_C = range(17, 22)
MODE = 22
"""0: weighing machine (plate, spring, frame stop); 1: mouse pad (rigid top at z = 0) and sponge."""
N_PRM = 23


@njit(cache=True)
def _lugre(v: float, z: float, prm: NDArray[np.float64]) -> tuple[float, float]:
    """(dz/dt, friction per unit normal force opposing v) of one bristle axis."""
    g = prm[MU_C] + (prm[MU_S] - prm[MU_C]) * math.exp(-((v / prm[V_S]) ** 2))
    dz = v - prm[SIGMA0] * abs(v) * z / g
    return dz, prm[SIGMA0] * z + prm[SIGMA1] * dz + prm[SIGMA2] * v


@njit(cache=True)
def integrate(  # noqa: PLR0915 - one integrator step reads best in one place
    x_ref: NDArray[np.float64], v_ref: NDArray[np.float64], tremor: NDArray[np.float64],
    x0: NDArray[np.float64], prm: NDArray[np.float64],
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:  # fmt: skip
    """Integrate over the fine samples of x_ref (M, 3) [m], v_ref (M, 3) [m/s], tremor (M, 3) [N].

    Returns x (M, 3) [m], a (M, 3) [m/s^2] of the tip, f (M, 3) [N] the tip applies to the
    environment, and state (M, 3): [contact normal force, plate (or sponge) depth, tangential
    speed] per sample.
    """
    m = x_ref.shape[0]
    dt = SUBSTEP_S
    x = x0.copy()
    v = np.zeros(3)
    zb = np.zeros(2)  # bristles in x, y
    zp = 0.0  # plate top (weighing) [m]
    vp = 0.0
    s_m = 0.0  # Maxwell arm's damper extension (sponge) [m]
    d_prev = 0.0
    xs = np.empty((m, 3))
    acc = np.empty((m, 3))
    fs = np.empty((m, 3))
    st = np.empty((m, 3))
    mode = int(prm[MODE])
    for k in range(m):
        top = zp if mode == 0 else 0.0
        vtop = vp if mode == 0 else 0.0
        delta = top - x[2]
        ddelta = vtop - v[2]
        fn = 0.0
        if delta > 0.0:
            fn = max(0.0, prm[CONTACT_K] * delta * (1.0 + prm[HC_LAMBDA] * ddelta))
        f_env = np.zeros(3)  # environment on tip
        f_env[2] = fn
        vt = math.sqrt(v[0] ** 2 + v[1] ** 2)
        if fn > 0.0:
            for a in range(2):
                dz, mu = _lugre(v[a], zb[a], prm)
                zb[a] += dt * dz
                f_env[a] -= fn * mu
        else:
            zb[:] = 0.0
        depth = 0.0
        if mode == 1:
            d = prm[SPONGE_Y] - x[1]
            if d > 0.0:
                dd = (d - d_prev) / dt
                s_m += dt * prm[SPONGE_K1] * (d - s_m) / prm[SPONGE_C1]
                fsp = prm[SPONGE_K0] * d + prm[SPONGE_K1] * (d - s_m) + prm[SPONGE_C] * dd
                f_env[1] += max(0.0, fsp)
                depth = d
            else:
                s_m = 0.0
                d = 0.0
            d_prev = d
        else:
            # the plate: spring, damper, frame stop below -travel, the tip's push from above
            fp = -prm[SPRING_K] * zp - prm[SPRING_B] * vp - fn
            if zp < -prm[TRAVEL]:
                fp += max(0.0, prm[STOP_K] * (-prm[TRAVEL] - zp) - prm[STOP_B] * vp)
            vp += dt * fp / prm[PLATE_KG]
            zp += dt * vp
            depth = -zp
        f_hand = prm[HAND_K] * (x_ref[k] - x) + prm[HAND_B] * (v_ref[k] - v) + tremor[k]
        a_tip = (f_hand + f_env) / prm[TIP_KG]
        v += dt * a_tip
        x += dt * v
        xs[k] = x
        acc[k] = a_tip
        fs[k] = -f_env
        st[k, 0] = fn
        st[k, 1] = depth
        st[k, 2] = vt
    return xs, acc, fs, st
