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
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from mcap.exceptions import McapError
from mcap.reader import make_reader

from impercept.errors import InputError
from impercept.read.align import streams_from_topics
from impercept.read.base import register_reader
from impercept.read.records import Streams
from impercept.read.ros_json import FORCE_TYPES, POSITION_TYPES, VALUE_PATHS, ros_type, stamp_ns, vector
from impercept.read.rosbag_log import RosbagReader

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
        try:
            with path.open("rb") as fh:
                reader = make_reader(fh)
                summary = reader.get_summary()
                if summary is None:
                    raise InputError(
                        f"{path}: MCAP file without a summary section; re-write it with a summary"
                    )
                topics = {
                    ch.topic: (
                        ros_type(summary.schemas[ch.schema_id].name)
                        if ch.schema_id in summary.schemas
                        else "",
                        ch.message_encoding,
                    )
                    for ch in summary.channels.values()
                }
                encodings = {enc for _ty, enc in topics.values()}
                if "json" not in encodings and encodings & {"cdr", "ros1"}:
                    return RosbagReader().read(path, {"ros": cfg, **config})  # ROS 1 / ROS 2 encoded
                force_topic = self._choose(path, topics, cfg.get("force_topic"), FORCE_TYPES, "force")
                pos_topic = self._choose(path, topics, cfg.get("position_topic"), POSITION_TYPES, "position")
                data: dict[str, tuple[list[int], list[tuple[float, float, float]]]] = {
                    force_topic: ([], []),
                    pos_topic: ([], []),
                }
                for _schema, channel, message in reader.iter_messages(topics=[force_topic, pos_topic]):
                    stamps, values = data[channel.topic]
                    ros, _enc = topics[channel.topic]
                    try:
                        msg = json.loads(message.data)
                        values.append(vector(msg, VALUE_PATHS[ros]))
                    except (ValueError, KeyError, TypeError) as exc:
                        raise InputError(
                            f"{path}: topic {channel.topic!r}, message {len(values) + 1}: "
                            f"not a {ros} in JSON ({type(exc).__name__}: {exc})"
                        ) from None
                    header = stamp_ns(msg) if time_source == "header" else None
                    stamps.append(header if header is not None else message.log_time)
        except McapError as exc:
            raise InputError(f"{path}: not a readable MCAP file ({exc})") from None
        except OSError as exc:
            raise InputError(f"{path}: cannot read: {exc.strerror}") from None
        return streams_from_topics(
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


register_reader(McapReader())
