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
damaged or cut off is read up to the damage, with a warning. ROS 2 (CDR) channels go to the ROS
bag reader's bulk decoder, ROS 1 channels through rosbags.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from mcap.reader import make_reader
from numpy.typing import NDArray
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from impercept.errors import InputError
from impercept.read.align import streams_from_topics
from impercept.read.base import register_reader
from impercept.read.conventions import force_frame
from impercept.read.mcap_scan import MAGIC, ChannelScan, Decoder, McapScan, scan
from impercept.read.records import Streams
from impercept.read.ros_json import FORCE_TYPES, POSITION_TYPES, field_path, ros_type, stamp_ns, vector
from impercept.read.rosbag_log import RosbagReader, attr_path, message_stamp_ns

__all__ = ["McapReader"]


class McapReader:
    """MCAP logs with JSON-encoded geometry_msgs channels."""

    name = "mcap"

    def can_read(self, path: Path) -> bool:
        if not path.is_file():
            return False
        if path.suffix.lower() == ".mcap":
            return True
        with path.open("rb") as fh:
            return fh.read(len(MAGIC)) == MAGIC

    def read(self, path: Path, config: Mapping[str, Any]) -> Streams:
        cfg = dict(config.get("mcap", {}))
        time_source = str(cfg.get("time", "header"))
        if time_source not in {"header", "log"}:
            raise InputError(f'config [mcap] time = {time_source!r}: use "header" or "log"')
        force_sign = float(cfg.get("force_sign", -1.0))
        force_frame(cfg, joints=False, path=path)  # tip positions: the force must be in the base frame
        indexed = _channels(path)
        if indexed is not None:
            encodings = {enc for _ty, enc in indexed.values()}
            if "json" not in encodings and "ros1" in encodings:
                return _read_ros1(path, cfg, time_source, force_sign)
            if "json" not in encodings and "cdr" in encodings:
                return RosbagReader().read(path, {"ros": cfg, **config})  # ROS 2, through rosbags
        errors: dict[str, InputError] = {}
        result, warnings = _scan_json(path, cfg, time_source, errors)
        topics = result.topics()  # all of them: a summary may lack some
        force_topic = self._choose(path, topics, cfg.get("force_topic"), FORCE_TYPES, "force")
        pos_topic = self._choose(path, topics, cfg.get("position_topic"), POSITION_TYPES, "position")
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
            force_sign=force_sign,
            q_unit="",
            in_place=True,  # the scan's own arrays
            details={
                "reader": self.name,
                "force_topic": force_topic,
                "position_topic": pos_topic,
                "time": "header.stamp (log time where unset)" if time_source == "header" else "log time",
            },
        )
        if warnings:
            t_end = float(streams.time_s[-1])
            streams.details["warnings"] = [f"{w}; analysed up to t = {t_end:.6f} s" for w in warnings]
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


def _read_ros1(path: Path, cfg: Mapping[str, Any], time_source: str, force_sign: float) -> Streams:
    """ROS 1 channels (ros1msg schemas): types from the definitions in the file, decoded with rosbags."""
    store = get_typestore(Stores.EMPTY)
    with path.open("rb") as fh:
        reader = make_reader(fh)
        summary = reader.get_summary()
        assert summary is not None
        topics: dict[str, tuple[str, str]] = {}
        names: dict[str, str] = {}
        for ch in summary.channels.values():
            schema = summary.schemas.get(ch.schema_id)
            if schema is None or ch.message_encoding != "ros1":
                topics[ch.topic] = ("", ch.message_encoding)
                continue
            pkg, _, typ = schema.name.replace("/msg/", "/").partition("/")
            full = f"{pkg}/msg/{typ}"
            try:
                store.register(get_types_from_msg(schema.data.decode(), full))
            except Exception as exc:  # a definition rosbags cannot parse: that channel is unusable
                raise InputError(
                    f"{path}: topic {ch.topic!r}: cannot parse its {schema.name} definition ({exc})"
                ) from None
            topics[ch.topic] = (ros_type(full), "json")  # decodable: treated like JSON channels below
            names[ch.topic] = full
        force_topic = McapReader._choose(path, topics, cfg.get("force_topic"), FORCE_TYPES, "force")
        pos_topic = McapReader._choose(path, topics, cfg.get("position_topic"), POSITION_TYPES, "position")
        data: dict[str, tuple[list[int], list[Sequence[float]]]] = {
            force_topic: ([], []),
            pos_topic: ([], []),
        }
        for _schema, channel, message in reader.iter_messages(topics=[force_topic, pos_topic]):
            stamps, values = data[channel.topic]
            msg = store.deserialize_ros1(message.data, names[channel.topic])
            role = "force" if channel.topic == force_topic else "position"
            vec = attr_path(msg, field_path(topics[channel.topic][0], cfg, role))
            values.append((float(vec.x), float(vec.y), float(vec.z)))
            head = message_stamp_ns(msg) if time_source == "header" else None
            stamps.append(head if head is not None else message.log_time)
    return streams_from_topics(
        path,
        force_topic,
        data[force_topic],
        pos_topic,
        data[pos_topic],
        force_sign=force_sign,
        q_unit="",
        details={
            "reader": "mcap (ROS 1 channels)",
            "force_topic": force_topic,
            "position_topic": pos_topic,
            "time": "header.stamp (log time where unset)" if time_source == "header" else "log time",
        },
    )


def _channels(path: Path) -> dict[str, tuple[str, str]] | None:
    """topic -> (ROS type, encoding) from the summary; None where it is missing or damaged."""
    try:
        with path.open("rb") as fh:
            summary = make_reader(fh).get_summary()
    except OSError as exc:
        raise InputError(f"{path}: cannot read: {exc.strerror}") from None
    except Exception:  # damaged: the caller reads in order
        return None
    if summary is None:
        return None
    return _topics(summary)


def _topics(summary: Any) -> dict[str, tuple[str, str]]:
    """topic -> (ROS type, encoding) of every channel in an MCAP summary."""
    return {
        ch.topic: (
            ros_type(summary.schemas[ch.schema_id].name) if ch.schema_id in summary.schemas else "",
            ch.message_encoding,
        )
        for ch in summary.channels.values()
    }


def _scan_json(
    path: Path, cfg: Mapping[str, Any], time_source: str, errors: dict[str, InputError]
) -> tuple[McapScan, list[str]]:
    """One pass, decoding every JSON channel of a force or position type; and the warning where
    the file breaks off after some messages (InputError where it does before any)."""

    def decoder_for(info: ChannelScan) -> Decoder | None:
        if info.encoding != "json":
            return None
        if info.ros in FORCE_TYPES:
            role = "force"
        elif info.ros in POSITION_TYPES:
            role = "position"
        else:
            return None  # _choose refuses it, whatever the config says
        return _json_decoder(path, info, field_path(info.ros, cfg, role), time_source, errors)

    try:
        result = scan(path, decoder_for)
    except OSError as exc:
        raise InputError(f"{path}: cannot read: {exc.strerror}") from None
    damage = result.damage
    if damage is None:
        return result, []
    if result.messages == 0:
        raise InputError(f"{path}: not a readable MCAP file: it breaks off before any message ({damage.why})")
    return result, [
        f"{path}: the file is damaged at byte {damage.offset} ({damage.why}) after {result.messages} messages"
    ]


def _json_decoder(
    path: Path, info: ChannelScan, where: tuple[str, ...], time_source: str, errors: dict[str, InputError]
) -> Decoder:
    """Messages of one JSON channel -> (stamps (n,) [ns], vectors (n, 3)), one json.loads each.
    The first bad message's InputError goes into ``errors[topic]`` (raised if the topic is used)."""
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
        values = np.empty((n, 3), dtype=np.float64)
        if topic in errors:
            return stamps[:0], values[:0]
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


register_reader(McapReader())
