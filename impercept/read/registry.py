"""The readers: every module of impercept.read.formats (its ``READER``), then any installed
plug-in's (entry point group ``impercept.readers``), then those added with register_reader."""

from __future__ import annotations

import importlib
import pkgutil
from collections.abc import Mapping
from importlib.metadata import entry_points
from pathlib import Path
from typing import Any

from impercept.errors import InputError
from impercept.read import formats
from impercept.read.base import LogReader
from impercept.read.entry import check_entry

__all__ = ["check_config", "find_reader", "register_reader", "registered_readers"]

ENTRY_POINTS = "impercept.readers"

_READERS: list[LogReader] = []
_FOUND = False


def _discover() -> None:
    global _FOUND  # noqa: PLW0603 - the registry is filled once, on first use
    if _FOUND:
        return
    _FOUND = True
    found: list[LogReader] = []
    for info in sorted(pkgutil.iter_modules(formats.__path__), key=lambda m: m.name):
        module = importlib.import_module(f"{formats.__name__}.{info.name}")
        found.append(module.READER)
    found += [ep.load() for ep in sorted(entry_points(group=ENTRY_POINTS), key=lambda e: e.name)]
    _READERS[:0] = found


def register_reader(reader: LogReader) -> LogReader:
    """Add a reader after the discovered ones (the first that can read a path is used)."""
    _discover()
    _READERS.append(reader)
    return reader


def registered_readers() -> tuple[LogReader, ...]:
    _discover()
    return tuple(_READERS)


def check_config(config: Mapping[str, Any]) -> None:
    """Every reader's config tables validated (ParameterError on the first bad key or value)."""
    for reader in registered_readers():
        reader.check_config(config)


def find_reader(path: Path) -> LogReader:
    """The reader for ``path``, or InputError listing what is understood (or saying why the
    path cannot be a log: read.entry)."""
    check_entry(path)
    readers = registered_readers()
    for reader in readers:
        if reader.can_read(path):
            return reader
    names = ", ".join(r.name for r in readers)
    if path.is_dir():
        raise InputError(
            f"{path}: a folder without metadata.yaml; a ROS 2 bag folder has one (readers: {names}); "
            "to analyse every log in a folder, name the files"
        )
    raise InputError(f"{path}: not a log format impercept reads (readers: {names})")
