"""What a log holds (streams, types, counts, rates, time span) and the mapping analyze would use."""

from __future__ import annotations

import dataclasses
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from impercept.errors import ImperceptError, InputError
from impercept.read.base import find_reader
from impercept.read.mcap_scan import ChannelScan

__all__ = ["Inspection", "StreamInfo", "inspect_log"]


@dataclasses.dataclass(frozen=True)
class StreamInfo:
    """One stream (topic or CSV table) of a log."""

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


@dataclasses.dataclass(frozen=True)
class Inspection:
    path: Path
    reader: str
    streams: tuple[StreamInfo, ...]
    mapping: dict[str, Any] | None
    """What analyze would read (topics, columns, conventions, samples, period), or None ..."""
    problem: str | None
    """... and then why not."""

    def lines(self) -> list[str]:
        out = [f"{self.path} ({self.reader})"]
        width = max([len(s.name) for s in self.streams] + [6])
        for s in self.streams:
            span = "" if s.t_first_s is None else f"{s.t_first_s:.3f} .. {s.t_last_s:.3f} s"
            rate = "" if s.rate_hz is None else f"{s.rate_hz:,.1f} Hz"
            out.append(
                f"  {s.name:<{width}}  {s.type:<34} {s.encoding:<8} {s.count:>9} msgs  {rate:>12}  {span}"
            )
        if self.mapping is not None:
            out.append("analyze would use:")
            out += [f"  {k}: {v}" for k, v in self.mapping.items()]
        else:
            out.append(f"analyze cannot use it: {self.problem}")
        return out


def _streams(path: Path, reader: str) -> tuple[StreamInfo, ...]:
    if reader == "csv":
        lines = path.read_text(encoding="utf-8-sig", errors="replace").splitlines()
        return (StreamInfo("(table)", lines[0] if lines else "", "csv", max(0, len(lines) - 1), None, None),)
    if reader == "mcap":
        from impercept.read.mcap_scan import scan  # noqa: PLC0415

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
            for c in sorted(_last_per_topic(result.channels.values()), key=lambda c: c.topic)
        )
    from rosbags.highlevel import AnyReader  # noqa: PLC0415
    from rosbags.typesys import Stores, get_typestore  # noqa: PLC0415

    with AnyReader([path], default_typestore=get_typestore(Stores.ROS2_HUMBLE)) as r:
        stamps: dict[str, list[int]] = {c.topic: [] for c in r.connections}
        for con, ns, _raw in r.messages():
            stamps[con.topic].append(ns)
        enc = "ros1" if path.suffix == ".bag" else "cdr"
        return tuple(
            StreamInfo(
                c.topic,
                c.msgtype.replace("/msg/", "/"),
                enc,
                len(stamps[c.topic]),
                min(stamps[c.topic]) / 1e9 if stamps[c.topic] else None,
                max(stamps[c.topic]) / 1e9 if stamps[c.topic] else None,
            )
            for c in sorted(r.connections, key=lambda c: c.topic)
        )


def _last_per_topic(channels: Iterable[ChannelScan]) -> list[ChannelScan]:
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


def inspect_log(path: Path, config: Mapping[str, Any] | None = None) -> Inspection:
    """Streams of ``path`` and what analyze would make of them."""
    from impercept.read import read_log  # noqa: PLC0415 - read_log lives in the package root

    reader = find_reader(path)
    try:
        streams = _streams(path, reader.name)
    except Exception as exc:
        raise InputError(f"{path}: cannot list its streams: {exc}") from None
    try:
        rec = read_log(path, config)
    except ImperceptError as exc:
        return Inspection(path, reader.name, streams, None, str(exc))
    mapping = {k: v for k, v in rec.details.items() if k != "reader"}
    mapping["samples"] = rec.n_samples
    mapping["period_s"] = rec.period_s
    mapping["time_span_s"] = f"{rec.time_s[0]:.6f} .. {rec.time_s[-1]:.6f}"
    return Inspection(path, reader.name, streams, mapping, None)
