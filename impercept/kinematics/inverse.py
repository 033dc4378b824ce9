"""Closed-form inverse kinematics of the Mini-Robot's shape (yaw, then two parallel pitch joints),
for writing simulated tip paths as joint angles and encoder counts."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from impercept.errors import ParameterError
from impercept.kinematics.profile import KinematicProfile

__all__ = ["inverse"]


def inverse(
    profile: KinematicProfile, p_m: NDArray[np.float64], *, elbow_up: bool = True
) -> NDArray[np.float64]:
    """Joint angles (N, 3) [rad] that put the tip at p_m (N, 3): base yaw, shoulder, elbow.

    Needs the profile's shape: joint 1 with alpha = pi/2 and a = 0, joints 2 and 3 with alpha = 0
    and d = 0, and a tool offset along the last link's x axis with no rotation.
    """
    j1, j2, j3 = profile.joints
    tool = profile.tool_translation_m
    shape_ok = (
        abs(j1.alpha_rad - math.pi / 2) < 1e-12
        and j1.a_m == 0
        and j2.alpha_rad == 0
        and j3.alpha_rad == 0
        and j2.d_m == 0
        and j3.d_m == 0
        and tool[1] == 0
        and tool[2] == 0
        and np.allclose(profile.tool_rotation, np.eye(3))
    )
    if not shape_ok:
        raise ParameterError(f"{profile.source}: closed-form inverse kinematics needs the Mini-Robot's shape")
    a2, a3 = j2.a_m, j3.a_m + float(tool[0])
    x, y, z = p_m[:, 0], p_m[:, 1], p_m[:, 2]
    theta1 = np.arctan2(y, x)
    r = np.hypot(x, y)
    h = z - j1.d_m
    c3 = (r * r + h * h - a2 * a2 - a3 * a3) / (2 * a2 * a3)
    if np.any(np.abs(c3) > 1):
        k = int(np.argmax(np.abs(c3) > 1))
        raise ParameterError(f"tip position {p_m[k].tolist()} is out of the arm's reach")
    theta3 = -np.arccos(c3) if elbow_up else np.arccos(c3)
    theta2 = np.arctan2(h, r) - np.arctan2(a3 * np.sin(theta3), a2 + a3 * np.cos(theta3))
    thetas = np.column_stack([theta1, theta2, theta3])
    q = np.empty_like(thetas)
    for i, j in enumerate(profile.joints):
        q[:, i] = (thetas[:, i] - j.theta_offset_rad) / j.sign
    return q
