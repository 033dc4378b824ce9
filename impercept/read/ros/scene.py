"""A ROS recording's usable topics and tf tree, every message decoded by rosbags (any ROS 1 or
ROS 2 file, ROS-encoded MCAP), connections of one topic merged, messages in header-stamp order
(log time where a stamp is unset); how they are chosen and used: ros/choice.py, ros/frames.py."""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray
from rosbags.highlevel import AnyReader

from impercept.errors import InputError
from impercept.read.ros.config import TopicConfig
from impercept.read.ros.tf_tree import TfBuilder, TfTree, frame_name
from impercept.read.ros.types import ros_type, typestore

__all__ = ["ENCODERS", "JOINTS", "POSE_TYPES", "TF", "WRENCH", "Scene", "Topic", "read_scene"]

WRENCH = "geometry_msgs/WrenchStamped"
ENCODERS = "impercept_msgs/EncoderCounts"
JOINTS = "sensor_msgs/JointState"
TF = "tf2_msgs/TFMessage"
POSE_TYPES = (
    "geometry_msgs/PoseStamped",
    "geometry_msgs/TransformStamped",
    "geometry_msgs/PointStamped",
    "nav_msgs/Odometry",
)
_VALUE = {
    WRENCH: (("wrench", "force"), None),
    "geometry_msgs/PoseStamped": (("pose", "position"), ("pose", "orientation")),
    "geometry_msgs/TransformStamped": (("transform", "translation"), ("transform", "rotation")),
    "geometry_msgs/PointStamped": (("point",), None),
    "nav_msgs/Odometry": (("pose", "pose", "position"), ("pose", "pose", "orientation")),
}


@dataclasses.dataclass
class Topic:
    """One topic's messages in header-stamp order (log time where a stamp is unset)."""

    name: str
    type: str
    stamps_ns: NDArray[np.int64]
    frame_id: str = ""
    child_frame_id: str = ""
    vector: NDArray[np.float64] | None = None
    """(N, 3): force, point or position."""
    rotation: NDArray[np.float64] | None = None
    """(N, 4) x y z w: the pose's orientation (PoseStamped, TransformStamped, Odometry)."""
    joint_names: tuple[str, ...] = ()
    joints: NDArray[np.float64] | None = None
    """(N, J) JointState positions or (N, 3) encoder counts."""
    connections: int = 1

    @property
    def count(self) -> int:
        return int(self.stamps_ns.shape[0])

    @property
    def span_ns(self) -> tuple[int, int]:
        return (int(self.stamps_ns[0]), int(self.stamps_ns[-1])) if self.count else (0, 0)


@dataclasses.dataclass
class Scene:
    """What a recording holds: its usable topics, the other topics' types, and its tf tree."""

    path: Path
    topics: dict[str, Topic]
    others: dict[str, str]
    """topic -> type of the topics that are not used (listed in messages)."""
    tf: TfTree | None
    tf_topics: dict[str, int]
    """/tf, /tf_static: how many messages each had."""

    def of_type(self, *types: str) -> list[Topic]:
        return [t for _n, t in sorted(self.topics.items()) if t.type in types]

    def listing(self) -> str:
        every = {**{n: t.type for n, t in self.topics.items()}, **self.others}
        return ", ".join(f"{n} ({ty})" for n, ty in sorted(every.items())) or "none"


def _attr(msg: Any, path: Sequence[str]) -> Any:
    for key in path:
        msg = getattr(msg, key)
    return msg


def _stamp(msg: Any) -> int:
    """header.stamp [ns] of a ROS 1 or ROS 2 message; 0 when absent or unset."""
    try:
        st = msg.header.stamp
    except AttributeError:
        return 0
    return int(st.sec) * 1_000_000_000 + int(getattr(st, "nanosec", getattr(st, "nsec", 0)))


def _xyz(v: Any) -> tuple[float, float, float]:
    return float(v.x), float(v.y), float(v.z)


def _xyzw(q: Any) -> tuple[float, float, float, float]:
    return float(q.x), float(q.y), float(q.z), float(q.w)


@dataclasses.dataclass
class _Collect:
    type: str
    stamps: list[int] = dataclasses.field(default_factory=list)
    values: list[Any] = dataclasses.field(default_factory=list)
    rotations: list[Any] = dataclasses.field(default_factory=list)
    frame_id: str | None = None
    child: str = ""
    names: tuple[str, ...] | None = None
    connections: int = 0


def read_scene(path: Path, cfg: TopicConfig) -> Scene:  # noqa: C901, PLR0912, PLR0915
    """Every usable topic of a ROS 1 bag, ROS 2 bag or ROS-encoded MCAP, through rosbags."""
    time_source = cfg.time
    force_field, position_field = cfg.force_field, cfg.position_field
    got: dict[str, _Collect] = {}
    others: dict[str, str] = {}
    tf = TfBuilder()
    tf_counts: dict[str, int] = {}
    try:
        with AnyReader([path], default_typestore=typestore()) as reader:
            wanted = []
            for con in reader.connections:
                kind = ros_type(con.msgtype)
                if kind in _VALUE or kind in (ENCODERS, JOINTS, TF):
                    c = got.setdefault(con.topic, _Collect(kind))
                    c.connections += 1
                    wanted.append(con)
                else:
                    others[con.topic] = kind
            for con, log_ns, raw in reader.messages(connections=wanted):
                msg: Any = reader.deserialize(raw, con.msgtype)
                c = got[con.topic]
                if c.type == TF:
                    static = con.topic.rstrip("/").endswith("tf_static")
                    tf_counts[con.topic] = tf_counts.get(con.topic, 0) + 1
                    for tr in msg.transforms:
                        t = _stamp(tr) or log_ns
                        tf.add(tr.header.frame_id, tr.child_frame_id, t, _xyz(tr.transform.translation),
                               _xyzw(tr.transform.rotation), static=static)  # fmt: skip
                    continue
                head = _stamp(msg) if time_source == "header" else 0
                c.stamps.append(head or log_ns)
                if c.frame_id is None:
                    c.frame_id = frame_name(str(getattr(getattr(msg, "header", None), "frame_id", "")))
                    c.child = frame_name(str(getattr(msg, "child_frame_id", "")))
                if c.type == ENCODERS:
                    counts = [float(v) for v in msg.counts]
                    if len(counts) != 3:
                        raise InputError(
                            f"{path}: topic {con.topic!r}, message {len(c.values) + 1}: "
                            f"{len(counts)} encoder counts, need 3"
                        )
                    c.values.append(counts)
                    continue
                if c.type == JOINTS:
                    names = tuple(str(n) for n in msg.name)
                    if c.names is None:
                        c.names = names
                    elif names != c.names:
                        raise InputError(
                            f"{path}: topic {con.topic!r}, message {len(c.values) + 1}: joints "
                            f"{list(names)}, where the first message had {list(c.names)}"
                        )
                    c.values.append(np.asarray(msg.position, dtype=np.float64))
                    continue
                where, rot = _VALUE[c.type]
                custom = force_field if c.type == WRENCH else position_field
                try:
                    c.values.append(_xyz(_attr(msg, custom or where)))
                except AttributeError as exc:
                    raise InputError(
                        f"{path}: topic {con.topic!r}, message {len(c.values) + 1}: no field "
                        f"{'.'.join(custom or where)} ({exc})"
                    ) from None
                if rot is not None:
                    c.rotations.append(_xyzw(_attr(msg, rot)))
    except InputError:
        raise
    except Exception as exc:  # rosbags raises many kinds; each is a file it cannot read
        raise InputError(f"{path}: cannot read it as a ROS bag: {exc}") from None
    topics = {}
    for name, c in got.items():
        if c.type == TF or not c.stamps:
            if c.type != TF:
                others[name] = f"{c.type}, no messages"
            continue
        stamps = np.asarray(c.stamps, dtype=np.int64)
        order = np.argsort(stamps, kind="stable")  # header-stamp order
        stamps = stamps[order]
        values = np.asarray(c.values, dtype=np.float64)[order]
        rotations = np.asarray(c.rotations, dtype=np.float64)[order] if c.rotations else None
        topic = Topic(name, c.type, stamps, c.frame_id or "", c.child, connections=c.connections)
        if c.type in (ENCODERS, JOINTS):
            topic.joints, topic.joint_names = values, c.names or ()
        else:
            topic.vector, topic.rotation = values, rotations
        topics[name] = topic
    return Scene(path, topics, others, None if tf.empty else tf.tree(f"{path}: tf"), tf_counts)
