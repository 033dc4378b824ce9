"""What a log holds (streams, types, counts, rates, time span) and the mapping analyze would use."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from impercept.errors import ImperceptError, InputError
from impercept.notes import WARNINGS_KEY, warnings_of
from impercept.read import read_log
from impercept.read.base import StreamInfo
from impercept.read.mcap_container import table_for
from impercept.read.registry import find_reader
from impercept.read.ros.config import TopicConfig
from impercept.read.ros.frames import frame_lines

__all__ = ["Inspection", "StreamInfo", "inspect_log"]


@dataclasses.dataclass(frozen=True)
class Inspection:
    path: Path
    reader: str
    streams: tuple[StreamInfo, ...]
    mapping: dict[str, Any] | None
    """What analyze would read (topics, columns, conventions, samples, period), or None ..."""
    problem: str | None
    """... and then why not."""
    frames: tuple[str, ...] = ()
    """ROS logs: each topic's frame_id, the tf edges, the streams analyze would choose and why."""

    def lines(self) -> list[str]:
        out = [f"{self.path} ({self.reader})"]
        width = max([len(s.name) for s in self.streams] + [6])
        for s in self.streams:
            span = "" if s.t_first_s is None else f"{s.t_first_s:.3f} .. {s.t_last_s:.3f} s"
            rate = "" if s.rate_hz is None else f"{s.rate_hz:,.1f} Hz"
            out.append(
                f"  {s.name:<{width}}  {s.type:<34} {s.encoding:<8} {s.count:>9} msgs  {rate:>12}  {span}"
            )
        out += list(self.frames)
        if self.mapping is not None:
            out.append("analyze would use:")
            out += [f"  {k}: {v}" for k, v in self.mapping.items()]
        else:
            out.append(f"analyze cannot use it: {self.problem}")
        return out


def inspect_log(path: Path, config: Mapping[str, Any] | None = None) -> Inspection:
    """Streams of ``path`` and what analyze would make of them."""
    reader = find_reader(path)
    try:
        streams = reader.streams(path)
    except Exception as exc:
        raise InputError(f"{path}: cannot list its streams: {exc}") from None
    frames: tuple[str, ...] = ()
    if reader.name in ("rosbag1", "rosbag2", "mcap-ros1", "mcap"):
        cfg = config or {}
        table = ("mcap", cfg.get("mcap")) if reader.name == "mcap" else table_for(path, cfg)
        try:
            frames = tuple(frame_lines(path, TopicConfig.from_table(*table)))
        except ImperceptError as exc:
            frames = (f"frames: cannot list them ({exc})",)
    try:
        rec = read_log(path, config)
    except ImperceptError as exc:
        return Inspection(path, reader.name, streams, None, str(exc), frames)
    mapping = {k: v for k, v in rec.details.items() if k not in ("reader", WARNINGS_KEY)}
    if warnings_of(rec.details):
        mapping["warnings"] = " | ".join(n.message for n in warnings_of(rec.details))
    mapping["samples"] = rec.n_samples
    mapping["period_s"] = rec.period_s
    mapping["time_span_s"] = f"{rec.time_s[0]:.6f} .. {rec.time_s[-1]:.6f}"
    return Inspection(path, reader.name, streams, mapping, None, frames)
