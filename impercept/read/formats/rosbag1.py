"""ROS 1 bags (.bag): topics, fields, times and conventions from the ``[ros]`` table as for ROS 2
bags.

Two paths, the same numbers bit for bit: the bulk one (bag1_scan: the chunks in file order, the
two chosen topics decoded by the compiled decoder, no Python object per message) where both are
of types it knows, at their usual fields, with the standard ROS 1 definitions (or ROS 2 types in
ROS 1 serialisation, as rosbags writes them); otherwise rosbags decodes every message. A bag cut
off or damaged is read up to the damage, with a warning.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from impercept.errors import InputError
from impercept.notes import add_warning
from impercept.read.base import StreamInfo
from impercept.read.ros.bag1_scan import Bag1Scan, Connection1, Decoder1, NotABagError, scan_bag1
from impercept.read.ros.cdr_fast import decode_messages, definition_matches, fast_kind
from impercept.read.ros.config import TopicConfig
from impercept.read.ros.fast import NeedsGenericError, full_type_name, parse_definition
from impercept.read.ros.frames import read_with_frames
from impercept.read.ros.generic import list_streams, read_generic
from impercept.read.ros.topics import POSITION_KINDS, choose_topic, ros_streams, stamps_where_set
from impercept.read.ros.types import FORCE_TYPES, field_path, ros1_typestore, ros_type, typestore
from impercept.records import Streams

__all__ = ["READER", "Rosbag1Reader", "read_bulk"]


class Rosbag1Reader:
    """ROS 1 bag files."""

    name = "rosbag1"

    def can_read(self, path: Path) -> bool:
        return path.is_file() and path.suffix.lower() == ".bag"

    def check_config(self, config: Mapping[str, Any]) -> None:
        TopicConfig.from_table("ros", config.get("ros"))

    def read(self, path: Path, config: Mapping[str, Any]) -> Streams:
        cfg = TopicConfig.from_table("ros", config.get("ros")).with_limits(config)
        framed = read_with_frames(path, cfg)  # tf, several candidates, frames that differ
        if framed is not None:
            return framed
        try:
            return read_bulk(path, cfg)
        except NeedsGenericError:
            return read_generic(path, cfg)

    def streams(self, path: Path) -> tuple[StreamInfo, ...]:
        return list_streams(path, "ros1")


_BUILTIN = ("builtin_interfaces/msg/Time", "builtin_interfaces/msg/Duration")


def _layout(conn: Connection1, role: str, cfg: TopicConfig) -> tuple[int, bool] | None:
    """(cdr_fast layout, header has seq) of a connection, or None where the bulk decoder does
    not apply (another type or field, a definition neither ROS 1's nor ROS 2's)."""
    ros = ros_type(conn.type)
    kind = fast_kind(ros, field_path(ros, cfg.field(role)), cfg.joints)
    if kind is None:
        return None
    full = full_type_name(conn.type)
    try:
        defs = parse_definition("ros1msg", conn.msgdef, full)
    except NeedsGenericError:
        return None
    if defs is None:
        return None
    for store, seq in ((ros1_typestore(), True), (typestore(), False)):
        ref = store.fielddefs
        builtin = {k: ref[k] for k in _BUILTIN if k in ref}  # ROS 1's time and duration primitives
        if definition_matches(full, {**builtin, **defs}, ref):
            return kind, seq
    return None


class _Bulk:
    """The decoders of one pass: every connection of a force or position type the compiled
    decoder knows; a connection with a message it cannot decode is ``declined``."""

    def __init__(self, cfg: TopicConfig) -> None:
        self.cfg = cfg
        self.declined: set[int] = set()

    def decoder_for(self, conn: Connection1) -> Decoder1 | None:
        ros = ros_type(conn.type)
        role = "force" if ros in FORCE_TYPES else "position" if ros in POSITION_KINDS else None
        layout = _layout(conn, role, self.cfg) if role else None
        if layout is None:
            return None
        (kind, seq), key, time_source = layout, id(conn), self.cfg.time

        def decode(
            buf: NDArray[np.uint8],
            start: NDArray[np.int64],
            end: NDArray[np.int64],
            log_ns: NDArray[np.int64],
        ) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
            if key in self.declined:
                return log_ns[:0], np.empty((0, 3))
            head, values, ok = decode_messages(buf, start, end, kind, ros1=True, ros1_seq=seq)
            if not ok.all():
                self.declined.add(key)
                return log_ns[:0], values[:0]
            return stamps_where_set(head, log_ns, time_source), values

        return decode

    def complete(self, conn: Connection1) -> bool:
        return conn.decoded is not None and id(conn) not in self.declined and conn.decoded.n == conn.count


def read_bulk(path: Path, cfg: TopicConfig) -> Streams:
    """The streams through the bulk decoder; NeedsGenericError where rosbags must decode (or say
    what is wrong with the file) instead."""
    bulk = _Bulk(cfg)
    try:
        result: Bag1Scan = scan_bag1(path, bulk.decoder_for)
    except NotABagError:
        raise NeedsGenericError from None
    except OSError as exc:
        raise InputError(f"{path}: cannot read: {exc.strerror}") from None
    d = result.damage
    if d is not None and result.messages == 0 and not d.complete:
        raise InputError(
            f"{path}: not a readable ROS 1 bag: damaged at byte {d.offset}, before any message ({d.why})"
        )
    by_topic = {c.topic: c for c in result.connections.values()}
    types = {t: ros_type(c.type) for t, c in by_topic.items()}
    force = choose_topic(path, types, cfg, "force")
    pos = choose_topic(path, types, cfg, "position")
    data = {}
    for topic in (force, pos):
        same = [c for c in result.connections.values() if c.topic == topic]
        if not all(bulk.complete(c) for c in same):
            if d is not None:
                raise InputError(
                    f"{path}: topic {topic!r} needs rosbags' decoder, which does not read a damaged bag: "
                    f"the bag is damaged at byte {d.offset} ({d.why})"
                )
            raise NeedsGenericError
        parts = [c.arrays() for c in same]
        data[topic] = (
            (np.concatenate([p[0] for p in parts]), np.concatenate([p[1] for p in parts]))
            if len(parts) > 1
            else parts[0]
        )
    streams = ros_streams(path, cfg, force, data[force], pos, data[pos], types[pos])
    warning = result.warning(path, float(streams.time_s[-1]))
    if warning:
        add_warning(streams.details, "container-damaged", warning)
    return streams


READER = Rosbag1Reader()
