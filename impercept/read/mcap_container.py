"""What an MCAP file is, before a reader takes it: the magic, the message encodings of its
channels (which decide the reader: JSON, ROS 1 or ROS 2 CDR), its topics for ``impercept
inspect``, and which config table its reader uses."""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from mcap.reader import make_reader

from impercept.errors import InputError
from impercept.read.base import StreamInfo
from impercept.read.mcap_scan import MAGIC, ChannelScan, scan

__all__ = ["channel_encodings", "is_mcap", "list_mcap_streams", "table_for"]


def is_mcap(path: Path) -> bool:
    """A file named .mcap or starting with the MCAP magic."""
    if not path.is_file():
        return False
    if path.suffix.lower() == ".mcap":
        return True
    try:
        with path.open("rb") as fh:
            return fh.read(len(MAGIC)) == MAGIC
    except OSError:
        return False


def channel_encodings(path: Path) -> frozenset[str]:
    """The message encodings of the file's channels ("json", "cdr", "ros1", ...): from the
    summary, or, where it is missing or damaged, from the channels before the damage (empty
    where the file cannot be read at all)."""
    try:
        st = path.stat()
    except OSError:
        return frozenset()
    return _encodings(path, st.st_size, st.st_mtime_ns)


@functools.lru_cache(maxsize=64)
def _encodings(path: Path, _size: int, _mtime_ns: int) -> frozenset[str]:
    try:
        with path.open("rb") as fh:
            summary = make_reader(fh).get_summary()
        if summary is not None:
            return frozenset(ch.message_encoding for ch in summary.channels.values())
    except OSError:
        return frozenset()
    except Exception:
        pass
    try:
        return frozenset(c.encoding for c in scan(path, lambda _channel: None).channels.values())
    except OSError:
        return frozenset()


def table_for(path: Path, config: Mapping[str, Any]) -> tuple[str, Any]:
    """(table name, table) a ROS reader reads ``path`` with: [ros], or for an MCAP file without
    a [ros] table, its [mcap] table."""
    if "ros" not in config and is_mcap(path) and "mcap" in config:
        return "mcap", config["mcap"]
    return "ros", config.get("ros")


def list_mcap_streams(path: Path) -> tuple[StreamInfo, ...]:
    """Every topic of an MCAP file, read in order (up to any damage)."""
    result = scan(path, lambda _channel: None)
    if result.damage is not None and result.messages == 0:
        raise InputError(f"{path}: {result.damage.why}")
    return tuple(
        StreamInfo(
            c.topic,
            c.ros or "(no schema)",
            c.encoding,
            c.count,
            c.first_ns / 1e9 if c.first_ns is not None else None,
            c.last_ns / 1e9 if c.last_ns is not None else None,
        )
        for c in sorted(_per_topic(result.channels.values()), key=lambda c: c.topic)
    )


def _per_topic(channels: Iterable[ChannelScan]) -> list[ChannelScan]:
    """One entry per topic (several channels on one topic: their counts and spans together)."""
    out: dict[str, ChannelScan] = {}
    for c in channels:
        seen = out.get(c.topic)
        if seen is None:
            out[c.topic] = dataclasses.replace(c)
            continue
        seen.ros, seen.encoding, seen.count = c.ros, c.encoding, seen.count + c.count
        spans = [x for x in (seen.first_ns, c.first_ns) if x is not None]
        seen.first_ns = min(spans) if spans else None
        ends = [x for x in (seen.last_ns, c.last_ns) if x is not None]
        seen.last_ns = max(ends) if ends else None
    return list(out.values())
