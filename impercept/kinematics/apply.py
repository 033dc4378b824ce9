"""The kinematics stage: streams with joint positions -> tip positions and forces in the base frame."""

from __future__ import annotations

import dataclasses

import numpy as np

from impercept.kinematics.chain import forward
from impercept.kinematics.profile import KinematicProfile
from impercept.records import Streams

__all__ = ["to_base_frame"]


def to_base_frame(streams: Streams, profile: KinematicProfile) -> Streams:
    """p = FK(q) (the ball centre), f_base = R_sensor f_sensor; q from counts as the profile says."""
    assert streams.q is not None
    q = profile.counts_to_rad(streams.q) if streams.q_unit == "counts" else streams.q
    p, rot = forward(profile, q)
    f_base = np.einsum("nab,nb->na", rot, streams.f_N) if streams.force_frame == "sensor" else streams.f_N
    details = {
        **streams.details,
        "kinematics": {
            "profile": profile.name,
            "file": str(profile.source),
            "joint_input": streams.q_unit,
            "counts_per_rev": profile.counts_per_rev if streams.q_unit == "counts" else None,
            "force": "sensor frame rotated into the base frame"
            if streams.force_frame == "sensor"
            else "already in the base frame",
        },
    }
    return dataclasses.replace(streams, p_r_m=p, f_N=f_base, q=None, q_unit="", details=details)
