"""ROS 1 bags (.bag), through rosbags: message definitions from the bag, topics, fields, times
and conventions from the ``[ros]`` table as for ROS 2 bags."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

from impercept.read.base import StreamInfo
from impercept.read.ros.config import TopicConfig
from impercept.read.ros.generic import list_streams, read_generic
from impercept.records import Streams

__all__ = ["READER", "Rosbag1Reader"]


class Rosbag1Reader:
    """ROS 1 bag files."""

    name = "rosbag1"

    def can_read(self, path: Path) -> bool:
        return path.is_file() and path.suffix.lower() == ".bag"

    def check_config(self, config: Mapping[str, Any]) -> None:
        TopicConfig.from_table("ros", config.get("ros"))

    def read(self, path: Path, config: Mapping[str, Any]) -> Streams:
        return read_generic(path, TopicConfig.from_table("ros", config.get("ros")))

    def streams(self, path: Path) -> tuple[StreamInfo, ...]:
        return list_streams(path, "ros1")


READER = Rosbag1Reader()
