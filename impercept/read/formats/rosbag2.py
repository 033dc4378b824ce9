"""ROS 2 bag folders (sqlite3 or mcap storage), standalone .db3 files and MCAP files whose
channels are ROS 2 CDR, through rosbags (message definitions from the file, ROS 2 Humble types
otherwise).

Found by type: geometry_msgs/WrenchStamped (force); for the position, in this order (the joint
encoders are what an arm measures): impercept_msgs/EncoderCounts (counts), sensor_msgs/JointState
(angles: the three named in ``[ros] joints``, or the only three there are), then
geometry_msgs/PoseStamped or PointStamped (tip, base frame).
``[ros] force_topic`` / ``position_topic`` choose among several (an MCAP file without a [ros]
table uses its [mcap] table). Times: header.stamp where set (``[ros] time = "log"`` for log
time); a WrenchStamped is the force on the sensor, negated unless ``[ros] force_sign = 1``.

Two paths, the same numbers bit for bit: ``read_fast`` takes ROS 2 CDR in sqlite3 (uncompressed;
SQLite hands the blobs of a block of rows over as one buffer) or MCAP storage (mcap_scan), where
the two chosen topics are of types cdr_fast knows, at their usual fields, with the standard
definitions, and decodes them in bulk, no Python object per message; ``read_generic`` decodes
every message through rosbags (compressed bags, other types or fields, named joints, and
whatever the fast path declines, damaged files included).
"""

from __future__ import annotations

import sqlite3
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray
from ruamel.yaml import YAML

from impercept.errors import InputError
from impercept.read.base import StreamInfo
from impercept.read.buffers import StampedValues
from impercept.read.mcap_container import channel_encodings, is_mcap, table_for
from impercept.read.ros.config import TopicConfig
from impercept.read.ros.fast import (
    NeedsGenericError,
    decode_all,
    layout_for,
    parse_definition,
)
from impercept.read.ros.frames import read_with_frames
from impercept.read.ros.generic import list_streams, read_generic
from impercept.read.ros.mcap_bulk import read_mcap_bulk
from impercept.read.ros.sqlite_blocks import BlocksUnusableError, parse_ints, row_blocks
from impercept.read.ros.topics import choose_topic, ros_streams, stamps_where_set
from impercept.read.ros.types import ros_type, typestore
from impercept.records import Streams

__all__ = ["READER", "Rosbag2Reader", "read_fast"]


class Rosbag2Reader:
    """ROS 2 bags: folders with metadata.yaml, .db3 files, and CDR-encoded .mcap files."""

    name = "rosbag2"

    def can_read(self, path: Path) -> bool:
        if path.is_dir():
            return (path / "metadata.yaml").is_file()
        if not path.is_file():
            return False
        if path.suffix.lower() == ".db3":
            return True
        if not is_mcap(path):
            return False
        enc = channel_encodings(path)
        return "json" not in enc and "ros1" not in enc and "cdr" in enc

    def check_config(self, config: Mapping[str, Any]) -> None:
        TopicConfig.from_table("ros", config.get("ros"))

    def read(self, path: Path, config: Mapping[str, Any]) -> Streams:
        cfg = TopicConfig.from_table(*table_for(path, config)).with_limits(config)
        check_container(path)
        framed = read_with_frames(path, cfg)  # tf, several candidates, frames that differ
        if framed is not None:
            return framed
        fast = read_fast(path, cfg)
        if fast is not None:
            return fast
        return read_generic(path, cfg)

    def read_generic(self, path: Path, cfg: TopicConfig | TopicConfig) -> Streams:
        """Every message decoded by rosbags (``cfg``: the [ros] table)."""
        return read_generic(path, TopicConfig.from_table("ros", cfg))

    def streams(self, path: Path) -> tuple[StreamInfo, ...]:
        return list_streams(path, "cdr")


def read_fast(path: Path, cfg: TopicConfig | TopicConfig) -> Streams | None:
    """The streams through the bulk decoder (cdr_fast) where the file allows: ROS 2 CDR in sqlite3
    (uncompressed) or MCAP storage, the two chosen topics of types and fields the kernel knows,
    with the standard definitions; None otherwise (and where a message does not decode), for the
    generic path. The numbers are those rosbags' deserialiser gives, bit for bit. ``cfg``: the
    [ros] table."""
    cfg = TopicConfig.from_table("ros", cfg) if not isinstance(cfg, TopicConfig) else cfg
    where = _storage(path)
    if where is None:
        return None
    storage, files, listed = where
    try:
        if storage == "mcap":
            return _fast_mcap(path, files, cfg)
        return _fast_sqlite(path, files, listed, cfg)
    except NeedsGenericError:
        return None


def check_container(path: Path) -> None:
    """Refuse, in one line, a bag folder whose metadata.yaml is empty or not a bag's, and a
    sqlite3 storage file that fails SQLite's own integrity check (a damaged page: rows may be
    missing without any error on reading)."""
    if path.is_dir():
        meta_path = path / "metadata.yaml"
        try:
            text = meta_path.read_text(encoding="utf-8")
            meta = YAML(typ="safe").load(text)
        except OSError as exc:
            raise InputError(f"{meta_path}: cannot read: {exc.strerror}") from None
        except Exception as exc:  # ruamel's parse errors
            mark = getattr(exc, "problem_mark", None)
            where = f"line {mark.line + 1}: " if mark is not None else ""
            problem = getattr(exc, "problem", None) or str(exc).strip().splitlines()[0]
            raise InputError(f"{meta_path}: not valid YAML ({where}{problem})") from None
        if not isinstance(meta, dict) or not isinstance(meta.get("rosbag2_bagfile_information"), dict):
            what = (
                "empty" if not text.strip() else "not a ROS 2 bag's metadata (no rosbag2_bagfile_information)"
            )
            raise InputError(
                f"{meta_path}: {what}; it lists the bag's storage files and topics: restore it, or "
                f"recreate it with `ros2 bag reindex {path}`"
            )
        databases = sorted(path.glob("*.db3"))
    else:
        databases = [path] if path.suffix.lower() == ".db3" else []
    for db in databases:
        _integrity(db)


def _integrity(db: Path) -> None:
    """SQLite's quick_check of one storage file (every page read and checked, as SQLite does)."""
    try:
        con = sqlite3.connect(f"file:{db}?mode=ro&immutable=1", uri=True)
    except sqlite3.Error as exc:
        raise InputError(f"{db}: cannot open it as an SQLite database ({exc})") from None
    try:
        rows = con.execute("PRAGMA quick_check").fetchall()
    except sqlite3.DatabaseError as exc:
        rows = [(str(exc),)]
    finally:
        con.close()
    if rows != [("ok",)]:
        first = " ".join(str(rows[0][0]).replace("*** in database main ***", "").split())
        if first == "file is not a database":
            raise InputError(f"{db}: not an SQLite database, as a ROS 2 bag's .db3 file is")
        raise InputError(
            f"{db}: the database is damaged (SQLite's integrity check: {first}); rows may be missing, "
            f"so it is not read: recover what is left with `sqlite3 {db.name} .recover`, or re-record"
        )


def _storage(path: Path) -> tuple[str, list[Path], dict[str, int] | None] | None:
    """("sqlite3" or "mcap", the storage files, the topics metadata.yaml lists with their message
    counts (None: all in the file)) of an uncompressed ROS 2 bag folder or standalone file."""
    if path.is_file():
        kind = {".db3": "sqlite3", ".mcap": "mcap"}.get(path.suffix.lower())
        return (kind, [path], None) if kind else None
    try:
        meta = YAML(typ="safe").load((path / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
        storage = str(meta.get("storage_identifier", ""))
        files = [path / str(f) for f in meta["relative_file_paths"]]
        compressed = bool(meta.get("compression_mode") or meta.get("compression_format"))
        listed = {
            str(t["topic_metadata"]["name"]): int(t.get("message_count", 0))
            for t in meta.get("topics_with_message_count") or []
        }
    except Exception:  # let rosbags say what is wrong with it
        return None
    if compressed or storage not in {"sqlite3", "mcap"} or not files or not all(f.is_file() for f in files):
        return None
    return storage, files, listed


def _fast_sqlite(path: Path, files: list[Path], listed: dict[str, int] | None, cfg: TopicConfig) -> Streams:
    time_source = cfg.time
    conns = [sqlite3.connect(f"file:{f}?mode=ro&immutable=1", uri=True) for f in files]
    try:
        tables = [
            {r[0] for r in c.execute("SELECT name FROM sqlite_master WHERE type='table'")} for c in conns
        ]
        if not all({"topics", "messages"} <= t for t in tables):
            raise NeedsGenericError
        if any(c.execute("PRAGMA encoding").fetchone()[0] != "UTF-8" for c in conns):
            raise NeedsGenericError  # group_concat would convert the blobs
        ids, types, full, formats = _sqlite_topics(conns, listed)
        force = choose_topic(path, types, cfg, "force")
        pos = choose_topic(path, types, cfg, "position")
        data = {}
        for topic, role in ((force, "force"), (pos, "position")):
            if formats[topic] != "cdr":
                raise NeedsGenericError
            defs = _sqlite_definition(conns[0], tables[0], full[topic])
            kind = layout_for(types[topic], role, cfg, defs, full[topic])
            hint = (listed or {}).get(topic, 0) if len(conns) == 1 else 0
            parts = [
                _sqlite_messages(c, tid[topic], kind, time_source, hint)
                for c, tid in zip(conns, ids, strict=True)
                if topic in tid
            ]
            data[topic] = _joined([p[0] for p in parts], [p[1] for p in parts])
    except sqlite3.Error:
        raise NeedsGenericError from None
    finally:
        for c in conns:
            c.close()
    return ros_streams(path, cfg, force, data[force], pos, data[pos], types[pos])


def _sqlite_topics(
    conns: list[sqlite3.Connection], listed: dict[str, int] | None
) -> tuple[list[dict[str, int]], dict[str, str], dict[str, str], dict[str, str]]:
    """Per file topic name -> id; and per topic its ROS type, full type name and serialisation."""
    ids: list[dict[str, int]] = []
    types: dict[str, str] = {}
    full: dict[str, str] = {}
    formats: dict[str, str] = {}
    for c in conns:
        rows = c.execute("SELECT id, name, type, serialization_format FROM topics").fetchall()
        ids.append({str(name): int(tid) for tid, name, _ty, _fmt in rows})
        for _tid, name, ty, fmt in rows:
            if listed is not None and name not in listed:
                continue  # as rosbags: the bag's topics are those metadata.yaml lists
            types[str(name)], full[str(name)], formats[str(name)] = ros_type(str(ty)), str(ty), str(fmt)
    return ids, types, full, formats


def _sqlite_definition(con: sqlite3.Connection, tables: set[str], full: str) -> Any:
    """The field definitions of ``full`` stored in the bag (schema 4+), or None."""
    if "message_definitions" not in tables:
        return None
    row = con.execute(
        "SELECT encoding, encoded_message_definition FROM message_definitions WHERE topic_type = ?", (full,)
    ).fetchone()
    return None if row is None else parse_definition(str(row[0]), str(row[1]), full)


def _sqlite_messages(
    con: sqlite3.Connection, topic_id: int, kind: int, time_source: str, expected: int
) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
    """Stamps (N,) [ns] and values (N, 3) of one topic, as the generic path has them, decoded
    block by block: SQLite concatenates each block's blobs (group_concat, in row order) so that
    no Python object is made per message.

    Where every header stamp is set and they rise strictly in row order, that order is the one
    the stamps sort into whatever the log times, and the log times are not fetched at all;
    otherwise the topic is read again with them, and taken in ``ORDER BY timestamp`` order (ties
    in row order) as rosbags does."""
    if time_source == "header":
        fast = _sqlite_blocks(con, topic_id, kind, None, expected)
        if fast is not None:
            return fast
    got = _sqlite_blocks(con, topic_id, kind, time_source, expected)
    assert got is not None
    return got


def _sqlite_blocks(
    con: sqlite3.Connection, topic_id: int, kind: int, time_source: str | None, expected: int
) -> tuple[NDArray[np.int64], NDArray[np.float64]] | None:
    """One topic block by block; ``time_source`` None: header stamps only (None where they are
    not all set and strictly rising), else with the log times (stamps as ``_stamps`` chooses)."""
    out = StampedValues(expected)
    last = 0
    try:
        for buf, start, end, stamp_text, n in row_blocks(con, topic_id, log_times=time_source is not None):
            head, vals = decode_all(buf, start, end, kind)
            if time_source is None:
                if not (head[0] > last and np.all(head[1:] > head[:-1])):
                    return None  # a stamp unset (0) or not rising: the log times are needed
                last = int(head[-1])
                out.append(head, vals)
                continue
            log_ns = parse_ints(np.frombuffer(stamp_text or b"", dtype=np.uint8), n)
            if np.any(log_ns[1:] < log_ns[:-1]) or (out.n and log_ns[0] < last):
                raise NeedsGenericError  # not in time order: rosbags sorts them by log time
            last = int(log_ns[-1])
            out.append(stamps_where_set(head, log_ns, time_source), vals)
    except BlocksUnusableError:  # the lengths do not add up: rosbags reads it
        raise NeedsGenericError from None
    return out.arrays()


def _joined(
    stamps: list[NDArray[np.int64]], values: list[NDArray[np.float64]]
) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
    if not stamps:
        return np.zeros(0, dtype=np.int64), np.zeros((0, 3), dtype=np.float64)
    if len(stamps) == 1:
        return stamps[0], values[0]
    return np.concatenate(stamps), np.concatenate(values)


def _fast_mcap(path: Path, files: list[Path], cfg: TopicConfig) -> Streams:
    if len(files) != 1:
        raise NeedsGenericError
    return read_mcap_bulk(files[0], cfg, encoding="cdr", reference=typestore(), reader="rosbag", source=path)


READER = Rosbag2Reader()
