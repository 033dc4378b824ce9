"""A robot's kinematic profile (a DH table, encoder decoding and the tool), read from TOML."""

from __future__ import annotations

import dataclasses
import math
import tomllib
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from impercept.errors import ParameterError

__all__ = ["DEFAULT_PROFILE", "DhJoint", "KinematicProfile", "load_profile"]

DEFAULT_PROFILE = Path(__file__).with_name("minirobot.toml")


@dataclasses.dataclass(frozen=True)
class DhJoint:
    """One revolute joint: theta = sign * q + theta_offset, then d, a, alpha (DH)."""

    d_m: float
    a_m: float
    alpha_rad: float
    theta_offset_rad: float = 0.0
    sign: float = 1.0


@dataclasses.dataclass(frozen=True)
class KinematicProfile:
    """Joints, encoder decoding and tool of a three-joint arm."""

    name: str
    joints: tuple[DhJoint, ...]
    counts_per_rev: float
    zero_counts: tuple[float, ...]
    tool_translation_m: NDArray[np.float64]
    tool_rotation: NDArray[np.float64]
    """3x3 rotation of the sensor frame relative to the last link frame."""
    source: Path

    def counts_to_rad(self, counts: NDArray[np.float64]) -> NDArray[np.float64]:
        """Encoder counts (N, 3) -> joint angles q (N, 3) [rad]."""
        q: NDArray[np.float64] = 2.0 * math.pi * (counts - np.asarray(self.zero_counts)) / self.counts_per_rev
        return q


def _rpy(roll: float, pitch: float, yaw: float) -> NDArray[np.float64]:
    cr, sr, cp, sp, cy, sy = (
        math.cos(roll),
        math.sin(roll),
        math.cos(pitch),
        math.sin(pitch),
        math.cos(yaw),
        math.sin(yaw),
    )
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    rot: NDArray[np.float64] = rz @ ry @ rx
    return rot


def _number(src: Path, where: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise ParameterError(f"{src}: {where} = {value!r} must be a finite number")
    return float(value)


def load_profile(path: Path | None = None) -> KinematicProfile:
    """The profile in ``path`` (TOML as minirobot.toml), or the Mini-Robot default."""
    src = Path(path) if path is not None else DEFAULT_PROFILE
    try:
        doc = tomllib.loads(src.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ParameterError(f"{src}: kinematics file not found") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ParameterError(f"{src}: not valid TOML: {exc}") from None
    joints_doc = doc.get("joints", [])
    if not isinstance(joints_doc, list) or len(joints_doc) != 3:
        raise ParameterError(f"{src}: needs exactly three [[joints]] tables (found {len(joints_doc)})")
    joints = []
    for i, j in enumerate(joints_doc, start=1):
        try:
            joints.append(
                DhJoint(
                    d_m=_number(src, f"joint {i} d_m", j["d_m"]),
                    a_m=_number(src, f"joint {i} a_m", j["a_m"]),
                    alpha_rad=_number(src, f"joint {i} alpha_rad", j["alpha_rad"]),
                    theta_offset_rad=_number(
                        src, f"joint {i} theta_offset_rad", j.get("theta_offset_rad", 0.0)
                    ),
                    sign=_number(src, f"joint {i} sign", j.get("sign", 1)),
                )
            )
        except KeyError as exc:
            raise ParameterError(f"{src}: joint {i} has no {exc.args[0]}") from None
    enc = doc.get("encoders", {})
    cpr = _number(src, "encoders.counts_per_rev", enc.get("counts_per_rev", 16000))
    if cpr <= 0:
        raise ParameterError(f"{src}: encoders.counts_per_rev = {cpr} must be positive")
    zero = tuple(_number(src, "encoders.zero_counts", z) for z in enc.get("zero_counts", [0, 0, 0]))
    tool = doc.get("tool", {})
    trans = np.array([_number(src, "tool.translation_m", v) for v in tool.get("translation_m", [0, 0, 0])])
    rpy = [_number(src, "tool.rotation_rpy_rad", v) for v in tool.get("rotation_rpy_rad", [0, 0, 0])]
    if len(zero) != 3 or trans.shape != (3,) or len(rpy) != 3:
        raise ParameterError(f"{src}: zero_counts, translation_m and rotation_rpy_rad need three values each")
    return KinematicProfile(str(doc.get("name", src.stem)), tuple(joints), cpr, zero, trans, _rpy(*rpy), src)
