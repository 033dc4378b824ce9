"""One pass over an MCAP file's records, in file order, in bounded memory.

Chunks are decompressed one at a time (zstd, lz4 or none) and the message records inside are
found by a numba kernel, so that a batch of messages reaches the caller as arrays (channel id,
log time, start and end of each message's data in one byte buffer), never as one Python object
per message. Schema and Channel records (top level or inside chunks) are parsed with the mcap
package's record classes. Reading stops at DataEnd or the Footer; the summary and the indexes are
not needed. Where the file is truncated or damaged, :class:`McapDamage` says where, and the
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

__all__ = [
    "MAGIC",
    "ChannelScan",
    "Decoder",
    "McapDamage",
    "McapScan",
    "MessageBatch",
    "iter_batches",
    "scan",
]

MAGIC = b"\x89MCAP0\r\n"
_HEADER, _FOOTER, _SCHEMA, _CHANNEL, _MESSAGE, _CHUNK, _DATA_END = 0x01, 0x02, 0x03, 0x04, 0x05, 0x06, 0x0F
_TOP_LEVEL_BATCH = 4096
"""Messages outside chunks are handed on in batches of this many."""


class McapDamage(Exception):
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


@numba.njit(cache=True, nogil=True)  # type: ignore[misc]
def _u(buf: NDArray[np.uint8], at: int, size: int) -> int:
    v = np.uint64(0)
    for i in range(size - 1, -1, -1):
        v = (v << np.uint64(8)) | np.uint64(buf[at + i])
    return np.int64(v)


@numba.njit(cache=True, nogil=True)  # type: ignore[misc]
def _walk(
    buf: NDArray[np.uint8], msg_out: NDArray[np.int64], other_out: NDArray[np.int64]
) -> tuple[int, int, int]:
    """Records in ``buf`` (a chunk's records): message records into msg_out rows (channel,
    log time, data start, data end), others into other_out rows (opcode, body start, body end).
    Returns (messages, others, -1), or the offset of a record that runs past the end instead of -1."""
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
        import lz4.frame  # noqa: PLC0415 - a dependency of mcap, only needed for lz4 chunks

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
        raise McapDamage(offset, f"the file ends inside a record ({len(data)} of {size} bytes)")
    return data


def iter_batches(path: Path) -> Iterator[MessageBatch]:
    """The file's messages, batch by batch (one per chunk), in file order.

    The last batch may be empty: it carries the channels announced after the last message.
    Raises McapDamage where the data break off (after yielding every complete batch before; a
    file without DataEnd or Footer is cut off), OSError where the file cannot be opened.
    """
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    pending: list[tuple[int, int, bytes]] = []

    def flush() -> MessageBatch:
        chan = np.fromiter((p[0] for p in pending), dtype=np.int64, count=len(pending))
        log = np.fromiter((p[1] for p in pending), dtype=np.int64, count=len(pending))
        lengths = np.fromiter((len(p[2]) for p in pending), dtype=np.int64, count=len(pending))
        end = np.cumsum(lengths)
        data = np.frombuffer(b"".join(p[2] for p in pending), dtype=np.uint8)
        pending.clear()
        return MessageBatch(data, chan, log, end - lengths, end, schemas, channels)

    with path.open("rb") as fh:
        try:
            size = os.fstat(fh.fileno()).st_size
            if fh.read(len(MAGIC)) != MAGIC:
                raise McapDamage(0, "no MCAP magic at the start")
            while True:
                offset = fh.tell()
                head = fh.read(9)
                if len(head) == 0:
                    raise McapDamage(offset, "the file ends without a footer")
                if len(head) != 9:
                    raise McapDamage(offset, "the file ends inside a record header")
                op, length = head[0], struct.unpack_from("<Q", head, 1)[0]
                if op in (_DATA_END, _FOOTER):
                    break
                if op == 0 or offset + 9 + length > size:
                    raise McapDamage(
                        offset, f"a record (opcode {op:#04x}) of {length} bytes runs past the end of the file"
                    )
                if op not in (_SCHEMA, _CHANNEL, _MESSAGE, _CHUNK, _HEADER):
                    fh.seek(length, io.SEEK_CUR)
                    continue
                body = _read_exact(fh, length, offset)
                if op == _MESSAGE:
                    if length < 22:
                        raise McapDamage(offset, "message record too short")
                    chan, _seq, log_ns, _pub = struct.unpack_from("<HIQQ", body)
                    pending.append((chan, log_ns, body[22:]))
                    if len(pending) >= _TOP_LEVEL_BATCH:
                        yield flush()
                    continue
                if pending:
                    yield flush()
                if op != _CHUNK:
                    try:
                        _parse(op, body, schemas, channels)
                    except Exception as exc:
                        raise McapDamage(offset, f"{type(exc).__name__}: {exc}") from None
                    continue
                try:
                    records = np.frombuffer(_chunk_records(body), dtype=np.uint8)
                except Exception as exc:
                    raise McapDamage(offset, f"{type(exc).__name__}: {exc}") from None
                del body
                most = records.shape[0] // 9 + 1
                msgs = np.empty((min(most, records.shape[0] // 31 + 1), 4), dtype=np.int64)
                others = np.empty((most, 3), dtype=np.int64)
                nm, no, bad = _walk(records, msgs, others)
                for op_in, b0, b1 in others[:no].tolist():
                    if op_in in (_SCHEMA, _CHANNEL):
                        try:
                            _parse(op_in, records[b0:b1].tobytes(), schemas, channels)
                        except Exception as exc:
                            raise McapDamage(offset, f"{type(exc).__name__}: {exc}") from None
                if bad >= 0:
                    raise McapDamage(offset, "a record inside a chunk runs past the chunk")
                m = msgs[:nm]
                yield MessageBatch(
                    records, m[:, 0].copy(), m[:, 1].copy(), m[:, 2].copy(), m[:, 3].copy(), schemas, channels
                )
        except McapDamage:
            if pending:
                yield flush()  # the top-level messages before the damage
            raise
        yield flush()  # the rest, and the channels announced after the last message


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
    stamps: list[NDArray[np.int64]] = dataclasses.field(default_factory=list)
    values: list[NDArray[np.float64]] = dataclasses.field(default_factory=list)
    decoded: bool = False

    def arrays(self) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
        """Stamps (N,) [ns] and values (N, 3) of the decoded messages, in file order."""
        if not self.stamps:
            return np.zeros(0, dtype=np.int64), np.zeros((0, 3), dtype=np.float64)
        return np.concatenate(self.stamps), np.concatenate(self.values)


@dataclasses.dataclass
class McapScan:
    """Every channel of the file (by id; later channels with the same topic replace earlier
    ones in ``topics``), the total message count, and where the data broke off, if they did."""

    channels: dict[int, ChannelScan]
    messages: int
    damage: McapDamage | None

    def topics(self) -> dict[str, tuple[str, str]]:
        """topic -> (ROS type, encoding)."""
        return {c.topic: (c.ros, c.encoding) for c in self.channels.values()}

    def by_topic(self, topic: str) -> ChannelScan:
        return next(c for c in reversed(self.channels.values()) if c.topic == topic)


def scan(path: Path, decoder_for: Callable[[ChannelScan], Decoder | None]) -> McapScan:
    """One pass over ``path``: every channel's count and log-time span, and the messages of the
    channels ``decoder_for`` gives a decoder for (asked once per channel, on its first batch),
    decoded batch by batch. The channel's ``ros`` type is the schema name without '/msg/'."""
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
                sel = np.flatnonzero(batch.channel == cid) if ids.shape[0] > 1 else np.arange(count)
                log = batch.log_ns[sel]
                lo, hi = int(log.min()), int(log.max())
                info.first_ns = lo if info.first_ns is None else min(info.first_ns, lo)
                info.last_ns = hi if info.last_ns is None else max(info.last_ns, hi)
                if cid not in decoders:
                    decoders[cid] = decoder_for(info)
                dec = decoders[cid]
                if dec is not None:
                    st, val = dec(batch.data, batch.start[sel], batch.end[sel], log, info.count)
                    info.stamps.append(st)
                    info.values.append(val)
                    info.decoded = True
                info.count += count
    except McapDamage as exc:
        damage = exc
    return McapScan(found, total, damage)
