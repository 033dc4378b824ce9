"""Conventions every reader shares, set in any reader's config table."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

from impercept.errors import InputError

__all__ = ["force_frame"]


def force_frame(cfg: Mapping[str, Any], *, joints: bool, path: Path) -> str:
    """``force_frame = "sensor"`` (the default with joint positions: the kinematics rotates the
    force into the base frame) or ``"base"`` (the force already is in the base frame)."""
    frame = str(cfg.get("force_frame", "sensor" if joints else "base"))
    if frame not in {"sensor", "base"}:
        raise InputError(f'{path}: config force_frame = {frame!r}: use "sensor" or "base"')
    if frame == "sensor" and not joints:
        raise InputError(
            f'{path}: config force_frame = "sensor" needs joint positions, to know how the sensor is turned'
        )
    return frame
