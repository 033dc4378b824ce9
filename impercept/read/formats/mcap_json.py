"""MCAP files with JSON channels: geometry_msgs WrenchStamped (force) and PointStamped or
PoseStamped (tip position, base frame), found by their schema names.

Conventions, recorded in report.json:
- time: header.stamp where it is set, else the log time (``[mcap] time = "log"`` forces log time);
  times are seconds from the first sample, the origin is kept in ns for results.mcap.
- force: a WrenchStamped from a sensor is the force ON the sensor; impercept uses its opposite,
  the force applied by the tip (``[mcap] force_sign = 1`` if the file already stores that).
- two streams at different rates: the slower is interpolated linearly onto the faster's times.

The file is read once, in file order, chunk by chunk (mcap_scan): the JSON messages of every
force or position channel are decoded batch by batch into arrays, none is kept as bytes; a file
damaged or cut off is read up to the damage, with a warning. Files whose channels are ROS 1 or
ROS 2 (CDR) without JSON ones are other readers' (mcap_ros1, rosbag2).
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from impercept.errors import InputError
from impercept.notes import add_warning
from impercept.read.align import streams_from_topics
from impercept.read.base import StreamInfo
from impercept.read.conventions import force_frame
from impercept.read.mcap_container import channel_encodings, is_mcap, list_mcap_streams
from impercept.read.mcap_scan import ChannelScan, Decoder, McapScan, scan
from impercept.read.ros.config import TopicConfig
from impercept.read.ros.frames import read_with_frames
from impercept.read.ros.topics import stamps_where_set
from impercept.read.ros.types import FORCE_TYPES, POSITION_TYPES, field_path
from impercept.read.ros_json import decode_json_batch, stamp_ns, vector
from impercept.records import Streams

__all__ = ["READER", "McapJsonReader"]


class McapJsonReader:
    """MCAP logs with JSON-encoded geometry_msgs channels (and any MCAP file without ROS channels,
    which this reader refuses saying what it holds)."""

    name = "mcap"

    def can_read(self, path: Path) -> bool:
        if not is_mcap(path):
            return False
        enc = channel_encodings(path)
        return "json" in enc or not enc & {"cdr", "ros1"}

    def check_config(self, config: Mapping[str, Any]) -> None:
        TopicConfig.from_table("mcap", config.get("mcap"))

    def streams(self, path: Path) -> tuple[StreamInfo, ...]:
        return list_mcap_streams(path)

    def read(self, path: Path, config: Mapping[str, Any]) -> Streams:
        cfg = TopicConfig.from_table("mcap", config.get("mcap")).with_limits(config)
        framed = read_with_frames(path, cfg)  # tf, several candidates, frames that differ
        if framed is not None:
            return framed
        force_frame(cfg.force_frame, joints=False, path=path, table="mcap")  # tip positions: base frame
        errors: dict[str, InputError] = {}
        result = _scan_json(path, cfg, errors)
        topics = result.topics()  # all of them: a summary may lack some
        force_topic = self._choose(path, topics, cfg.force_topic, FORCE_TYPES, "force")
        pos_topic = self._choose(path, topics, cfg.position_topic, POSITION_TYPES, "position")
        data = {}
        for topic in (force_topic, pos_topic):
            if topic in errors:
                raise errors[topic]
            data[topic] = result.by_topic(topic).arrays()
        streams = streams_from_topics(
            path,
            force_topic,
            data[force_topic],
            pos_topic,
            data[pos_topic],
            force_sign=cfg.force_sign,
            q_unit="",
            in_place=True,  # the scan's own arrays
            limits=cfg.limits,
            details={
                "reader": self.name,
                "force_topic": force_topic,
                "position_topic": pos_topic,
                "time": cfg.time_note,
            },
        )
        warning = result.warning(path, float(streams.time_s[-1]))
        if warning:
            add_warning(streams.details, "container-damaged", warning)
        return streams

    @staticmethod
    def _choose(
        path: Path, topics: Mapping[str, tuple[str, str]], wanted: Any, types: tuple[str, ...], what: str
    ) -> str:
        found = (
            ", ".join(f"{t} ({ty or 'no schema'}, {enc})" for t, (ty, enc) in sorted(topics.items()))
            or "none"
        )
        if wanted is not None:
            if wanted not in topics:
                raise InputError(f"{path}: no topic {wanted!r} (config [mcap] {what}_topic); topics: {found}")
            topic = str(wanted)
        else:
            hits = [t for t, (ty, _enc) in sorted(topics.items()) if ty in types]
            if not hits:
                raise InputError(
                    f"{path}: no {what} topic of type {' or '.join(types)}; topics: {found}; "
                    f"name one with [mcap] {what}_topic in the config"
                )
            topic = hits[0]
        ros, enc = topics[topic]
        if ros not in types:
            raise InputError(
                f"{path}: topic {topic!r} is {ros or 'without a schema'}, not {' or '.join(types)}"
            )
        if enc != "json":
            raise InputError(
                f"{path}: topic {topic!r} ({ros}) is {enc}-encoded; this version decodes JSON channels only"
            )
        return topic


def _scan_json(path: Path, cfg: TopicConfig, errors: dict[str, InputError]) -> McapScan:
    """One pass, decoding every JSON channel of a force or position type (InputError where the
    file breaks off before any message)."""

    def decoder_for(info: ChannelScan) -> Decoder | None:
        if info.encoding != "json":
            return None
        if info.ros in FORCE_TYPES:
            role = "force"
        elif info.ros in POSITION_TYPES:
            role = "position"
        else:
            return None  # _choose refuses it, whatever the config says
        return _json_decoder(path, info, field_path(info.ros, cfg.field(role)), cfg.time, errors)

    try:
        result = scan(path, decoder_for)
    except OSError as exc:
        raise InputError(f"{path}: cannot read: {exc.strerror}") from None
    result.refuse_if_nothing(path)
    return result


def _json_decoder(
    path: Path, info: ChannelScan, where: tuple[str, ...], time_source: str, errors: dict[str, InputError]
) -> Decoder:
    """Messages of one JSON channel -> (stamps (n,) [ns], vectors (n, 3)): a batch in bulk
    (pyarrow's JSON reader), or, where that does not read it exactly as json.loads, one
    json.loads each. The first bad message's InputError goes into ``errors[topic]`` (raised if
    the topic is used)."""
    topic, ros = info.topic, info.ros

    def decode(
        buf: NDArray[np.uint8],
        start: NDArray[np.int64],
        end: NDArray[np.int64],
        log_ns: NDArray[np.int64],
        first: int,
    ) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
        n = start.shape[0]
        stamps = log_ns.copy()
        if topic in errors:
            return stamps[:0], np.empty((0, 3))
        bulk = decode_json_batch(buf, start, end, where)
        if bulk is not None:
            bulk_head, vals = bulk
            return stamps_where_set(bulk_head, log_ns, time_source), vals
        values = np.empty((n, 3), dtype=np.float64)
        raw = buf.tobytes()
        for i, (s, e) in enumerate(zip(start.tolist(), end.tolist(), strict=True)):
            try:
                msg = json.loads(raw[s:e])
                values[i] = vector(msg, where)
            except (ValueError, KeyError, TypeError) as exc:
                errors[topic] = InputError(
                    f"{path}: topic {topic!r}, message {first + i + 1}: "
                    f"not a {ros} in JSON ({type(exc).__name__}: {exc})"
                )
                return stamps[:0], values[:0]
            if time_source == "header":
                head = stamp_ns(msg)
                if head is not None:
                    stamps[i] = head
        return stamps, values

    return decode


READER = McapJsonReader()
