"""One pass over a ROS 1 bag (format 2.0) in file order, chunk by chunk, in bounded memory.

rosbags' reader builds a Python object per message from the bag's index before the first one is
read (and one more per message read); here the chunks are read in order instead: each chunk is
decompressed (rosbags' decompressors: none, bz2, lz4) and the records inside found by a numba
kernel, so that a chunk's messages reach the caller as arrays (connection id, log time, start and
end of each message's data in one byte buffer). Connection records are parsed with rosbags'
record header class. The index at the end is not needed: a bag cut off or damaged is read up to
the damage (:class:`DamagedBagError` says where), and one whose index disagrees with its chunks
says so.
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
from numpy.typing import NDArray
from rosbags.rosbag1.reader import Header, decompressors

from impercept.read.buffers import StampedValues

__all__ = ["BAG_MAGIC", "Bag1Scan", "Connection1", "DamagedBagError", "scan_bag1"]

BAG_MAGIC = b"#ROSBAG V2.0\n"
_MSGDATA, _BAGHEADER, _INDEXDATA, _CHUNK, _CHUNKINFO, _CONNECTION = 0x02, 0x03, 0x04, 0x05, 0x06, 0x07


class DamagedBagError(Exception):
    """The bag breaks off or is damaged at byte ``offset``; ``why`` says how. ``complete``: every
    chunk was read (the damage is in the index or the bag header's counts)."""

    def __init__(self, offset: int, why: str, *, complete: bool = False) -> None:
        super().__init__(why)
        self.offset = offset
        self.why = why
        self.complete = complete


class NotABagError(Exception):
    """Not a ROS 1 bag of format 2.0 (rosbags says what it is)."""


@dataclasses.dataclass
class Connection1:
    """A connection of the bag: its topic, type ('geometry_msgs/WrenchStamped'), message
    definition, and what one pass found: message count and, with a decoder, the decoded stamps
    (N,) [ns] and values (N, 3)."""

    topic: str
    type: str
    msgdef: str
    count: int = 0
    decoded: StampedValues | None = None

    def arrays(self) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
        if self.decoded is None:
            return np.zeros(0, dtype=np.int64), np.zeros((0, 3), dtype=np.float64)
        return self.decoded.arrays()


Decoder1 = Callable[
    [NDArray[np.uint8], NDArray[np.int64], NDArray[np.int64], NDArray[np.int64]],
    tuple[NDArray[np.int64], NDArray[np.float64]],
]
"""(data, start, end, log_ns) of n messages of one connection -> (stamps (n,) [ns], values (n, 3))."""


@dataclasses.dataclass
class Bag1Scan:
    """Every connection of the bag (by id), the total message count, and the damage, if any."""

    connections: dict[int, Connection1]
    messages: int
    damage: DamagedBagError | None

    def warning(self, path: Path, t_end_s: float) -> str | None:
        """The damage as a warning for report.json (None for an intact bag)."""
        d = self.damage
        if d is None:
            return None
        read = "every chunk was read" if d.complete else "read in order up to there"
        return (
            f"{path}: the bag is damaged at byte {d.offset} ({d.why}); {read}, {self.messages} "
            f"messages; analysed up to t = {t_end_s:.6f} s"
        )


@numba.njit(cache=True, nogil=True, inline="always")
def _u32(buf: NDArray[np.uint8], at: int) -> int:
    return int(buf[at]) | (int(buf[at + 1]) << 8) | (int(buf[at + 2]) << 16) | (int(buf[at + 3]) << 24)


@numba.njit(cache=True, nogil=True)
def _walk(  # noqa: C901, PLR0911, PLR0912 - one walk through a chunk, in one function for speed
    buf: NDArray[np.uint8], msg_out: NDArray[np.int64], conn_out: NDArray[np.int64]
) -> tuple[int, int, int]:
    """Records of a decompressed chunk: message data records into msg_out rows (connection, log
    time [ns], data start, data end), connection records into conn_out rows (header start,
    header end, data start, data end; each start at its uint32 length). Returns (messages,
    connections, -1), or the offset of a record that does not fit instead of -1, or -2 where
    conn_out is full."""
    n = buf.shape[0]
    pos = 0
    nm = 0
    nc = 0
    while pos < n:
        if pos + 4 > n:
            return nm, nc, pos
        hs = pos + 4
        he = hs + _u32(buf, pos)
        if he + 4 > n:
            return nm, nc, pos
        op = -1
        conn = -1
        stamp = 0
        p = hs
        while p < he:
            if p + 4 > he:
                return nm, nc, pos
            fs = p + 4
            fe = fs + _u32(buf, p)
            if fe > he:
                return nm, nc, pos
            eq = fs
            while eq < fe and buf[eq] != 61:  # '='
                eq += 1
            size = eq - fs
            if size == 2 and buf[fs] == 111 and buf[fs + 1] == 112 and fe > eq + 1:  # op
                op = int(buf[eq + 1])
            elif size == 4 and buf[fs] == 99 and buf[fs + 1] == 111 and fe >= eq + 5:  # conn
                conn = _u32(buf, eq + 1)
            elif size == 4 and buf[fs] == 116 and buf[fs + 1] == 105 and fe >= eq + 9:  # time
                stamp = _u32(buf, eq + 1) * 1_000_000_000 + _u32(buf, eq + 5)
            p = fe
        ds = he + 4
        de = ds + _u32(buf, he)
        if de > n:
            return nm, nc, pos
        if op == 0x02:
            if conn < 0:
                return nm, nc, pos
            msg_out[nm, 0] = conn
            msg_out[nm, 1] = stamp
            msg_out[nm, 2] = ds
            msg_out[nm, 3] = de
            nm += 1
        elif op == 0x07:
            if nc == conn_out.shape[0]:
                return nm, nc, -2
            conn_out[nc, 0] = pos
            conn_out[nc, 1] = he
            conn_out[nc, 2] = he
            conn_out[nc, 3] = de
            nc += 1
        pos = de
    return nm, nc, -1


def _connection(header: bytes, data: bytes) -> tuple[int, Connection1]:
    """A connection record (its header and data, each with its uint32 length) as (id, Connection1)."""
    head = Header.read(io.BytesIO(header))
    body = Header.read(io.BytesIO(data))
    conn = Connection1(
        head.get_string("topic"),
        body.get_string("type"),
        body.get_string("message_definition") if "message_definition" in body else "",
    )
    return head.get_uint32("conn"), conn


class _State:
    """What one pass has found so far."""

    def __init__(self, decoder_for: Callable[[Connection1], Decoder1 | None], expected: int) -> None:
        self.connections: dict[int, Connection1] = {}
        self.decoders: dict[int, Decoder1 | None] = {}
        self.decoder_for = decoder_for
        self.expected = expected
        self.messages = 0
        self.chunks = 0
        self._msgs = np.empty((0, 4), dtype=np.int64)

    def chunk(self, records: NDArray[np.uint8], offset: int) -> None:
        most = records.shape[0] // 20 + 1  # the most message records that fit
        if self._msgs.shape[0] < most:
            self._msgs = np.empty((most, 4), dtype=np.int64)
        conns = np.empty((64, 4), dtype=np.int64)
        nm, nc, bad = _walk(records, self._msgs, conns)
        if bad == -2:
            conns = np.empty((records.shape[0] // 8 + 1, 4), dtype=np.int64)
            nm, nc, bad = _walk(records, self._msgs, conns)
        for h0, h1, d0, d1 in conns[:nc].tolist():
            try:
                cid, conn = _connection(records[h0:h1].tobytes(), records[d0:d1].tobytes())
            except Exception as exc:
                raise DamagedBagError(
                    offset, f"a connection record in a chunk does not read ({exc})"
                ) from None
            self.connections.setdefault(cid, conn)
        if bad >= 0:
            raise DamagedBagError(offset, "a record inside a chunk runs past the chunk")
        self._take(records, self._msgs[:nm])
        self.chunks += 1

    def _take(self, data: NDArray[np.uint8], msgs: NDArray[np.int64]) -> None:
        if msgs.shape[0] == 0:
            return
        self.messages += int(msgs.shape[0])
        ids = np.unique(msgs[:, 0])
        for cid in ids.tolist():
            conn = self.connections.get(cid)
            if conn is None:
                continue  # a message on a connection never announced: unusable
            sel = msgs[msgs[:, 0] == cid] if ids.shape[0] > 1 else msgs
            if cid not in self.decoders:
                self.decoders[cid] = self.decoder_for(conn)
            dec = self.decoders[cid]
            if dec is not None:
                stamps, values = dec(data, sel[:, 2].copy(), sel[:, 3].copy(), sel[:, 1].copy())
                if conn.decoded is None:
                    conn.decoded = StampedValues(self.expected)
                conn.decoded.append(stamps, values)
            conn.count += int(sel.shape[0])


def _records(fh: BinaryIO, size: int, end: int) -> Iterator[tuple[int, Header, int, int]]:
    """(offset, header, data offset, data length) of each top-level record, in file order, up to
    byte ``end`` (the index's start)."""
    while True:
        offset = fh.tell()
        if offset >= end:
            return
        raw = fh.read(4)
        if len(raw) != 4:
            raise DamagedBagError(offset, "the file ends inside a record")
        (hlen,) = struct.unpack("<I", raw)
        if offset + 8 + hlen > size:
            raise DamagedBagError(offset, f"a record header of {hlen} bytes runs past the end of the file")
        try:
            header = Header.read(io.BytesIO(raw + fh.read(hlen)))
        except Exception as exc:
            raise DamagedBagError(offset, f"a record header does not read ({exc})") from None
        (dlen,) = struct.unpack("<I", fh.read(4))
        at = fh.tell()
        if at + dlen > size:
            raise DamagedBagError(offset, f"a record of {dlen} bytes runs past the end of the file")
        yield offset, header, at, dlen
        fh.seek(at + dlen)


def _op(header: Header, offset: int) -> int:
    try:
        return header.get_uint8("op")
    except Exception:
        raise DamagedBagError(offset, "a record without its op field") from None


def _bag_header(fh: BinaryIO, size: int) -> tuple[int, int]:
    """(chunk count, index position) from the bag header record, which comes first."""
    for offset, header, at, dlen in _records(fh, size, size):
        if _op(header, offset) != _BAGHEADER:
            break
        try:
            counts = header.get_uint32("chunk_count"), header.get_uint64("index_pos")
        except Exception:
            break
        fh.seek(at + dlen)  # past its padding
        return counts
    raise DamagedBagError(len(BAG_MAGIC), "no bag header record after the magic")


def scan_bag1(
    path: Path, decoder_for: Callable[[Connection1], Decoder1 | None], expected: int = 0
) -> Bag1Scan:
    """One pass over the bag's chunks: every connection's message count, and the messages of the
    connections ``decoder_for`` gives a decoder for (asked once each), decoded chunk by chunk.
    NotABagError where the file is not a ROS 1 bag of format 2.0; OSError where it cannot be read.
    ``expected``: a message count per decoded connection, to size the arrays."""
    state = _State(decoder_for, expected)
    damage = None
    with path.open("rb") as fh:
        size = os.fstat(fh.fileno()).st_size
        if fh.read(len(BAG_MAGIC)) != BAG_MAGIC:
            raise NotABagError
        try:
            chunk_count, index_pos = _bag_header(fh, size)
            end = index_pos if len(BAG_MAGIC) < index_pos <= size else size
            for offset, header, _at, dlen in _records(fh, size, end):
                if _op(header, offset) == _CHUNK:
                    compression = header.get_string("compression")
                    if compression not in decompressors:
                        raise DamagedBagError(offset, f"a chunk compressed with {compression!r}")
                    try:
                        records = decompressors[compression](fh.read(dlen))
                    except Exception as exc:
                        raise DamagedBagError(offset, f"a chunk does not decompress ({exc})") from None
                    if len(records) != header.get_uint32("size"):
                        raise DamagedBagError(
                            offset,
                            f"a chunk decompresses to {len(records)} bytes, not {header.get_uint32('size')}",
                        )
                    state.chunk(np.frombuffer(records, dtype=np.uint8), offset)
            if chunk_count != state.chunks or not index_pos:
                raise DamagedBagError(
                    len(BAG_MAGIC),
                    f"the bag header counts {chunk_count} chunks, the file holds {state.chunks}"
                    + ("; the bag was not closed (not indexed)" if chunk_count == 0 else ""),
                    complete=True,
                )
        except DamagedBagError as exc:
            damage = exc
    return Bag1Scan(state.connections, state.messages, damage)
