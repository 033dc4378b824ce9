"""The ``[ros]`` and ``[mcap]`` config tables: which topics, fields, times and conventions a
topic-based log is read with, validated once (an unknown key or a bad value is refused with the
value and what is accepted).

    [ros]                          # or [mcap]: the same keys
    force_topic = "/ft/wrench"     # default: the first topic of a force type
    position_topic = "/tip/point"  # default: joints first, then a tip position type
    force_field = "wrench.force"   # where (x, y, z) is; default: the type's usual field
    position_field = "point"
    time = "header"                # "header": header.stamp where set, else the log time; "log"
    force_sign = -1                # -1: a WrenchStamped is the force ON the sensor; 1: BY the tip
    force_frame = "base"           # "sensor" (default with joints) or "base"
    joints = ["shoulder", "elbow", "yaw"]  # a JointState's three arm joints, by name
    tip_frame = "link_probe"       # tf: the tip's frame (default: the leaf below the wrench's frame)
    base_frame = "base_link"       # tf: the frame results are in (default: the root of the tree)
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any

from impercept.errors import ParameterError
from impercept.read.validate import Limits

__all__ = ["TopicConfig"]

_KEYS = (
    "force_field",
    "force_frame",
    "force_sign",
    "force_topic",
    "joints",
    "position_field",
    "position_topic",
    "time",
    "tip_frame",
    "base_frame",
)


@dataclasses.dataclass(frozen=True)
class TopicConfig:
    """One ``[ros]`` or ``[mcap]`` table, validated (``table`` names it in messages)."""

    table: str = "ros"
    force_topic: str | None = None
    position_topic: str | None = None
    force_field: tuple[str, ...] | None = None
    position_field: tuple[str, ...] | None = None
    time: str = "header"
    force_sign: float = -1.0
    force_frame: str | None = None
    """None: the default for the log (sensor with joint positions, base otherwise)."""
    joints: tuple[str, ...] | None = None
    tip_frame: str | None = None
    """The tf frame of the tip (default: the leaf below the wrench's frame, else that frame)."""
    base_frame: str | None = None
    """The tf frame positions and forces are given in (default: the root of the tf tree)."""
    limits: Limits = dataclasses.field(default_factory=Limits)
    """The config's ``[limits]`` (read.validate), not part of this table: set by ``with_limits``."""

    def with_limits(self, config: Mapping[str, Any]) -> TopicConfig:
        """This table with the whole config's ``[limits]``."""
        return dataclasses.replace(self, limits=Limits.from_config(config))

    @classmethod
    def from_table(cls, table: str, cfg: Any) -> TopicConfig:  # noqa: C901, PLR0912 - one check per key
        """The table ``cfg`` (a mapping, or an already validated TopicConfig) of the config."""
        if isinstance(cfg, TopicConfig):
            return cfg if cfg.table == table else dataclasses.replace(cfg, table=table)
        if cfg is None:
            cfg = {}
        where = f"config [{table}]"
        if not isinstance(cfg, Mapping):
            raise ParameterError(f"{where}: a table of keys ({', '.join(_KEYS)}), not {cfg!r}")
        extra = sorted(set(cfg) - set(_KEYS))
        if extra:
            raise ParameterError(f"{where}: unknown key {extra[0]!r}; keys are {', '.join(_KEYS)}")
        topics: dict[str, str | None] = {}
        fields: dict[str, tuple[str, ...] | None] = {}
        for role in ("force", "position"):
            topic = cfg.get(f"{role}_topic")
            if topic is not None and (not isinstance(topic, str) or not topic):
                raise ParameterError(f'{where} {role}_topic = {topic!r}: a topic name, such as "/ft/wrench"')
            topics[role] = topic
            field = cfg.get(f"{role}_field")
            if field is not None and (
                not isinstance(field, str) or not field or any(not p for p in field.split("."))
            ):
                raise ParameterError(
                    f'{where} {role}_field = {field!r}: a field path with dots, such as "wrench.force"'
                )
            fields[role] = tuple(field.split(".")) if field else None
        time = cfg.get("time", "header")
        if time not in ("header", "log"):
            raise ParameterError(f'{where} time = {time!r}: use "header" or "log"')
        sign = cfg.get("force_sign", -1)
        if isinstance(sign, bool) or not isinstance(sign, int | float) or float(sign) not in (1.0, -1.0):
            raise ParameterError(
                f"{where} force_sign = {sign!r}: use -1 (the force on the sensor, as a WrenchStamped "
                "from a sensor is) or 1 (the force applied by the tip)"
            )
        frame = cfg.get("force_frame")
        if frame is not None and frame not in ("sensor", "base"):
            raise ParameterError(f'{where} force_frame = {frame!r}: use "sensor" or "base"')
        joints = cfg.get("joints")
        if joints is not None and (
            not isinstance(joints, list | tuple)
            or len(joints) != 3
            or not all(isinstance(j, str) and j for j in joints)
        ):
            raise ParameterError(
                f"{where} joints = {joints!r}: the names of the arm's three joints, such as "
                '["shoulder", "elbow", "yaw"]'
            )
        frames: dict[str, str | None] = {}
        for key in ("tip_frame", "base_frame"):
            name = cfg.get(key)
            if name is not None and (not isinstance(name, str) or not name.strip("/ ")):
                raise ParameterError(f'{where} {key} = {name!r}: a tf frame name, such as "link_probe"')
            frames[key] = name
        return cls(
            table=table,
            tip_frame=frames["tip_frame"],
            base_frame=frames["base_frame"],
            force_topic=topics["force"],
            position_topic=topics["position"],
            force_field=fields["force"],
            position_field=fields["position"],
            time=str(time),
            force_sign=float(sign),
            force_frame=frame,
            joints=tuple(joints) if joints is not None else None,
        )

    def topic(self, role: str) -> str | None:
        """The configured topic of ``role`` (force or position), or None."""
        return self.force_topic if role == "force" else self.position_topic

    def field(self, role: str) -> tuple[str, ...] | None:
        """The configured field path of ``role`` (force or position), or None."""
        return self.force_field if role == "force" else self.position_field

    @property
    def time_note(self) -> str:
        """How times were taken, for report.json."""
        return "header.stamp (log time where unset)" if self.time == "header" else "log time"
