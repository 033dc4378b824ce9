"""Kinematics: joint positions (encoder counts or radians) -> tip position and sensor rotation."""

from impercept.kinematics.chain import forward, geometric_jacobian
from impercept.kinematics.profile import DEFAULT_PROFILE, KinematicProfile, load_profile

__all__ = ["DEFAULT_PROFILE", "KinematicProfile", "forward", "geometric_jacobian", "load_profile"]
