"""A ROS 2 sqlite3 bag's messages of one topic, block by block as one byte buffer each (no Python
object per message): SQLite concatenates each block's blobs, lengths and log times
(group_concat, in row order). For the bulk decoders (ros/bulk.py) of the frames path, and the
two-topic reader's fast path (formats/rosbag2.py)."""

from __future__ import annotations

import sqlite3
from collections.abc import Iterator
from pathlib import Path

import numba
import numpy as np
from numpy.typing import NDArray
from ruamel.yaml import YAML

__all__ = ["Block", "BlocksUnusableError", "parse_ints", "row_blocks", "sqlite_files", "topic_blocks"]

Block = tuple[NDArray[np.uint8], NDArray[np.int64], NDArray[np.int64], NDArray[np.int64]]
"""(buffer, starts, ends, log times [ns]) of a block of messages."""

ROWS = 1 << 18
"""Message ids per query."""


@numba.njit(cache=True, nogil=True)
def parse_ints(text: NDArray[np.uint8], n: int) -> NDArray[np.int64]:
    """n comma-separated decimal integers (SQLite's group_concat of an integer column)."""
    out = np.zeros(n, dtype=np.int64)
    k = 0
    v = 0
    neg = False
    for c in text:
        if c == 44:  # ','
            out[k] = -v if neg else v
            k += 1
            v = 0
            neg = False
        elif c == 45:  # '-'
            neg = True
        else:
            v = v * 10 + (c - 48)
    if k < n:
        out[k] = -v if neg else v
    return out


def sqlite_files(path: Path) -> list[Path] | None:
    """The storage files of an uncompressed ROS 2 sqlite3 bag folder, None for anything else."""
    if not path.is_dir():
        return None
    try:
        meta = YAML(typ="safe").load((path / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
        files = [path / str(f) for f in meta["relative_file_paths"]]
        compressed = bool(meta.get("compression_mode") or meta.get("compression_format"))
        storage = str(meta.get("storage_identifier", ""))
    except Exception:  # rosbags says what is wrong with it
        return None
    if compressed or storage != "sqlite3" or not files or not all(f.is_file() for f in files):
        return None
    return files


class BlocksUnusableError(Exception):
    """The topic's rows cannot be taken as they are (out of log-time order, ...): rosbags reads it."""


def topic_blocks(files: list[Path], topic: str, *, log_times: bool = True) -> Iterator[Block]:
    """The topic's messages block by block in row order (log-time order: checked where
    ``log_times``; without, the log times are zeros and the caller checks the header stamps);
    BlocksUnusableError (possibly after some blocks) where this cannot give exactly what rosbags
    would."""
    try:
        yield from _blocks(files, topic, log_times)
    except sqlite3.Error:
        raise BlocksUnusableError from None


def _blocks(files: list[Path], topic: str, log_times: bool) -> Iterator[Block]:
    last = None
    for f in files:
        con = sqlite3.connect(f"file:{f}?mode=ro&immutable=1", uri=True)
        try:
            if con.execute("PRAGMA encoding").fetchone()[0] != "UTF-8":
                raise BlocksUnusableError  # group_concat would convert the blobs
            ids = [int(r[0]) for r in con.execute("SELECT id FROM topics WHERE name = ?", (topic,))]
            if len(ids) > 1:
                raise BlocksUnusableError
            if not ids:
                continue
            for buf, starts, ends, stamp_text, n in row_blocks(con, ids[0], log_times=log_times):
                if not log_times:
                    yield buf, starts, ends, np.zeros(n, dtype=np.int64)
                    continue
                log_ns = parse_ints(np.frombuffer(stamp_text or b"", dtype=np.uint8), n)
                if np.any(log_ns[1:] < log_ns[:-1]) or (last is not None and log_ns[0] < last):
                    raise BlocksUnusableError  # rosbags sorts rows by log time: leave it to rosbags
                last = int(log_ns[-1])
                yield buf, starts, ends, log_ns
        finally:
            con.close()


def row_blocks(
    con: sqlite3.Connection, topic_id: int, *, log_times: bool
) -> Iterator[tuple[NDArray[np.uint8], NDArray[np.int64], NDArray[np.int64], bytes | None, int]]:
    """One topic's rows of an open ROS 2 database, ROWS ids at a time in id order: the messages
    joined into one buffer, each message's start and end in it, the log times as text (comma
    separated, where ``log_times``, else None) and the count. BlocksUnusableError where the
    lengths do not add up to the buffer."""
    stamps_sql = "CAST(group_concat(timestamp, ',') AS BLOB)" if log_times else "NULL"
    query = (
        f"SELECT CAST(group_concat(data, '') AS BLOB), {stamps_sql}, min(length(data)), max(length(data)), "
        "count(*) FROM messages WHERE id >= ? AND id < ? AND topic_id = ?"
    )
    lengths_query = (
        "SELECT CAST(group_concat(length(data), ',') AS BLOB) FROM messages "
        "WHERE id >= ? AND id < ? AND topic_id = ?"
    )
    lo, hi = con.execute("SELECT min(id), max(id) FROM messages").fetchone()
    if lo is None:
        return
    for first in range(int(lo), int(hi) + 1, ROWS):
        args = (first, first + ROWS, topic_id)
        blob, stamp_text, shortest, longest, n = con.execute(query, args).fetchone()
        if not n:
            continue
        buf = np.frombuffer(blob, dtype=np.uint8)
        if shortest == longest:  # one length: no second query
            starts = np.arange(n, dtype=np.int64) * int(shortest)
            ends = starts + int(shortest)
        else:
            (length_text,) = con.execute(lengths_query, args).fetchone()
            ends = np.cumsum(parse_ints(np.frombuffer(length_text, dtype=np.uint8), int(n)))
            starts = np.concatenate((np.zeros(1, dtype=np.int64), ends[:-1]))
        if ends[-1] != buf.shape[0]:
            raise BlocksUnusableError
        yield buf, starts, ends, stamp_text, int(n)
