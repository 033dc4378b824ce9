"""Choosing the force and position topics of a ROS log, reading a value out of a decoded message,
and turning the two topics into Streams (the part every ROS reader shares)."""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from impercept.errors import InputError
from impercept.read.align import StampedData, streams_from_topics
from impercept.read.conventions import force_frame
from impercept.read.ros.config import TopicConfig
from impercept.read.ros.types import (
    FORCE_TYPES,
    JOINT_TYPES,
    POSITION_TYPES,
    VALUE_PATHS,
    attr_path,
    field_path,
    message_stamp_ns,
)
from impercept.records import Streams

__all__ = [
    "POSITION_KINDS",
    "choose_topic",
    "collect_topics",
    "ros_streams",
    "stamps_where_set",
    "topic_list",
    "value_of",
]

POSITION_KINDS = JOINT_TYPES + POSITION_TYPES
"""Position types, in the order they are preferred."""

Q_UNITS = {"sensor_msgs/JointState": "rad", "impercept_msgs/EncoderCounts": "counts"}


def topic_list(types: Mapping[str, str]) -> str:
    """'topic (type), ...' for messages."""
    return ", ".join(f"{t} ({ty})" for t, ty in sorted(types.items())) or "none"


def choose_topic(path: Path, types: Mapping[str, str], cfg: TopicConfig, role: str) -> str:
    """The topic for ``role`` ("force" or "position"): the configured one, else the first of the
    first type that has one (``types``: topic -> ROS type)."""
    kinds = FORCE_TYPES if role == "force" else POSITION_KINDS
    found = topic_list(types)
    wanted = cfg.topic(role)
    if wanted is not None:
        if wanted not in types:
            raise InputError(
                f"{path}: no topic {wanted!r} (config [{cfg.table}] {role}_topic); topics: {found}"
            )
        if types[wanted] not in kinds:
            raise InputError(f"{path}: topic {wanted!r} is {types[wanted]}, not {' or '.join(kinds)}")
        return wanted
    hits = [t for kind in kinds for t, ty in sorted(types.items()) if ty == kind]
    if not hits:
        raise InputError(
            f"{path}: no {role} topic of type {' or '.join(kinds)}; topics: {found}; "
            f"name one with [{cfg.table}] {role}_topic in the config"
        )
    return hits[0]


def value_of(
    path: Path,
    topic: str,
    index: int,
    kind: str,
    msg: Any,
    joint_names: Sequence[str] | None,
    where: tuple[str, ...],
) -> Sequence[float]:
    """The (x, y, z), three counts or three joint angles of message ``index`` (from 1) of ``topic``."""
    if kind in VALUE_PATHS:
        try:
            vec = attr_path(msg, where)
            return (float(vec.x), float(vec.y), float(vec.z))
        except AttributeError as exc:
            raise InputError(
                f"{path}: topic {topic!r}, message {index}: no field {'.'.join(where)} ({exc})"
            ) from None
    if kind == "impercept_msgs/EncoderCounts":
        counts = [float(c) for c in msg.counts]
        if len(counts) != 3:
            raise InputError(
                f"{path}: topic {topic!r}, message {index}: {len(counts)} encoder counts, need 3"
            )
        return counts
    names = list(msg.name)
    pos = np.asarray(msg.position, dtype=np.float64)
    if joint_names is not None:
        missing = [j for j in joint_names if j not in names]
        if missing:
            raise InputError(
                f"{path}: topic {topic!r}, message {index}: no joint {missing[0]!r}; joints: {names}"
            )
        return [float(pos[names.index(j)]) for j in joint_names]
    if pos.shape[0] != 3:
        raise InputError(
            f"{path}: topic {topic!r} has {pos.shape[0]} joints ({', '.join(names)}); name the arm's three "
            "with [ros] joints = [...] in the config"
        )
    angles: list[float] = pos.tolist()
    return angles


def collect_topics(
    path: Path,
    cfg: TopicConfig,
    types: Mapping[str, str],
    force: str,
    pos: str,
    messages: Iterable[tuple[str, int, Any]],
) -> dict[str, tuple[list[int], list[Sequence[float]]]]:
    """The stamps [ns] and values of the force and position topics, from decoded messages
    ``(topic, log time [ns], message)`` in receipt order: the header stamp where ``[ros] time``
    says so and it is set, else the log time (the generic path of every ROS reader)."""
    data: dict[str, tuple[list[int], list[Sequence[float]]]] = {force: ([], []), pos: ([], [])}
    for topic, log_ns, msg in messages:
        stamps, values = data[topic]
        kind = types[topic]
        role = "force" if topic == force else "position"
        values.append(
            value_of(path, topic, len(values) + 1, kind, msg, cfg.joints, field_path(kind, cfg.field(role)))
        )
        head = message_stamp_ns(msg) if cfg.time == "header" else None
        stamps.append(head if head is not None else log_ns)
    return data


def stamps_where_set(
    head: NDArray[np.int64], log_ns: NDArray[np.int64], time_source: str
) -> NDArray[np.int64]:
    """header.stamp (N,) [ns] where set (non-zero) and ``time_source`` is "header", else log time."""
    if time_source != "header":
        return log_ns
    return np.where(head != 0, head, log_ns)


def ros_streams(
    path: Path,
    cfg: TopicConfig,
    force: str,
    force_data: StampedData,
    pos: str,
    pos_data: StampedData,
    pos_type: str,
    *,
    reader: str = "rosbag",
) -> Streams:
    """Streams from the chosen topics' (stamps, values), with the conventions of ``cfg``."""
    q_unit = Q_UNITS.get(pos_type, "")
    return streams_from_topics(
        path,
        force,
        force_data,
        pos,
        pos_data,
        force_sign=cfg.force_sign,
        q_unit=q_unit,
        force_frame=force_frame(cfg.force_frame, joints=bool(q_unit), path=path, table=cfg.table),
        in_place=True,  # the arrays are the reader's own
        limits=cfg.limits,
        details={
            "reader": reader,
            "force_topic": force,
            "position_topic": pos,
            "position_type": pos_type,
            "time": cfg.time_note,
        },
    )
