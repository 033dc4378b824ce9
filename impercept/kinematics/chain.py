"""Forward kinematics of a DH chain for many samples at once, and its geometric Jacobian."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from impercept.kinematics.profile import KinematicProfile

__all__ = ["forward", "frames", "geometric_jacobian"]


def _dh(theta: NDArray[np.float64], d: float, a: float, alpha: float) -> NDArray[np.float64]:
    """A_i = Rot_z(theta) Trans_z(d) Trans_x(a) Rot_x(alpha) for N angles: (N, 4, 4)."""
    n = theta.shape[0]
    ct, st = np.cos(theta), np.sin(theta)
    ca, sa = np.cos(alpha), np.sin(alpha)
    m = np.zeros((n, 4, 4))
    m[:, 0, 0], m[:, 0, 1], m[:, 0, 2], m[:, 0, 3] = ct, -st * ca, st * sa, a * ct
    m[:, 1, 0], m[:, 1, 1], m[:, 1, 2], m[:, 1, 3] = st, ct * ca, -ct * sa, a * st
    m[:, 2, 1], m[:, 2, 2], m[:, 2, 3] = sa, ca, d
    m[:, 3, 3] = 1.0
    return m


def frames(profile: KinematicProfile, q_rad: NDArray[np.float64]) -> list[NDArray[np.float64]]:
    """Base-frame transforms (N, 4, 4) of the base, each link frame, and the tool: 5 in all."""
    n = q_rad.shape[0]
    t = np.broadcast_to(np.eye(4), (n, 4, 4)).copy()
    out = [t]
    for i, j in enumerate(profile.joints):
        t = t @ _dh(j.sign * q_rad[:, i] + j.theta_offset_rad, j.d_m, j.a_m, j.alpha_rad)
        out.append(t)
    tool = np.eye(4)
    tool[:3, :3] = profile.tool_rotation
    tool[:3, 3] = profile.tool_translation_m
    out.append(t @ tool)
    return out


def forward(
    profile: KinematicProfile, q_rad: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Tip positions (N, 3) [m] and sensor-to-base rotations (N, 3, 3) for joint angles (N, 3)."""
    tool = frames(profile, np.asarray(q_rad, dtype=np.float64))[-1]
    return tool[:, :3, 3].copy(), tool[:, :3, :3].copy()


def geometric_jacobian(profile: KinematicProfile, q_rad: NDArray[np.float64]) -> NDArray[np.float64]:
    """dp/dq (N, 3, 3) from the joint axes: column i = sign_i z_{i-1} x (p - o_{i-1})."""
    fr = frames(profile, np.asarray(q_rad, dtype=np.float64))
    p = fr[-1][:, :3, 3]
    cols = []
    for i, j in enumerate(profile.joints):
        z, o = fr[i][:, :3, 2], fr[i][:, :3, 3]
        cols.append(j.sign * np.cross(z, p - o))
    return np.stack(cols, axis=2)
