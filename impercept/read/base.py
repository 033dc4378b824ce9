"""The reader plug-in interface: a new log format is one new module in impercept/read/formats/
(see its __init__), found there by the registry."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from pathlib import Path
from typing import Any, Protocol

from impercept.records import Streams

__all__ = ["LogReader", "StreamInfo"]


@dataclasses.dataclass(frozen=True)
class StreamInfo:
    """One stream (topic or CSV table) of a log, as ``impercept inspect`` lists it."""

    name: str
    type: str
    encoding: str
    count: int
    t_first_s: float | None
    t_last_s: float | None

    @property
    def rate_hz(self) -> float | None:
        if (
            self.count < 2
            or self.t_first_s is None
            or self.t_last_s is None
            or self.t_last_s <= self.t_first_s
        ):
            return None
        return (self.count - 1) / (self.t_last_s - self.t_first_s)


class LogReader(Protocol):
    """Reads one kind of log into Streams (base frame, SI units, ALGORITHM.md's force sign)."""

    name: str
    """Short name, shown by ``impercept inspect`` and in messages listing the readers."""

    def can_read(self, path: Path) -> bool:
        """Whether ``path`` is this reader's format (by name, first bytes or channel encodings);
        the readers' answers never overlap."""
        ...

    def check_config(self, config: Mapping[str, Any]) -> None:
        """Validate the config tables this reader uses (ParameterError: one line, the bad key or
        value and what is accepted), whatever log is read."""
        ...

    def read(self, path: Path, config: Mapping[str, Any]) -> Streams:
        """The streams of the log; InputError naming file, column/topic and row on bad data."""
        ...

    def streams(self, path: Path) -> tuple[StreamInfo, ...]:
        """What the log holds, stream by stream (for ``impercept inspect``)."""
        ...
