"""MCAP files whose channels are ROS 1 (ros1msg schemas, ``ros1`` message encoding): types from
the definitions in the file, decoded with rosbags; topics, fields, times and conventions from
the ``[ros]`` table (or, without one, the ``[mcap]`` table)."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

from mcap.reader import make_reader
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from impercept.errors import InputError
from impercept.read.base import StreamInfo
from impercept.read.mcap_container import channel_encodings, is_mcap, list_mcap_streams, table_for
from impercept.read.ros.config import TopicConfig
from impercept.read.ros.fast import full_type_name
from impercept.read.ros.frames import read_with_frames
from impercept.read.ros.topics import choose_topic, collect_topics, ros_streams
from impercept.read.ros.types import ros_type
from impercept.records import Streams

__all__ = ["READER", "McapRos1Reader"]


class McapRos1Reader:
    """MCAP files with ROS 1 channels (and no JSON ones)."""

    name = "mcap-ros1"

    def can_read(self, path: Path) -> bool:
        if not is_mcap(path):
            return False
        enc = channel_encodings(path)
        return "json" not in enc and "ros1" in enc

    def check_config(self, config: Mapping[str, Any]) -> None:
        TopicConfig.from_table("mcap", config.get("mcap"))
        TopicConfig.from_table("ros", config.get("ros"))

    def streams(self, path: Path) -> tuple[StreamInfo, ...]:
        return list_mcap_streams(path)

    def read(self, path: Path, config: Mapping[str, Any]) -> Streams:
        cfg = TopicConfig.from_table(*table_for(path, config)).with_limits(config)
        framed = read_with_frames(path, cfg)  # tf, several candidates, frames that differ
        if framed is not None:
            return framed
        store = get_typestore(Stores.EMPTY)
        try:
            fh = path.open("rb")
        except OSError as exc:
            raise InputError(f"{path}: cannot read: {exc.strerror}") from None
        with fh:
            reader = make_reader(fh)
            summary = reader.get_summary()
            if summary is None:
                raise InputError(f"{path}: an MCAP file with ROS 1 channels but no summary")
            types: dict[str, str] = {}
            names: dict[str, str] = {}
            for ch in summary.channels.values():
                schema = summary.schemas.get(ch.schema_id)
                if schema is None or ch.message_encoding != "ros1":
                    continue
                full = full_type_name(schema.name)
                try:
                    store.register(get_types_from_msg(schema.data.decode(), full))
                except Exception as exc:  # a definition rosbags cannot parse: that channel is unusable
                    raise InputError(
                        f"{path}: topic {ch.topic!r}: cannot parse its {schema.name} definition ({exc})"
                    ) from None
                types[ch.topic] = ros_type(full)
                names[ch.topic] = full
            force = choose_topic(path, types, cfg, "force")
            pos = choose_topic(path, types, cfg, "position")
            decoded = (
                (channel.topic, message.log_time, store.deserialize_ros1(message.data, names[channel.topic]))
                for _schema, channel, message in reader.iter_messages(topics=[force, pos])
            )
            data = collect_topics(path, cfg, types, force, pos, decoded)
        return ros_streams(
            path, cfg, force, data[force], pos, data[pos], types[pos], reader="mcap (ROS 1 channels)"
        )


READER = McapRos1Reader()
