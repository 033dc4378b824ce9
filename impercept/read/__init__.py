"""Read: logs of any supported format -> uniform samples in the base frame (Recording)."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

from impercept.read import csv_log as _csv_log  # noqa: F401 - registers the reader
from impercept.read import mcap_log as _mcap_log  # noqa: F401 - registers the reader
from impercept.read.base import LogReader, find_reader, register_reader, registered_readers
from impercept.read.records import Recording, Streams
from impercept.read.resample import resample_uniform

__all__ = [
    "LogReader",
    "Recording",
    "Streams",
    "find_reader",
    "read_log",
    "register_reader",
    "registered_readers",
    "resample_uniform",
]


def read_log(path: Path | str, config: Mapping[str, Any] | None = None) -> Recording:
    """Read any supported log and bring it onto a uniform grid."""
    p = Path(path)
    streams = find_reader(p).read(p, config or {})
    return resample_uniform(streams)
