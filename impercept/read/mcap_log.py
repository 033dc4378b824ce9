"""MCAP files with JSON channels: geometry_msgs WrenchStamped (force) and PointStamped or
PoseStamped (tip position, base frame), found by their schema names.

Conventions, recorded in report.json:
- time: header.stamp where it is set, else the log time (``[mcap] time = "log"`` forces log time);
  times are seconds from the first sample, the origin is kept in ns for results.mcap.
- force: a WrenchStamped from a sensor is the force ON the sensor; impercept uses its opposite,
  the force applied by the tip (``[mcap] force_sign = 1`` if the file already stores that).
- two streams at different rates: the slower is interpolated linearly onto the faster's times.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from mcap.reader import make_reader
from mcap.records import Channel, Message, Schema
from mcap.stream_reader import StreamReader
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from impercept.errors import InputError
from impercept.read.align import streams_from_topics
from impercept.read.base import register_reader
from impercept.read.conventions import force_frame
from impercept.read.records import Streams
from impercept.read.ros_json import FORCE_TYPES, POSITION_TYPES, field_path, ros_type, stamp_ns, vector
from impercept.read.rosbag_log import RosbagReader, attr_path, message_stamp_ns

__all__ = ["McapReader"]

MAGIC = b"\x89MCAP0\r\n"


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
        topics, messages, warnings = _scan(path)
        force_topic = self._choose(path, topics, cfg.get("force_topic"), FORCE_TYPES, "force")
        pos_topic = self._choose(path, topics, cfg.get("position_topic"), POSITION_TYPES, "position")
        data: dict[str, tuple[list[int], list[tuple[float, float, float]]]] = {}
        for topic in (force_topic, pos_topic):
            stamps: list[int] = []
            values: list[tuple[float, float, float]] = []
            ros = topics[topic][0]
            path_in_msg = field_path(ros, cfg, "force" if topic == force_topic else "position")
            for log_ns, raw in messages.get(topic, []):
                try:
                    msg = json.loads(raw)
                    values.append(vector(msg, path_in_msg))
                except (ValueError, KeyError, TypeError) as exc:
                    raise InputError(
                        f"{path}: topic {topic!r}, message {len(values) + 1}: "
                        f"not a {ros} in JSON ({type(exc).__name__}: {exc})"
                    ) from None
                header = stamp_ns(msg) if time_source == "header" else None
                stamps.append(header if header is not None else log_ns)
            data[topic] = (stamps, values)
        streams = streams_from_topics(
            path,
            force_topic,
            data[force_topic],
            pos_topic,
            data[pos_topic],
            force_sign=force_sign,
            q_unit="",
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


def _scan(path: Path) -> tuple[dict[str, tuple[str, str]], dict[str, list[tuple[int, bytes]]], list[str]]:
    """Channels (topic -> (ROS type, encoding)), messages per topic (log time, data) and warnings.

    An intact file is read through its summary and index. Where the summary or the index is
    missing or damaged, the records are read in order up to the damage, with a warning saying
    where the data stop.
    """
    try:
        with path.open("rb") as fh:
            reader = make_reader(fh)
            summary = reader.get_summary()
            if summary is not None:
                topics = _topics(summary)
                messages: dict[str, list[tuple[int, bytes]]] = {}
                for _schema, channel, message in reader.iter_messages():
                    messages.setdefault(channel.topic, []).append((message.log_time, message.data))
                return topics, messages, []
    except OSError as exc:
        raise InputError(f"{path}: cannot read: {exc.strerror}") from None
    except Exception:
        pass
    return _scan_in_order(path)


def _scan_in_order(
    path: Path,
) -> tuple[dict[str, tuple[str, str]], dict[str, list[tuple[int, bytes]]], list[str]]:
    schemas: dict[int, str] = {}
    channels: dict[int, tuple[str, str, str]] = {}
    messages: dict[str, list[tuple[int, bytes]]] = {}
    warnings = []
    count = 0
    with path.open("rb") as fh:
        try:
            for rec in StreamReader(fh, skip_magic=False).records:
                if isinstance(rec, Schema):
                    schemas[rec.id] = rec.name
                elif isinstance(rec, Channel):
                    channels[rec.id] = (
                        rec.topic,
                        ros_type(schemas.get(rec.schema_id, "")),
                        rec.message_encoding,
                    )
                elif isinstance(rec, Message) and rec.channel_id in channels:
                    messages.setdefault(channels[rec.channel_id][0], []).append((rec.log_time, rec.data))
                    count += 1
        except Exception as exc:
            if count == 0:
                why = f"{type(exc).__name__}: {exc}" if str(exc) else type(exc).__name__
                raise InputError(
                    f"{path}: not a readable MCAP file: it breaks off before any message ({why})"
                ) from None
            warnings.append(
                f"{path}: the file is damaged at byte {fh.tell()} ({type(exc).__name__}) "
                f"after {count} messages"
            )
    topics = {topic: (ros, enc) for topic, ros, enc in channels.values()}
    return topics, messages, warnings


register_reader(McapReader())
