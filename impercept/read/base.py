"""The reader plug-in interface: a new log format is one new module that registers a reader."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any, Protocol

from impercept.errors import InputError
from impercept.read.records import Streams

__all__ = ["LogReader", "find_reader", "register_reader", "registered_readers"]


class LogReader(Protocol):
    """Reads one kind of log into Streams (base frame, SI units, ALGORITHM.md's force sign)."""

    name: str

    def can_read(self, path: Path) -> bool:
        """Whether ``path`` looks like this reader's format (by name or first bytes)."""
        ...

    def read(self, path: Path, config: Mapping[str, Any]) -> Streams:
        """The streams of the log; InputError naming file, column/topic and row on bad data."""
        ...


_READERS: list[LogReader] = []


def register_reader(reader: LogReader) -> LogReader:
    """Add a reader; the first registered that can read a path is used."""
    _READERS.append(reader)
    return reader


def registered_readers() -> tuple[LogReader, ...]:
    return tuple(_READERS)


def find_reader(path: Path) -> LogReader:
    """The reader for ``path``, or InputError listing what is understood."""
    if not path.exists():
        raise InputError(f"{path}: no such file or folder")
    for reader in _READERS:
        if reader.can_read(path):
            return reader
    names = ", ".join(r.name for r in _READERS)
    if path.is_dir():
        raise InputError(
            f"{path}: a folder without metadata.yaml; a ROS 2 bag folder has one (readers: {names}); "
            "to analyse every log in a folder, name the files"
        )
    raise InputError(f"{path}: not a log format impercept reads (readers: {names})")
