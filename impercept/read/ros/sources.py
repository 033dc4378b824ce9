"""The messages of a ROS recording, whatever holds them: a ROS 1 bag, a ROS 2 bag or a CDR MCAP
(rosbags' AnyReader), an MCAP file with ROS 1 channels (types from the file's ros1msg
definitions, decoded by rosbags) or with JSON channels (json.loads, fields as attributes). The
frames path (scene.py, frames.py) reads every format through this one interface: its topics and
types, its messages in log-time order as raw bytes, and each message decoded on demand.
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
from collections.abc import Iterable, Iterator
from pathlib import Path
from types import SimpleNamespace
from typing import Any

from mcap.reader import make_reader
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from impercept.errors import InputError
from impercept.read.mcap_container import channel_encodings, is_mcap
from impercept.read.ros.fast import full_type_name
from impercept.read.ros.sqlite_blocks import Block, sqlite_files, topic_blocks
from impercept.read.ros.types import typestore

__all__ = ["Connection", "Source", "open_source"]


@dataclasses.dataclass(frozen=True)
class Connection:
    """One connection (ROS 1 bag) or channel (MCAP) of a topic."""

    topic: str
    msgtype: str
    """The full type name, 'geometry_msgs/msg/WrenchStamped'."""
    encoding: str
    """How its messages are serialised: "cdr", "ros1" or "json"."""
    key: int


class Source:
    """A recording's connections, their messages (log-time order) and a decoder."""

    def __init__(self, connections: list[Connection]) -> None:
        self.connections = connections

    def messages(self, connections: Iterable[Connection]) -> Iterator[tuple[Connection, int, bytes]]:
        raise NotImplementedError

    def deserialize(self, raw: bytes, con: Connection) -> Any:
        raise NotImplementedError

    def blocks(self, con: Connection, *, log_times: bool = True) -> Iterator[Block] | None:
        """The connection's messages as byte blocks (sqlite_blocks.topic_blocks), None where
        only ``messages`` gives them."""
        del con, log_times
        return None


class _Rosbags(Source):
    def __init__(self, reader: AnyReader, path: Path) -> None:
        self.reader = reader
        self.files = sqlite_files(path)
        enc = "cdr" if reader.is2 else "ros1"
        self.native = {i: c for i, c in enumerate(reader.connections)}
        super().__init__([Connection(c.topic, c.msgtype, enc, i) for i, c in self.native.items()])
        self.ours = {id(c): ours for c, ours in zip(reader.connections, self.connections, strict=True)}

    def messages(self, connections: Iterable[Connection]) -> Iterator[tuple[Connection, int, bytes]]:
        native = [self.native[c.key] for c in connections]
        if not native:  # rosbags reads every connection for an empty list
            return
        for con, log_ns, raw in self.reader.messages(connections=native):
            yield self.ours[id(con)], log_ns, raw

    def deserialize(self, raw: bytes, con: Connection) -> Any:
        return self.reader.deserialize(raw, con.msgtype)

    def blocks(self, con: Connection, *, log_times: bool = True) -> Iterator[Block] | None:
        if (
            self.files is None
            or con.encoding != "cdr"
            or sum(c.topic == con.topic for c in self.connections) > 1
        ):
            return None
        return topic_blocks(self.files, con.topic, log_times=log_times)


def _attrs(value: Any) -> Any:
    """A JSON message with its objects as attributes (msg.header.stamp.sec), as rosbags gives them."""
    if isinstance(value, dict):
        return SimpleNamespace(**{str(k): _attrs(v) for k, v in value.items()})
    if isinstance(value, list):
        return [_attrs(v) for v in value]
    return value


class _Mcap(Source):
    """An MCAP file's ROS 1 and JSON channels (CDR ones are rosbags')."""

    def __init__(self, path: Path, fh: Any) -> None:
        self.reader = make_reader(fh)
        summary = self.reader.get_summary()
        if summary is None:
            raise InputError(f"{path}: an MCAP file without a summary")
        self.store = get_typestore(Stores.EMPTY)
        conns = []
        for ch in summary.channels.values():
            schema = summary.schemas.get(ch.schema_id)
            if schema is None or ch.message_encoding not in ("ros1", "json"):
                continue
            full = full_type_name(schema.name)
            if ch.message_encoding == "ros1":
                try:
                    self.store.register(get_types_from_msg(schema.data.decode(), full))
                except Exception as exc:  # a definition rosbags cannot parse: that channel is unusable
                    raise InputError(
                        f"{path}: topic {ch.topic!r}: cannot parse its {schema.name} definition ({exc})"
                    ) from None
            conns.append(Connection(ch.topic, full, ch.message_encoding, ch.id))
        super().__init__(conns)
        self.by_id = {c.key: c for c in conns}

    def messages(self, connections: Iterable[Connection]) -> Iterator[tuple[Connection, int, bytes]]:
        wanted = {c.key for c in connections}
        if not wanted:
            return
        topics = sorted({self.by_id[k].topic for k in wanted})
        for _schema, channel, message in self.reader.iter_messages(topics=topics, log_time_order=True):
            if channel.id in wanted:
                yield self.by_id[channel.id], int(message.log_time), bytes(message.data)

    def deserialize(self, raw: bytes, con: Connection) -> Any:
        if con.encoding == "json":
            return _attrs(json.loads(raw))
        return self.store.deserialize_ros1(raw, con.msgtype)


@contextlib.contextmanager
def open_source(path: Path) -> Iterator[Source]:
    """The recording at ``path``: an MCAP file with ROS 1 or JSON channels through the mcap
    reader, anything else through rosbags (which raises what it cannot read)."""
    if is_mcap(path) and channel_encodings(path) & {"ros1", "json"}:
        with path.open("rb") as fh:
            yield _Mcap(path, fh)
        return
    with AnyReader([path], default_typestore=typestore()) as reader:
        yield _Rosbags(reader, path)
