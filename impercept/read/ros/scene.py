"""A ROS recording's usable topics and tf tree, every message decoded through ros/sources.py (any
ROS 1 or ROS 2 bag; MCAP with CDR, ROS 1 or JSON channels), connections of one topic merged,
messages in header-stamp order (log time where a stamp is unset); how they are chosen and used:
ros/choice.py, ros/frames.py."""

from __future__ import annotations

import contextlib
import dataclasses
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from impercept.errors import InputError
from impercept.read.ros.bulk import BulkTf, BulkVector
from impercept.read.ros.cdr_fast import fast_kind
from impercept.read.ros.config import TopicConfig
from impercept.read.ros.sources import Connection, Source, open_source
from impercept.read.ros.sqlite_blocks import BlocksUnusableError
from impercept.read.ros.tf_tree import TfBuilder, TfTree, frame_name
from impercept.read.ros.types import ros_type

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
    def decoded(self) -> bool:
        """Every message's values read (not only listed: log times and the first frames)."""
        return self.vector is not None or self.joints is not None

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


def _take(path: Path, topic: str, c: _Collect, msg: Any, fields: tuple[str, ...] | None) -> None:
    """The values of one decoded message into ``c`` (its stamp is taken by the caller)."""
    n = len(c.values) + 1
    if c.type == ENCODERS:
        counts = [float(v) for v in msg.counts]
        if len(counts) != 3:
            raise InputError(f"{path}: topic {topic!r}, message {n}: {len(counts)} encoder counts, need 3")
        c.values.append(counts)
        return
    if c.type == JOINTS:
        names = tuple(str(j) for j in msg.name)
        if c.names is not None and names != c.names:
            raise InputError(
                f"{path}: topic {topic!r}, message {n}: joints {list(names)}, where the first message had "
                f"{list(c.names)}"
            )
        c.values.append(np.asarray(msg.position, dtype=np.float64))
        return
    where, rot = _VALUE[c.type]
    try:
        c.values.append(_xyz(_attr(msg, fields or where)))
    except AttributeError as exc:
        raise InputError(
            f"{path}: topic {topic!r}, message {n}: no field {'.'.join(fields or where)} ({exc})"
        ) from None
    if rot is not None:
        c.rotations.append(_xyzw(_attr(msg, rot)))


def _first(c: _Collect, msg: Any) -> None:
    """Frame ids and joint names from a topic's first message."""
    c.frame_id = frame_name(str(getattr(getattr(msg, "header", None), "frame_id", "")))
    c.child = frame_name(str(getattr(msg, "child_frame_id", "")))
    if c.type == JOINTS:
        c.names = tuple(str(j) for j in msg.name)


def _add_tf(tf: TfBuilder, msg: Any, log_ns: int, static: bool) -> None:
    for tr in msg.transforms:
        t = _stamp(tr) or log_ns
        tf.add(tr.header.frame_id, tr.child_frame_id, t, _xyz(tr.transform.translation),
               _xyzw(tr.transform.rotation), static=static)  # fmt: skip


def _bulk_for(
    path: Path, source: Source, con: Connection, c: _Collect, cfg: TopicConfig, build: TfBuilder
) -> BulkTf | BulkVector | None:
    """The bulk decoder for a topic's messages (tf, or a WrenchStamped of a layout cdr_fast knows,
    ROS 1 or CDR, decoded in full whether listed or not: it costs little more than its log times),
    None where each message is decoded on its own (JSON too)."""
    if con.encoding not in ("ros1", "cdr"):
        return None
    ros1 = con.encoding == "ros1"

    def deserialize(raw: bytes) -> Any:
        return source.deserialize(raw, con)

    if c.type == TF:
        static = con.topic.rstrip("/").endswith("tf_static")
        return BulkTf(build, static, ros1, deserialize, lambda b, msg, t: _add_tf(b, msg, t, static))
    if c.type != WRENCH:
        return None
    fields = cfg.force_field or _VALUE[WRENCH][0]
    layout = fast_kind(WRENCH, fields, None)
    if layout is None:
        return None

    def one(msg: Any, log_ns: int) -> tuple[int, tuple[float, float, float]]:
        if c.frame_id is None:
            _first(c, msg)
        try:
            vec = _xyz(_attr(msg, fields))
        except AttributeError as exc:
            raise InputError(f"{path}: topic {con.topic!r}: no field {'.'.join(fields)} ({exc})") from None
        return (_stamp(msg) if cfg.time == "header" else 0) or log_ns, vec

    return BulkVector(layout, ros1, cfg.time == "header", deserialize, one)


def _connections(
    source: Source, got: dict[str, _Collect], others: dict[str, str], *, read_tf: bool, only: set[str] | None
) -> list[Connection]:
    """The connections to read (usable types, those in ``only`` where given; tf unless ``read_tf``
    is False), the others listed."""
    wanted = []
    for con in source.connections:
        if only is not None and con.topic not in only and not (read_tf and ros_type(con.msgtype) == TF):
            continue
        kind = ros_type(con.msgtype)
        if kind not in _VALUE and kind not in (ENCODERS, JOINTS, TF):
            others[con.topic] = kind
            continue
        got.setdefault(con.topic, _Collect(kind)).connections += 1
        if kind != TF or read_tf:
            wanted.append(con)
    return wanted


def _finish(bulk: dict[str, BulkTf | BulkVector | None], got: dict[str, _Collect]) -> None:
    """The last blocks decoded; a vector topic's stamps and values taken from its arrays."""
    for topic, fast in bulk.items():
        if isinstance(fast, BulkTf):
            fast.flush()
        elif isinstance(fast, BulkVector):
            got[topic].stamps, got[topic].values = fast.arrays()  # type: ignore[assignment]


def _one(path: Path, topic: str, c: _Collect, msg: Any, log_ns: int, cfg: TopicConfig) -> None:
    """A message decoded: its stamp (header.stamp where set and asked for, else log time) and values."""
    if c.frame_id is None:
        _first(c, msg)
    c.stamps.append((_stamp(msg) if cfg.time == "header" else 0) or log_ns)
    _take(path, topic, c, msg, cfg.force_field if c.type == WRENCH else cfg.position_field)


def read_scene(
    path: Path,
    cfg: TopicConfig,
    *,
    full: set[str] | None = None,
    tf: TfTree | None = None,
    only: set[str] | None = None,
    source: Source | None = None,
) -> Scene:
    """The usable topics of a ROS 1 bag, ROS 2 bag or MCAP file (ros/sources.py).

    ``full``: the topics whose every message is decoded (None: all; WrenchStamped topics the
    bulk decoder takes always are); the others are listed with their log times and their first
    message's frames only (choosing among them needs no more). ``tf``: the tree already read
    (then /tf and /tf_static are not read again). ``only``: read these topics (and tf) only.
    ``source``: the recording already open (else it is opened here)."""
    try:
        return _read_scene(path, cfg, full, tf, only, source, blocks=True)
    except BlocksUnusableError:  # a topic's rows out of log-time order: every message through rosbags
        return _read_scene(path, cfg, full, tf, only, source, blocks=False)


def _read_scene(  # noqa: C901 - one loop, one branch per way a message is taken
    path: Path,
    cfg: TopicConfig,
    full: set[str] | None,
    tf: TfTree | None,
    only: set[str] | None,
    opened: Source | None,
    *,
    blocks: bool,
) -> Scene:
    got: dict[str, _Collect] = {}
    others: dict[str, str] = {}
    build = TfBuilder()
    tf_counts: dict[str, int] = {}
    try:
        with open_source(path) if opened is None else contextlib.nullcontext(opened) as source:
            wanted = _connections(source, got, others, read_tf=tf is None, only=only)
            bulk: dict[str, BulkTf | BulkVector | None] = {}
            if blocks:
                wanted = _by_blocks(path, source, wanted, got, bulk, build, tf_counts, cfg)
            for con, log_ns, raw in source.messages(wanted):
                c = got[con.topic]
                if con.topic not in bulk:
                    bulk[con.topic] = _bulk_for(path, source, con, c, cfg, build)
                fast = bulk[con.topic]
                if c.type == TF:
                    tf_counts[con.topic] = tf_counts.get(con.topic, 0) + 1
                if fast is not None:
                    fast.add(raw, log_ns)
                elif c.type == TF:  # a tf topic no bulk decoder takes (JSON): one message at a time
                    static = con.topic.rstrip("/").endswith("tf_static")
                    _add_tf(build, source.deserialize(raw, con), log_ns, static)
                elif full is None or con.topic in full:
                    _one(path, con.topic, c, source.deserialize(raw, con), log_ns, cfg)
                else:  # listed only: log times, and the frames of the first message
                    if c.frame_id is None:
                        _first(c, source.deserialize(raw, con))
                    c.stamps.append(log_ns)
            _finish(bulk, got)
    except (InputError, BlocksUnusableError):
        raise
    except Exception as exc:  # rosbags raises many kinds; each is a file it cannot read
        raise InputError(f"{path}: cannot read it as a ROS recording: {exc}") from None
    others.update(
        {n: f"{c.type}, no messages" for n, c in got.items() if c.type != TF and len(c.stamps) == 0}
    )
    topics = {n: _topic(n, c) for n, c in got.items() if c.type != TF and len(c.stamps) > 0}
    tree = tf if tf is not None else (None if build.empty else build.tree(f"{path}: tf"))
    return Scene(path, topics, others, tree, tf_counts)


def _by_blocks(
    path: Path, source: Source, wanted: list[Connection], got: dict[str, _Collect],
    bulk: dict[str, BulkTf | BulkVector | None], build: TfBuilder, tf_counts: dict[str, int],
    cfg: TopicConfig,
) -> list[Connection]:  # fmt: skip
    """The topics a bulk decoder takes and the source gives as byte blocks (a ROS 2 sqlite3 bag),
    read so, with no Python object per message; the connections left for ``messages``."""
    rest = []
    for con in wanted:
        c = got[con.topic]
        fast = _bulk_for(path, source, con, c, cfg, build)
        if isinstance(fast, BulkVector) and cfg.time == "header":
            # header stamps all set and strictly rising in row order sort the same whatever the
            # log times: these are not fetched (else the topic is read again with them)
            quick = source.blocks(con, log_times=False)
            if quick is not None:
                for buf, starts, ends, logs in quick:
                    fast.add_block(buf, starts, ends, logs)
                stamps, _values = fast.arrays()
                if stamps.shape[0] == 0 or (stamps[0] > 0 and np.all(stamps[1:] > stamps[:-1])):
                    bulk[con.topic] = fast
                    continue
                c.frame_id = None
                fast = _bulk_for(path, source, con, c, cfg, build)
        blocks = source.blocks(con) if fast is not None else None
        if fast is None or blocks is None:
            rest.append(con)
            continue
        bulk[con.topic] = fast
        for buf, starts, ends, logs in blocks:
            fast.add_block(buf, starts, ends, logs)
            if c.type == TF:
                tf_counts[con.topic] = tf_counts.get(con.topic, 0) + int(starts.shape[0])
    return rest


def _topic(name: str, c: _Collect) -> Topic:
    """The collected messages in header-stamp order (a listed-only topic: its log times)."""
    stamps = np.asarray(c.stamps, dtype=np.int64)
    in_order = bool(np.all(stamps[1:] >= stamps[:-1]))
    order = slice(None) if in_order else np.argsort(stamps, kind="stable")  # the same order either way
    topic = Topic(name, c.type, stamps[order], c.frame_id or "", c.child, connections=c.connections)
    topic.joint_names = c.names or ()
    if len(c.values) == 0:
        return topic
    values = np.asarray(c.values, dtype=np.float64)[order]
    if c.type in (ENCODERS, JOINTS):
        topic.joints = values
    else:
        topic.vector = values
        topic.rotation = np.asarray(c.rotations, dtype=np.float64)[order] if c.rotations else None
    return topic
