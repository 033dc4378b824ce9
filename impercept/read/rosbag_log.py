"""ROS 1 bags, ROS 2 bag folders (sqlite3 or mcap storage), standalone .db3 and ROS-encoded .mcap
files, through rosbags (message definitions from the file, ROS 2 Humble types otherwise).

Found by type: geometry_msgs/WrenchStamped (force); for the position, in this order (the joint
encoders are what an arm measures): impercept_msgs/EncoderCounts (counts), sensor_msgs/JointState
(angles: the three named in ``[ros] joints``, or the only three there are), then
geometry_msgs/PoseStamped or PointStamped (tip, base frame).
``[ros] force_topic`` / ``position_topic`` choose among several. Times and the force's sign as in
the MCAP reader: header.stamp where set (``[ros] time = "log"`` for log time), and a
WrenchStamped is the force on the sensor, negated unless ``[ros] force_sign = 1``.
"""

from __future__ import annotations

import functools
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

from impercept.errors import InputError
from impercept.read.align import streams_from_topics
from impercept.read.base import register_reader
from impercept.read.conventions import force_frame
from impercept.read.records import Streams
from impercept.read.ros_json import FORCE_TYPES, POSITION_TYPES, VALUE_PATHS, field_path, ros_type

__all__ = ["ENCODER_COUNTS_MSG", "JOINT_TYPES", "RosbagReader", "attr_path", "message_stamp_ns", "typestore"]

JOINT_TYPES = ("impercept_msgs/EncoderCounts", "sensor_msgs/JointState")
ENCODER_COUNTS_MSG = """\
# Encoder counts of the arm's joints, as read from the quadrature decoders.
std_msgs/Header header
int64[] counts
"""


@functools.cache
def typestore() -> Typestore:
    """ROS 2 Humble's types plus impercept_msgs/msg/EncoderCounts (for files without definitions)."""
    store = get_typestore(Stores.ROS2_HUMBLE)
    store.register(get_types_from_msg(ENCODER_COUNTS_MSG, "impercept_msgs/msg/EncoderCounts"))
    return store


def attr_path(msg: Any, path: Sequence[str]) -> Any:
    """msg.a.b... for path ("a", "b", ...) of a decoded ROS message."""
    for key in path:
        msg = getattr(msg, key)
    return msg


def message_stamp_ns(msg: Any) -> int | None:
    """header.stamp of a decoded ROS 1 or ROS 2 message in ns; None when absent or zero."""
    try:
        st = msg.header.stamp
    except AttributeError:
        return None
    ns = int(st.sec) * 1_000_000_000 + int(getattr(st, "nanosec", getattr(st, "nsec", 0)))
    return ns or None


class RosbagReader:
    """Everything rosbags opens: .bag, ROS 2 bag folders, .db3, and ROS-encoded .mcap."""

    name = "rosbag"

    def can_read(self, path: Path) -> bool:
        if path.is_dir():
            return (path / "metadata.yaml").is_file()
        return path.is_file() and path.suffix.lower() in {".bag", ".db3"}

    def read(self, path: Path, config: Mapping[str, Any]) -> Streams:
        cfg = dict(config.get("ros", {}))
        time_source = str(cfg.get("time", "header"))
        force_sign = float(cfg.get("force_sign", -1.0))
        store = typestore()
        try:
            with AnyReader([path], default_typestore=store) as reader:
                conns = {c.topic: c for c in reader.connections}
                types = {t: ros_type(c.msgtype) for t, c in conns.items()}
                found = ", ".join(f"{t} ({ty})" for t, ty in sorted(types.items())) or "none"
                force = _choose(path, types, cfg.get("force_topic"), FORCE_TYPES, "force", found)
                pos = _choose(
                    path, types, cfg.get("position_topic"), JOINT_TYPES + POSITION_TYPES, "position", found
                )
                data: dict[str, tuple[list[int], list[Sequence[float]]]] = {force: ([], []), pos: ([], [])}
                joint_names = cfg.get("joints")
                for con, log_ns, raw in reader.messages(connections=[conns[force], conns[pos]]):
                    stamps, values = data[con.topic]
                    msg = reader.deserialize(raw, con.msgtype)
                    kind = types[con.topic]
                    role = "force" if con.topic == force else "position"
                    values.append(
                        _value(
                            path,
                            con.topic,
                            len(values) + 1,
                            kind,
                            msg,
                            joint_names,
                            field_path(kind, cfg, role),
                        )
                    )
                    head = message_stamp_ns(msg) if time_source == "header" else None
                    stamps.append(head if head is not None else log_ns)
        except InputError:
            raise
        except Exception as exc:  # rosbags raises many kinds; each is a file it cannot read
            raise InputError(f"{path}: cannot read it as a ROS bag: {exc}") from None
        q_unit = {"sensor_msgs/JointState": "rad", "impercept_msgs/EncoderCounts": "counts"}.get(
            types[pos], ""
        )
        return streams_from_topics(
            path,
            force,
            data[force],
            pos,
            data[pos],
            force_sign=force_sign,
            q_unit=q_unit,
            force_frame=force_frame(cfg, joints=bool(q_unit), path=path),
            details={
                "reader": self.name,
                "force_topic": force,
                "position_topic": pos,
                "position_type": types[pos],
                "time": "header.stamp (log time where unset)" if time_source == "header" else "log time",
            },
        )


def _choose(
    path: Path, types: Mapping[str, str], wanted: Any, kinds: tuple[str, ...], what: str, found: str
) -> str:
    if wanted is not None:
        if wanted not in types:
            raise InputError(f"{path}: no topic {wanted!r} (config [ros] {what}_topic); topics: {found}")
        if types[wanted] not in kinds:
            raise InputError(f"{path}: topic {wanted!r} is {types[wanted]}, not {' or '.join(kinds)}")
        return str(wanted)
    hits = [t for kind in kinds for t, ty in sorted(types.items()) if ty == kind]
    if not hits:
        raise InputError(
            f"{path}: no {what} topic of type {' or '.join(kinds)}; topics: {found}; "
            f"name one with [ros] {what}_topic in the config"
        )
    return hits[0]


def _value(
    path: Path, topic: str, index: int, kind: str, msg: Any, joint_names: Any, where: tuple[str, ...]
) -> Sequence[float]:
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


register_reader(RosbagReader())
