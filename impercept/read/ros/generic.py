"""Any file rosbags opens (ROS 1 bags, ROS 2 bag folders, .db3, ROS-encoded .mcap), every message
decoded by rosbags into a Python object: any type, any field, named joints; and the listing of
its topics for ``impercept inspect``."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from rosbags.highlevel import AnyReader

from impercept.errors import InputError
from impercept.read.base import StreamInfo
from impercept.read.ros.config import TopicConfig
from impercept.read.ros.topics import choose_topic, collect_topics, ros_streams
from impercept.read.ros.types import ros_type, typestore
from impercept.records import Streams

__all__ = ["list_streams", "read_generic"]


def read_generic(path: Path, cfg: TopicConfig) -> Streams:
    """The two chosen topics, message by message through rosbags' deserialiser."""
    try:
        with AnyReader([path], default_typestore=typestore()) as reader:
            conns = {c.topic: c for c in reader.connections}
            types = {t: ros_type(c.msgtype) for t, c in conns.items()}
            force = choose_topic(path, types, cfg, "force")
            pos = choose_topic(path, types, cfg, "position")
            decoded = (
                (con.topic, log_ns, reader.deserialize(raw, con.msgtype))
                for con, log_ns, raw in reader.messages(connections=[conns[force], conns[pos]])
            )
            data = collect_topics(path, cfg, types, force, pos, decoded)
            counts = {t: _listed(reader, conns[t]) for t in (force, pos)}
    except InputError:
        raise
    except Exception as exc:  # rosbags raises many kinds; each is a file it cannot read
        raise InputError(f"{path}: cannot read it as a ROS bag: {exc}") from None
    for topic, listed in counts.items():
        got = len(data[topic][1])
        if got < listed:  # an index that lost entries: rosbags reads what it still points to
            raise InputError(
                f"{path}: topic {topic!r}: {got} of the {listed} messages the bag's own records count "
                "can be read: its index is damaged, and which are missing cannot be told; rebuild "
                "the index (rosbag reindex) or re-record"
            )
    return ros_streams(path, cfg, force, data[force], pos, data[pos], types[pos])


def _listed(reader: AnyReader, con: Any) -> int:
    """How many messages of a connection the bag's own records count: the metadata's (or the
    index's) count, and for a ROS 1 bag the sum over its chunk-info records, whichever is larger
    (a damaged index under-counts)."""
    count = int(con.msgcount)
    for r in reader.readers:
        infos = getattr(r, "chunk_infos", None) or ()
        count = max(count, sum(int(ci.connection_counts.get(con.id, 0)) for ci in infos))
    return count


def list_streams(path: Path, encoding: str) -> tuple[StreamInfo, ...]:
    """Every topic of the file, its connections merged: type, message count and log-time span."""
    with AnyReader([path], default_typestore=typestore()) as r:
        stamps: dict[str, list[int]] = {c.topic: [] for c in r.connections}
        types = {c.topic: ros_type(c.msgtype) for c in r.connections}
        for con, ns, _raw in r.messages():
            stamps[con.topic].append(ns)
        return tuple(
            StreamInfo(
                topic,
                types[topic],
                encoding,
                len(stamps[topic]),
                min(stamps[topic]) / 1e9 if stamps[topic] else None,
                max(stamps[topic]) / 1e9 if stamps[topic] else None,
            )
            for topic in sorted(stamps)
        )
