"""MCAP files with ROS channels (ROS 2 CDR or ROS 1), decoded in bulk: one pass in file order
(mcap_scan, CRCs checked), every channel of a force or position type the compiled decoder knows
decoded chunk by chunk into arrays; the chosen topics then become Streams. A file damaged or cut
off is read up to the damage, with a warning, as a JSON MCAP is."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from mcap.reader import make_reader
from numpy.typing import NDArray
from rosbags.typesys.store import Typestore

from impercept.errors import InputError
from impercept.notes import add_warning
from impercept.read.mcap_scan import ChannelScan, Decoder, scan
from impercept.read.ros.cdr_fast import decode_messages
from impercept.read.ros.config import TopicConfig
from impercept.read.ros.fast import NeedsGenericError, full_type_name, layout_for, parse_definition
from impercept.read.ros.topics import POSITION_KINDS, choose_topic, ros_streams, stamps_where_set
from impercept.read.ros.types import FORCE_TYPES
from impercept.records import Streams

__all__ = ["read_mcap_bulk"]


def _expected_counts(path: Path) -> dict[int, int]:
    """Channel id -> message count from the summary, to size the arrays (a hint only)."""
    try:
        with path.open("rb") as fh:
            summary = make_reader(fh).get_summary()
    except Exception:
        return {}
    if summary is None or summary.statistics is None:
        return {}
    return dict(summary.statistics.channel_message_counts)


class _Bulk:
    """The decoders of one pass: every channel of ``encoding`` of a force or position type whose
    definition matches ``reference``'s, decoded by the compiled kernel; a channel with a message
    the kernel cannot decode is ``declined`` (decoding it stops there)."""

    def __init__(self, cfg: TopicConfig, encoding: str, reference: Typestore) -> None:
        self.cfg, self.encoding, self.reference = cfg, encoding, reference
        self.declined: set[int] = set()

    def decoder_for(self, info: ChannelScan) -> Decoder | None:
        if info.encoding != self.encoding or info.schema is None:
            return None
        role = "force" if info.ros in FORCE_TYPES else "position" if info.ros in POSITION_KINDS else None
        if role is None:
            return None
        full = full_type_name(info.schema.name)
        try:
            defs = parse_definition(info.schema.encoding, info.schema.data.decode(errors="replace"), full)
            kind = layout_for(info.ros, role, self.cfg, defs, full, reference=self.reference)
        except NeedsGenericError:
            return None
        key, ros1, time_source = id(info), self.encoding == "ros1", self.cfg.time

        def decode(
            buf: NDArray[np.uint8],
            start: NDArray[np.int64],
            end: NDArray[np.int64],
            log_ns: NDArray[np.int64],
            _first: int,
        ) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
            if key in self.declined:
                return log_ns[:0], np.empty((0, 3))
            head, values, ok = decode_messages(buf, start, end, kind, ros1=ros1)
            if not ok.all():
                self.declined.add(key)  # rosbags decodes it, or says what is wrong with the message
                return log_ns[:0], values[:0]
            return stamps_where_set(head, log_ns, time_source), values

        return decode

    def complete(self, info: ChannelScan) -> bool:
        """Every message of the channel was decoded."""
        return info.decoded is not None and id(info) not in self.declined and info.decoded.n == info.count


def read_mcap_bulk(
    file: Path,
    cfg: TopicConfig,
    *,
    encoding: str,
    reference: Typestore,
    reader: str,
    source: Path | None = None,
) -> Streams:
    """The streams of an MCAP file whose channels are ``encoding`` ("cdr" or "ros1"), the file's
    definitions checked against ``reference``'s; NeedsGenericError where a chosen topic is not
    one the compiled decoder takes (another type or field, another definition, a message it
    cannot decode) and the file is intact, for rosbags' deserialiser. ``source``: the log as the
    user named it (a bag folder holding ``file``), for messages and the Streams."""
    path = source or file
    bulk = _Bulk(cfg, encoding, reference)
    try:
        result = scan(file, bulk.decoder_for, _expected_counts(file))
    except OSError as exc:
        raise InputError(f"{path}: cannot read: {exc.strerror}") from None
    result.refuse_if_nothing(path)
    types = {c.topic: c.ros for c in result.channels.values()}
    force = choose_topic(path, types, cfg, "force")
    pos = choose_topic(path, types, cfg, "position")
    data = {}
    for topic in (force, pos):
        info = result.by_topic(topic)
        if not bulk.complete(info):
            if result.damage is not None:
                raise InputError(
                    f"{path}: topic {topic!r} needs rosbags' decoder, which does not read a damaged "
                    f"file: the file is damaged at byte {result.damage.offset} ({result.damage.why})"
                )
            raise NeedsGenericError
        data[topic] = info.arrays()
    streams = ros_streams(path, cfg, force, data[force], pos, data[pos], types[pos], reader=reader)
    warning = result.warning(path, float(streams.time_s[-1]))
    if warning:
        add_warning(streams.details, "container-damaged", warning)
    return streams
