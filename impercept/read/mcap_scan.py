"""One pass over an MCAP file's records, in file order, in bounded memory, every check the
format has made: chunk CRCs, the data section's CRC, the summary's CRC, and the summary's
message count against the data section's.

Chunks are decompressed and their CRC checked one at a time by the mcap library
(``get_chunk_data_stream``), and the message records inside are found by a numba kernel, so that
a batch of messages reaches the caller as arrays (channel id, log time, start and end of each
message's data in one byte buffer), never as one Python object per message. Chunk, Schema,
Channel, DataEnd, Statistics and Footer records are parsed with the mcap library's record
classes. The records are framed here rather than by the library's StreamReader, which parses
every message index into a Python tuple per message (30 times slower on a ROS 2 MCAP:
bench/bench_read.py). Where the file is truncated or damaged, :class:`DamagedMcapError` says
where, and the batches before it have been delivered.
"""

from __future__ import annotations

import dataclasses
import io
import os
import struct
import zlib
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any, BinaryIO

import numba
import numpy as np
from mcap.data_stream import ReadDataStream
from mcap.records import Channel, Chunk, ChunkIndex, DataEnd, Footer, Schema, Statistics, SummaryOffset
from mcap.stream_reader import get_chunk_data_stream
from numpy.typing import NDArray

from impercept.errors import InputError
from impercept.read.buffers import StampedValues

__all__ = [
    "MAGIC",
    "ChannelScan",
    "DamagedMcapError",
    "Decoder",
    "McapScan",
    "MessageBatch",
    "iter_batches",
    "scan",
]

MAGIC = b"\x89MCAP0\r\n"
_HEADER, _FOOTER, _SCHEMA, _CHANNEL, _MESSAGE, _CHUNK = 0x01, 0x02, 0x03, 0x04, 0x05, 0x06
_CHUNK_INDEX, _STATISTICS, _SUMMARY_OFFSET, _DATA_END = 0x08, 0x0B, 0x0E, 0x0F
_TOP_LEVEL_BATCH = 4096
"""Messages outside chunks are handed on in batches of this many."""


class DamagedMcapError(Exception):
    """The file breaks off or is damaged at byte ``offset``; ``why`` says how. ``complete``: the
    data section was read to its end (the damage is in the summary or the footer, or one the
    data section's CRC or the summary's count reveals), so every message there was delivered."""

    def __init__(self, offset: int, why: str, *, complete: bool = False, cut: bool = False) -> None:
        super().__init__(why)
        self.offset = offset
        self.why = why
        self.complete = complete
        self.cut = cut
        """The file ends there (cut off), rather than holding something wrong."""


@dataclasses.dataclass
class MessageBatch:
    """Messages of one chunk (or a run of top-level messages), in file order.

    channel (n,) int64 channel id; log_ns (n,) int64 log time [ns]; data[start[i]:end[i]] is
    message i's payload (data (m,) uint8). ``schemas`` and ``channels`` hold every Schema and
    Channel record seen so far in the file (by id), those of this batch included.
    """

    data: NDArray[np.uint8]
    channel: NDArray[np.int64]
    log_ns: NDArray[np.int64]
    start: NDArray[np.int64]
    end: NDArray[np.int64]
    schemas: dict[int, Schema]
    channels: dict[int, Channel]


@numba.njit(cache=True, nogil=True, inline="always")
def _u(buf: NDArray[np.uint8], at: int, size: int) -> int:
    v = np.uint64(0)
    for i in range(size - 1, -1, -1):
        v = (v << np.uint64(8)) | np.uint64(buf[at + i])
    return int(v)


@numba.njit(cache=True, nogil=True)
def _walk(
    buf: NDArray[np.uint8], msg_out: NDArray[np.int64], other_out: NDArray[np.int64]
) -> tuple[int, int, int]:
    """Records in ``buf`` (a chunk's records): message records into msg_out rows (channel,
    log time, data start, data end), others into other_out rows (opcode, body start, body end).
    Returns (messages, others, -1), or the offset of a record that runs past the end instead of
    -1, or -2 where other_out is full."""
    n = buf.shape[0]
    pos = 0
    nm = 0
    no = 0
    while pos < n:
        if pos + 9 > n:
            return nm, no, pos
        op = buf[pos]
        length = _u(buf, pos + 1, 8)
        body = pos + 9
        if length < 0 or body + length > n:
            return nm, no, pos
        if op == 0x05:
            if length < 22:
                return nm, no, pos
            msg_out[nm, 0] = _u(buf, body, 2)
            msg_out[nm, 1] = _u(buf, body + 6, 8)
            msg_out[nm, 2] = body + 22
            msg_out[nm, 3] = body + length
            nm += 1
        else:
            if no == other_out.shape[0]:
                return nm, no, -2
            other_out[no, 0] = op
            other_out[no, 1] = body
            other_out[no, 2] = body + length
            no += 1
        pos = body + length
    return nm, no, -1


def _why(exc: BaseException) -> str:
    text = str(exc)
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


def _chunk_records(body: bytes) -> bytes:
    """The decompressed records of a Chunk record's body, its CRC checked (by the mcap library)."""
    chunk = Chunk.read(ReadDataStream(io.BytesIO(body)))
    (clen,) = struct.unpack_from("<I", body, 28)  # after start, end, uncompressed size and CRC
    (rlen,) = struct.unpack_from("<Q", body, 32 + clen)  # after the compression's name
    if len(chunk.data) != rlen:
        raise ValueError("the chunk's records run past the chunk")
    stream, size = get_chunk_data_stream(chunk, validate_crc=True)
    if size != chunk.uncompressed_size:
        raise ValueError(f"the chunk decompresses to {size} bytes, not {chunk.uncompressed_size}")
    return stream.read(size)


def _parse(op: int, body: bytes, schemas: dict[int, Schema], channels: dict[int, Channel]) -> None:
    stream = ReadDataStream(io.BytesIO(body))
    if op == _SCHEMA:
        schema = Schema.read(stream)
        schemas[schema.id] = schema
    elif op == _CHANNEL:
        channel = Channel.read(stream)
        channels[channel.id] = channel


def _read_exact(fh: BinaryIO, size: int, offset: int) -> bytes:
    data = fh.read(size)
    if len(data) != size:
        raise DamagedMcapError(
            offset, f"the file ends inside a record ({len(data)} of {size} bytes)", cut=True
        )
    return data


class _Records:
    """The state of one pass: Schema and Channel records so far, and top-level messages waiting
    to be handed on as a batch."""

    def __init__(self) -> None:
        self.schemas: dict[int, Schema] = {}
        self.channels: dict[int, Channel] = {}
        self.pending: list[tuple[int, int, bytes]] = []
        self.total = 0
        """Messages so far."""
        self.chunks: dict[int, int] = {}
        """Offset -> record length of every chunk so far."""
        self._msgs = np.empty((0, 4), dtype=np.int64)  # reused from chunk to chunk

    def record(self, op: int, body: bytes, offset: int) -> Iterator[MessageBatch]:
        """A data section record: the batches it completes."""
        if op == _MESSAGE:
            self.message(body, offset)
            self.total += 1
            if len(self.pending) >= _TOP_LEVEL_BATCH:
                yield self.flush()
            return
        if self.pending:
            yield self.flush()
        if op == _CHUNK:
            self.chunks[offset] = 9 + len(body)
            batch = self.chunk(body, offset)
            self.total += int(batch.channel.shape[0])
            yield batch
        elif op != _STATISTICS:
            self.parse(op, body, offset)

    def flush(self) -> MessageBatch:
        """The waiting top-level messages as one batch (possibly empty)."""
        p = self.pending
        chan = np.fromiter((m[0] for m in p), dtype=np.int64, count=len(p))
        log = np.fromiter((m[1] for m in p), dtype=np.int64, count=len(p))
        lengths = np.fromiter((len(m[2]) for m in p), dtype=np.int64, count=len(p))
        end = np.cumsum(lengths)
        data = np.frombuffer(b"".join(m[2] for m in p), dtype=np.uint8)
        self.pending = []
        return MessageBatch(data, chan, log, end - lengths, end, self.schemas, self.channels)

    def message(self, body: bytes, offset: int) -> None:
        """A top-level Message record's body, kept for the next batch."""
        if len(body) < 22:
            raise DamagedMcapError(offset, "message record too short")
        chan, _seq, log_ns, _pub = struct.unpack_from("<HIQQ", body)
        self.pending.append((chan, log_ns, body[22:]))

    def parse(self, op: int, body: bytes, offset: int) -> None:
        """A Schema or Channel record's body."""
        try:
            _parse(op, body, self.schemas, self.channels)
        except Exception as exc:
            raise DamagedMcapError(offset, f"{type(exc).__name__}: {exc}") from None

    def chunk(self, body: bytes, offset: int) -> MessageBatch:
        """The messages of a Chunk record's body (its Schema and Channel records parsed)."""
        try:
            records = np.frombuffer(_chunk_records(body), dtype=np.uint8)
        except Exception as exc:
            raise DamagedMcapError(offset, f"a chunk does not check: {_why(exc)}") from None
        most = records.shape[0] // 31 + 1  # the most message records that fit
        if self._msgs.shape[0] < most:
            self._msgs = np.empty((most, 4), dtype=np.int64)
        msgs = self._msgs
        others = np.empty((64, 3), dtype=np.int64)  # Schema and Channel records: few in a chunk
        nm, no, bad = _walk(records, msgs, others)
        if bad == -2:
            others = np.empty((records.shape[0] // 9 + 1, 3), dtype=np.int64)
            nm, no, bad = _walk(records, msgs, others)
        for op_in, b0, b1 in others[:no].tolist():
            if op_in in (_SCHEMA, _CHANNEL):
                self.parse(op_in, records[b0:b1].tobytes(), offset)
        if bad >= 0:
            raise DamagedMcapError(offset, "a record inside a chunk runs past the chunk")
        m = msgs[:nm]
        return MessageBatch(
            records,
            m[:, 0].copy(),
            m[:, 1].copy(),
            m[:, 2].copy(),
            m[:, 3].copy(),
            self.schemas,
            self.channels,
        )


def _next_record(fh: BinaryIO, size: int) -> tuple[int, int, bytes | None]:
    """(offset, opcode, body) of the next record; body None for records this pass skips."""
    offset = fh.tell()
    head = fh.read(9)
    if len(head) == 0:
        if offset == len(MAGIC):
            raise DamagedMcapError(
                offset, "the file ends after its 8-byte magic: it holds no records", cut=True
            )
        raise DamagedMcapError(offset, "the file ends without a footer", cut=True)
    if len(head) != 9:
        raise DamagedMcapError(offset, "the file ends inside a record header", cut=True)
    op, length = head[0], struct.unpack_from("<Q", head, 1)[0]
    if op == 0:
        raise DamagedMcapError(offset, f"a record of opcode 0x00 ({length} bytes): no MCAP record")
    if offset + 9 + length > size:
        raise DamagedMcapError(
            offset, f"a record (opcode {op:#04x}) of {length} bytes runs past the end of the file", cut=True
        )
    if op not in (_SCHEMA, _CHANNEL, _MESSAGE, _CHUNK, _HEADER, _DATA_END, _FOOTER, _STATISTICS):
        fh.seek(length, io.SEEK_CUR)
        return offset, op, None
    return offset, op, _read_exact(fh, length, offset)


def _start(fh: BinaryIO) -> int:
    """The file's size, after its magic (DamagedMcapError without)."""
    size = os.fstat(fh.fileno()).st_size
    if size < len(MAGIC):
        raise DamagedMcapError(0, f"the file is {size} bytes, shorter than the 8-byte MCAP magic", cut=True)
    if fh.read(len(MAGIC)) != MAGIC:
        raise DamagedMcapError(0, "no MCAP magic at the start")
    return size


def _record(kind: Any, body: bytes, offset: int) -> Any:
    """A record of class ``kind`` (the mcap library's) from its body."""
    try:
        return kind.read(ReadDataStream(io.BytesIO(body)))
    except Exception as exc:
        raise DamagedMcapError(
            offset, f"a {kind.__name__} record does not read ({_why(exc)})", complete=True
        ) from None


def _check_data_crc(fh: BinaryIO, data_end_at: int, data_end: DataEnd) -> None:
    """The data section's CRC (from the magic up to DataEnd), where the file has one."""
    if data_end.data_section_crc == 0:
        return
    back = fh.tell()
    fh.seek(0)
    crc = 0
    left = data_end_at
    while left:
        block = fh.read(min(left, 1 << 24))
        crc = zlib.crc32(block, crc)
        left -= len(block)
    fh.seek(back)
    if crc != data_end.data_section_crc:
        raise DamagedMcapError(
            data_end_at,
            f"the data section's CRC does not match (crc32 {crc:#010x}, DataEnd says "
            f"{data_end.data_section_crc:#010x}): damage outside the chunks, or in a chunk without a CRC",
            complete=True,
        )


def _summary(fh: BinaryIO, size: int, chunks: dict[int, int]) -> Statistics | None:
    """The records after DataEnd up to the Footer and the closing magic, checked: the summary's
    CRC where the file has one, and in any case that its offsets point where they should (chunk
    indexes at the chunks read, ``chunks``: offset -> record length; summary offsets and the
    footer's inside the summary). Its Statistics record, if any (DamagedMcapError, complete,
    where any of it is damaged or missing)."""
    stats = None
    start = fh.tell()
    groups: list[tuple[int, SummaryOffset]] = []
    indexes: list[tuple[int, ChunkIndex]] = []
    while True:
        offset = fh.tell()
        head = fh.read(9)
        if len(head) != 9:
            raise DamagedMcapError(
                offset, "the file ends after the data section, without a footer", complete=True
            )
        op, length = head[0], struct.unpack_from("<Q", head, 1)[0]
        if op == 0 or offset + 9 + length > size:
            raise DamagedMcapError(
                offset,
                f"a summary record (opcode {op:#04x}) of {length} bytes runs past the end of the file",
                complete=True,
            )
        body = fh.read(length)
        if op == _STATISTICS:
            stats = _record(Statistics, body, offset)
        elif op == _CHUNK_INDEX:
            indexes.append((offset, _record(ChunkIndex, body, offset)))
        elif op == _SUMMARY_OFFSET:
            groups.append((offset, _record(SummaryOffset, body, offset)))
        elif op == _FOOTER:
            _check_footer(fh, offset, _record(Footer, body, offset), start if offset > start else 0)
            for at, index in indexes:  # after the CRC: where there is one, it says it first
                _check_chunk_index(index, at, chunks)
            for at, group in groups:
                _check_group(group, at, start, offset)
            return stats


def _check_group(group: SummaryOffset, offset: int, start: int, footer_at: int) -> None:
    """A SummaryOffset points inside the summary (bytes ``start`` to ``footer_at``)."""
    end = group.group_start + group.group_length
    if not start <= group.group_start <= end <= footer_at:
        raise DamagedMcapError(
            offset,
            f"a summary offset (bytes {group.group_start} to {end}) points outside the summary "
            f"(bytes {start} to {footer_at})",
            complete=True,
        )


def _check_chunk_index(index: ChunkIndex, offset: int, chunks: dict[int, int]) -> None:
    """A ChunkIndex points at a chunk read (``chunks``: offset -> record length)."""
    if chunks.get(index.chunk_start_offset) != index.chunk_length:
        raise DamagedMcapError(
            offset,
            f"a chunk index points at byte {index.chunk_start_offset} ({index.chunk_length} bytes), "
            "where no chunk of that length is",
            complete=True,
        )


def _check_footer(fh: BinaryIO, footer_at: int, footer: Footer, summary_at: int) -> None:
    """The magic after the Footer; its offsets (``summary_at``: where the summary starts, 0 for
    none); the summary's CRC (from its start through the Footer's summary_offset_start field)."""
    if fh.read(len(MAGIC)) != MAGIC:
        raise DamagedMcapError(fh.tell(), "no MCAP magic after the footer", complete=True)
    if footer.summary_start not in (0, summary_at) or not (
        footer.summary_offset_start == 0 or summary_at <= footer.summary_offset_start < footer_at
    ):
        raise DamagedMcapError(
            footer_at,
            f"the footer's offsets (summary at byte {footer.summary_start}, summary offsets at "
            f"{footer.summary_offset_start}) do not point into the summary "
            f"(bytes {summary_at} to {footer_at})",
            complete=True,
        )
    if footer.summary_crc == 0:
        return
    start = footer.summary_start or footer_at
    fh.seek(start)
    crc = zlib.crc32(fh.read(footer_at + 1 + 8 + 8 + 8 - start))  # opcode, length, the two offsets
    if crc != footer.summary_crc:
        raise DamagedMcapError(
            start,
            f"the summary's CRC does not match (crc32 {crc:#010x}, "
            f"the footer says {footer.summary_crc:#010x})",
            complete=True,
        )


def _after_data(
    fh: BinaryIO, size: int, last: tuple[int, int, bytes], total: int, chunks: dict[int, int]
) -> None:
    """The checks after the data section (``last``: its DataEnd, or a Footer without one; ``total``
    messages in ``chunks``, offset -> record length): the data section's CRC, the summary, the
    footer, the summary's counts against the data's."""
    offset, op, body = last
    if op == _DATA_END:
        _check_data_crc(fh, offset, _record(DataEnd, body, offset))
        stats = _summary(fh, size, chunks)
    else:  # a Footer without DataEnd
        stats = None
        _check_footer(fh, offset, _record(Footer, body, offset), 0)
    if stats is not None and (stats.message_count, stats.chunk_count) != (total, len(chunks)):
        raise DamagedMcapError(
            offset,
            f"the summary counts {stats.message_count} messages in {stats.chunk_count} chunks, "
            f"the data section holds {total} in {len(chunks)}",
            complete=True,
        )


def iter_batches(path: Path) -> Iterator[MessageBatch]:
    """The file's messages, batch by batch (one per chunk), in file order.

    The last batch may be empty: it carries the channels announced after the last message.
    Raises DamagedMcapError where the data break off (after yielding every complete batch before;
    a file without DataEnd or Footer is cut off), or, with ``complete`` set, after the last
    batch where the data section was read to its end but its CRC, the summary (its records, its
    CRC, its message count) or the footer do not check; OSError where the file cannot be opened.
    """
    state = _Records()
    with path.open("rb") as fh:
        try:
            size = _start(fh)
            while True:
                offset, op, body = _next_record(fh, size)
                if body is None:
                    continue
                if op in (_DATA_END, _FOOTER):
                    break
                yield from state.record(op, body, offset)
        except DamagedMcapError:
            yield state.flush()  # the top-level messages before the damage, the channels so far
            raise
        late: DamagedMcapError | None = None
        try:
            _after_data(fh, size, (offset, op, body), state.total, state.chunks)
        except DamagedMcapError as exc:
            late = exc
        yield state.flush()  # the rest, and the channels announced after the last message
        if late is not None:
            raise late


Decoder = Callable[
    [NDArray[np.uint8], NDArray[np.int64], NDArray[np.int64], NDArray[np.int64], int],
    tuple[NDArray[np.int64], NDArray[np.float64]],
]
"""(data, start, end, log_ns, first) of n messages of one channel, ``first`` the number of its
messages before them -> (stamps (n,) [ns], values (n, 3)); raises InputError on a bad message."""


@dataclasses.dataclass
class ChannelScan:
    """What one pass found on one channel: topic, ROS type, encoding, message count, first and
    last log time [ns], and, where a decoder was given for it, the decoded stamps (N,) [ns] and
    values (N, 3)."""

    topic: str
    ros: str
    encoding: str
    count: int = 0
    first_ns: int | None = None
    last_ns: int | None = None
    decoded: StampedValues | None = None
    schema: Schema | None = None
    """The channel's Schema record (its definition), if it has one."""

    def arrays(self) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
        """Stamps (N,) [ns] and values (N, 3) of the decoded messages, in file order."""
        if self.decoded is None:
            return np.zeros(0, dtype=np.int64), np.zeros((0, 3), dtype=np.float64)
        return self.decoded.arrays()


@dataclasses.dataclass
class McapScan:
    """Every channel of the file (by id; later channels with the same topic replace earlier
    ones in ``topics``), the total message count, and where the data broke off, if they did."""

    channels: dict[int, ChannelScan]
    messages: int
    damage: DamagedMcapError | None

    def topics(self) -> dict[str, tuple[str, str]]:
        """topic -> (ROS type, encoding)."""
        return {c.topic: (c.ros, c.encoding) for c in self.channels.values()}

    def by_topic(self, topic: str) -> ChannelScan:
        return next(c for c in reversed(self.channels.values()) if c.topic == topic)

    def refuse_if_nothing(self, path: Path) -> None:
        """InputError where the file breaks off before any message."""
        d = self.damage
        if d is None or self.messages or d.complete:
            return
        if d.cut:
            raise InputError(f"{path}: not a readable MCAP file: it breaks off before any message ({d.why})")
        raise InputError(
            f"{path}: not a readable MCAP file: damaged at byte {d.offset}, before any message ({d.why})"
        )

    def warning(self, path: Path, t_end_s: float) -> str | None:
        """The damage, as a warning for report.json (None for an intact file): where it is,
        what was read, up to which time the log is analysed."""
        d = self.damage
        if d is None:
            return None
        if d.complete:
            return (
                f"{path}: the file is damaged at byte {d.offset} ({d.why}); its data section was read "
                f"to the end, {self.messages} messages; analysed up to t = {t_end_s:.6f} s"
            )
        return (
            f"{path}: the file is damaged at byte {d.offset} ({d.why}); read in order up to there, "
            f"{self.messages} messages; analysed up to t = {t_end_s:.6f} s"
        )


def _take(
    info: ChannelScan, batch: MessageBatch, sel: NDArray[np.int64], dec: Decoder | None, expected: int
) -> None:
    """Count (and decode, with ``dec``) the messages ``sel`` of a batch, all on ``info``'s channel."""
    log = batch.log_ns[sel]
    lo, hi = int(log.min()), int(log.max())
    info.first_ns = lo if info.first_ns is None else min(info.first_ns, lo)
    info.last_ns = hi if info.last_ns is None else max(info.last_ns, hi)
    if dec is not None:
        st, val = dec(batch.data, batch.start[sel], batch.end[sel], log, info.count)
        if info.decoded is None:
            info.decoded = StampedValues(expected)
        info.decoded.append(st, val)
    info.count += int(sel.shape[0])


def scan(
    path: Path, decoder_for: Callable[[ChannelScan], Decoder | None], expected: dict[int, int] | None = None
) -> McapScan:
    """One pass over ``path``: every channel's count and log-time span, and the messages of the
    channels ``decoder_for`` gives a decoder for (asked once per channel, on its first batch),
    decoded batch by batch. The channel's ``ros`` type is the schema name without '/msg/' (as
    ROS 1 names types).
    ``expected``: channel id -> message count (a summary's statistics), to size the arrays."""
    found: dict[int, ChannelScan] = {}
    decoders: dict[int, Decoder | None] = {}
    total = 0
    damage = None
    # a damaged summary may count anything: a hint no larger than the messages the file could hold
    most = path.stat().st_size // 16
    try:
        for batch in iter_batches(path):
            for cid, ch in batch.channels.items():
                if cid not in found:
                    schema = batch.schemas.get(ch.schema_id)
                    found[cid] = ChannelScan(
                        ch.topic,
                        schema.name.replace("/msg/", "/") if schema else "",
                        ch.message_encoding,
                        schema=schema,
                    )
            if batch.channel.shape[0] == 0:
                continue
            total += int(batch.channel.shape[0])
            ids, counts = np.unique(batch.channel, return_counts=True)
            for cid, count in zip(ids.tolist(), counts.tolist(), strict=True):
                info = found.get(cid)
                if info is None:
                    continue  # a message on a channel never announced: unusable, as in the mcap reader
                if cid not in decoders:
                    decoders[cid] = decoder_for(info)
                sel = np.flatnonzero(batch.channel == cid) if ids.shape[0] > 1 else np.arange(count)
                _take(info, batch, sel, decoders[cid], min((expected or {}).get(cid, 0), most))
    except DamagedMcapError as exc:
        damage = exc
    return McapScan(found, total, damage)
