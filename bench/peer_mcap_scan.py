"""One pass over an MCAP file's records, in file order, in bounded memory.

Chunks are decompressed one at a time (zstd, lz4 or none) and the message records inside are
found by a numba kernel, so that a batch of messages reaches the caller as arrays (channel id,
log time, start and end of each message's data in one byte buffer), never as one Python object
per message. Schema and Channel records (top level or inside chunks) are parsed with the mcap
package's record classes. Reading stops at DataEnd or the Footer; the summary and the indexes are
not needed. Where the file is truncated or damaged, :class:`DamagedMcapError` says where, and the
batches before it have been delivered.
"""

from __future__ import annotations

import dataclasses
import io
import os
import struct
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import BinaryIO

import numba
import numpy as np
from mcap.data_stream import ReadDataStream
from mcap.records import Channel, Schema
from numpy.typing import NDArray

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
_HEADER, _FOOTER, _SCHEMA, _CHANNEL, _MESSAGE, _CHUNK, _DATA_END = 0x01, 0x02, 0x03, 0x04, 0x05, 0x06, 0x0F
_TOP_LEVEL_BATCH = 4096
"""Messages outside chunks are handed on in batches of this many."""


class DamagedMcapError(Exception):
    """The file breaks off or is damaged at byte ``offset``; ``why`` says how."""

    def __init__(self, offset: int, why: str) -> None:
        super().__init__(why)
        self.offset = offset
        self.why = why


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


def _decompress(compression: str, data: bytes, size: int) -> bytes:
    if compression == "":
        return data
    if compression == "zstd":
        import zstandard  # noqa: PLC0415 - a dependency of mcap, only needed for zstd chunks

        return zstandard.ZstdDecompressor().decompress(data, max_output_size=size)
    if compression == "lz4":
        import lz4.frame  # type: ignore[import-untyped]  # noqa: PLC0415 - mcap's, for lz4 chunks

        out: bytes = lz4.frame.decompress(data)
        return out
    raise ValueError(f"chunk compression {compression!r} is not supported")


def _chunk_records(body: bytes) -> bytes:
    """The decompressed records of a Chunk record's body."""
    # message_start_time u64, message_end_time u64, uncompressed_size u64, uncompressed_crc u32,
    # compression string (u32 length), records (u64 length)
    size = struct.unpack_from("<Q", body, 16)[0]
    (clen,) = struct.unpack_from("<I", body, 28)
    compression = body[32 : 32 + clen].decode()
    (rlen,) = struct.unpack_from("<Q", body, 32 + clen)
    start = 40 + clen
    records = body[start : start + rlen]
    if len(records) != rlen:
        raise ValueError("chunk records run past the chunk")
    out = _decompress(compression, records, size)
    if len(out) != size:
        raise ValueError(f"chunk decompresses to {len(out)} bytes, not {size}")
    return out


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
        raise DamagedMcapError(offset, f"the file ends inside a record ({len(data)} of {size} bytes)")
    return data


class _Records:
    """The state of one pass: Schema and Channel records so far, and top-level messages waiting
    to be handed on as a batch."""

    def __init__(self) -> None:
        self.schemas: dict[int, Schema] = {}
        self.channels: dict[int, Channel] = {}
        self.pending: list[tuple[int, int, bytes]] = []
        self._msgs = np.empty((0, 4), dtype=np.int64)  # reused from chunk to chunk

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
            raise DamagedMcapError(offset, f"{type(exc).__name__}: {exc}") from None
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
    """(offset, opcode, body) of the next record; body None for records this pass skips,
    opcode 0 at DataEnd or the Footer."""
    offset = fh.tell()
    head = fh.read(9)
    if len(head) == 0:
        raise DamagedMcapError(offset, "the file ends without a footer")
    if len(head) != 9:
        raise DamagedMcapError(offset, "the file ends inside a record header")
    op, length = head[0], struct.unpack_from("<Q", head, 1)[0]
    if op in (_DATA_END, _FOOTER):
        return offset, 0, None
    if op == 0 or offset + 9 + length > size:
        raise DamagedMcapError(
            offset, f"a record (opcode {op:#04x}) of {length} bytes runs past the end of the file"
        )
    if op not in (_SCHEMA, _CHANNEL, _MESSAGE, _CHUNK, _HEADER):
        fh.seek(length, io.SEEK_CUR)
        return offset, op, None
    return offset, op, _read_exact(fh, length, offset)


def _start(fh: BinaryIO) -> int:
    """The file's size, after its magic (DamagedMcapError without)."""
    if fh.read(len(MAGIC)) != MAGIC:
        raise DamagedMcapError(0, "no MCAP magic at the start")
    return os.fstat(fh.fileno()).st_size


def iter_batches(path: Path) -> Iterator[MessageBatch]:
    """The file's messages, batch by batch (one per chunk), in file order.

    The last batch may be empty: it carries the channels announced after the last message.
    Raises DamagedMcapError where the data break off (after yielding every complete batch before; a
    file without DataEnd or Footer is cut off), OSError where the file cannot be opened.
    """
    state = _Records()
    with path.open("rb") as fh:
        try:
            size = _start(fh)
            while True:
                offset, op, body = _next_record(fh, size)
                if op == 0:
                    break
                if body is None:
                    continue
                if op == _MESSAGE:
                    state.message(body, offset)
                    if len(state.pending) >= _TOP_LEVEL_BATCH:
                        yield state.flush()
                    continue
                if state.pending:
                    yield state.flush()
                if op == _CHUNK:
                    yield state.chunk(body, offset)
                else:
                    state.parse(op, body, offset)
        except DamagedMcapError:
            if state.pending:
                yield state.flush()  # the top-level messages before the damage
            raise
        yield state.flush()  # the rest, and the channels announced after the last message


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
    decoded batch by batch. The channel's ``ros`` type is the schema name without '/msg/'.
    ``expected``: channel id -> message count (a summary's statistics), to size the arrays."""
    from impercept.read.ros_json import ros_type  # noqa: PLC0415 - keeps this module format-neutral

    found: dict[int, ChannelScan] = {}
    decoders: dict[int, Decoder | None] = {}
    total = 0
    damage = None
    try:
        for batch in iter_batches(path):
            for cid, ch in batch.channels.items():
                if cid not in found:
                    schema = batch.schemas.get(ch.schema_id)
                    found[cid] = ChannelScan(
                        ch.topic, ros_type(schema.name) if schema else "", ch.message_encoding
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
                _take(info, batch, sel, decoders[cid], (expected or {}).get(cid, 0))
    except DamagedMcapError as exc:
        damage = exc
    return McapScan(found, total, damage)
