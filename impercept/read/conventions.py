"""Conventions every reader shares, set in any reader's config table."""

from __future__ import annotations

from pathlib import Path

from impercept.errors import InputError

__all__ = ["force_frame"]


def force_frame(value: str | None, *, joints: bool, path: Path, table: str) -> str:
    """The force's frame for a log: ``value`` (a validated ``force_frame``: "sensor", "base" or
    None for the default) where it fits: "sensor" (the default with joint positions: the
    kinematics rotates the force into the base frame) or "base" (the force already is)."""
    frame = value or ("sensor" if joints else "base")
    if frame == "sensor" and not joints:
        raise InputError(
            f'{path}: config [{table}] force_frame = "sensor" needs joint positions, to know how the '
            "sensor is turned"
        )
    return frame
