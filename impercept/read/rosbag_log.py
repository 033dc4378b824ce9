"""ROS 1 bags, ROS 2 bag folders (sqlite3 or mcap storage), standalone .db3 and ROS-encoded .mcap
files, through rosbags (message definitions from the file, ROS 2 Humble types otherwise).

Found by type: geometry_msgs/WrenchStamped (force); for the position, in this order (the joint
encoders are what an arm measures): impercept_msgs/EncoderCounts (counts), sensor_msgs/JointState
(angles: the three named in ``[ros] joints``, or the only three there are), then
geometry_msgs/PoseStamped or PointStamped (tip, base frame).
``[ros] force_topic`` / ``position_topic`` choose among several. Times and the force's sign as in
the MCAP reader: header.stamp where set (``[ros] time = "log"`` for log time), and a
WrenchStamped is the force on the sensor, negated unless ``[ros] force_sign = 1``.

Two paths, the same numbers bit for bit: ``read_fast`` takes ROS 2 CDR in sqlite3 (uncompressed;
SQLite hands the blobs of a block of rows over as one buffer) or MCAP storage (mcap_scan), where
the two chosen topics are of types cdr_fast knows, at their usual fields, with the standard
definitions, and decodes them in bulk, no Python object per message; ``read_generic`` decodes
every message through rosbags (ROS 1 bags, compressed bags, other types or fields, named
joints, and whatever the fast path declines, damaged files included).
"""

from __future__ import annotations

import functools
import sqlite3
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numba
import numpy as np
from mcap.reader import make_reader
from numpy.typing import NDArray
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_types_from_idl, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore
from ruamel.yaml import YAML

from impercept.errors import InputError
from impercept.read.align import StampedData, streams_from_topics
from impercept.read.base import register_reader
from impercept.read.buffers import StampedValues
from impercept.read.cdr_fast import decode_messages, definition_matches, fast_kind
from impercept.read.conventions import force_frame
from impercept.read.mcap_scan import ChannelScan, Decoder, scan
from impercept.read.records import Streams
from impercept.read.ros_json import FORCE_TYPES, POSITION_TYPES, VALUE_PATHS, field_path, ros_type

__all__ = ["ENCODER_COUNTS_MSG", "JOINT_TYPES", "RosbagReader", "attr_path", "message_stamp_ns", "typestore"]

JOINT_TYPES = ("impercept_msgs/EncoderCounts", "sensor_msgs/JointState")
ENCODER_COUNTS_MSG = """\
# Encoder counts of the arm's joints, as read from the quadrature decoders.
std_msgs/Header header
int64[] counts
"""


@functools.cache
def typestore() -> Typestore:
    """ROS 2 Humble's types plus impercept_msgs/msg/EncoderCounts (for files without definitions)."""
    store = get_typestore(Stores.ROS2_HUMBLE)
    store.register(get_types_from_msg(ENCODER_COUNTS_MSG, "impercept_msgs/msg/EncoderCounts"))
    return store


def attr_path(msg: Any, path: Sequence[str]) -> Any:
    """msg.a.b... for path ("a", "b", ...) of a decoded ROS message."""
    for key in path:
        msg = getattr(msg, key)
    return msg


def message_stamp_ns(msg: Any) -> int | None:
    """header.stamp of a decoded ROS 1 or ROS 2 message in ns; None when absent or zero."""
    try:
        st = msg.header.stamp
    except AttributeError:
        return None
    ns = int(st.sec) * 1_000_000_000 + int(getattr(st, "nanosec", getattr(st, "nsec", 0)))
    return ns or None


class RosbagReader:
    """Everything rosbags opens: .bag, ROS 2 bag folders, .db3, and ROS-encoded .mcap."""

    name = "rosbag"

    def can_read(self, path: Path) -> bool:
        if path.is_dir():
            return (path / "metadata.yaml").is_file()
        return path.is_file() and path.suffix.lower() in {".bag", ".db3"}

    def read(self, path: Path, config: Mapping[str, Any]) -> Streams:
        cfg = dict(config.get("ros", {}))
        fast = read_fast(path, cfg)
        if fast is not None:
            return fast
        return self.read_generic(path, cfg)

    def read_generic(self, path: Path, cfg: Mapping[str, Any]) -> Streams:
        """Every message decoded by rosbags into a Python object: any type, any field."""
        time_source = str(cfg.get("time", "header"))
        store = typestore()
        try:
            with AnyReader([path], default_typestore=store) as reader:
                conns = {c.topic: c for c in reader.connections}
                types = {t: ros_type(c.msgtype) for t, c in conns.items()}
                found = ", ".join(f"{t} ({ty})" for t, ty in sorted(types.items())) or "none"
                force = _choose(path, types, cfg.get("force_topic"), FORCE_TYPES, "force", found)
                pos = _choose(
                    path, types, cfg.get("position_topic"), JOINT_TYPES + POSITION_TYPES, "position", found
                )
                data: dict[str, tuple[list[int], list[Sequence[float]]]] = {force: ([], []), pos: ([], [])}
                joint_names = cfg.get("joints")
                for con, log_ns, raw in reader.messages(connections=[conns[force], conns[pos]]):
                    stamps, values = data[con.topic]
                    msg = reader.deserialize(raw, con.msgtype)
                    kind = types[con.topic]
                    role = "force" if con.topic == force else "position"
                    values.append(
                        _value(
                            path,
                            con.topic,
                            len(values) + 1,
                            kind,
                            msg,
                            joint_names,
                            field_path(kind, cfg, role),
                        )
                    )
                    head = message_stamp_ns(msg) if time_source == "header" else None
                    stamps.append(head if head is not None else log_ns)
        except InputError:
            raise
        except Exception as exc:  # rosbags raises many kinds; each is a file it cannot read
            raise InputError(f"{path}: cannot read it as a ROS bag: {exc}") from None
        return _streams(path, cfg, force, data[force], pos, data[pos], types[pos])


def _streams(
    path: Path,
    cfg: Mapping[str, Any],
    force: str,
    force_data: StampedData,
    pos: str,
    pos_data: StampedData,
    pos_type: str,
) -> Streams:
    time_source = str(cfg.get("time", "header"))
    q_unit = {"sensor_msgs/JointState": "rad", "impercept_msgs/EncoderCounts": "counts"}.get(pos_type, "")
    return streams_from_topics(
        path,
        force,
        force_data,
        pos,
        pos_data,
        force_sign=float(cfg.get("force_sign", -1.0)),
        q_unit=q_unit,
        force_frame=force_frame(cfg, joints=bool(q_unit), path=path),
        in_place=True,  # the arrays are this reader's own
        details={
            "reader": RosbagReader.name,
            "force_topic": force,
            "position_topic": pos,
            "position_type": pos_type,
            "time": "header.stamp (log time where unset)" if time_source == "header" else "log time",
        },
    )


def _choose(
    path: Path, types: Mapping[str, str], wanted: Any, kinds: tuple[str, ...], what: str, found: str
) -> str:
    if wanted is not None:
        if wanted not in types:
            raise InputError(f"{path}: no topic {wanted!r} (config [ros] {what}_topic); topics: {found}")
        if types[wanted] not in kinds:
            raise InputError(f"{path}: topic {wanted!r} is {types[wanted]}, not {' or '.join(kinds)}")
        return str(wanted)
    hits = [t for kind in kinds for t, ty in sorted(types.items()) if ty == kind]
    if not hits:
        raise InputError(
            f"{path}: no {what} topic of type {' or '.join(kinds)}; topics: {found}; "
            f"name one with [ros] {what}_topic in the config"
        )
    return hits[0]


def _value(
    path: Path, topic: str, index: int, kind: str, msg: Any, joint_names: Any, where: tuple[str, ...]
) -> Sequence[float]:
    if kind in VALUE_PATHS:
        try:
            vec = attr_path(msg, where)
            return (float(vec.x), float(vec.y), float(vec.z))
        except AttributeError as exc:
            raise InputError(
                f"{path}: topic {topic!r}, message {index}: no field {'.'.join(where)} ({exc})"
            ) from None
    if kind == "impercept_msgs/EncoderCounts":
        counts = [float(c) for c in msg.counts]
        if len(counts) != 3:
            raise InputError(
                f"{path}: topic {topic!r}, message {index}: {len(counts)} encoder counts, need 3"
            )
        return counts
    names = list(msg.name)
    pos = np.asarray(msg.position, dtype=np.float64)
    if joint_names is not None:
        missing = [j for j in joint_names if j not in names]
        if missing:
            raise InputError(
                f"{path}: topic {topic!r}, message {index}: no joint {missing[0]!r}; joints: {names}"
            )
        return [float(pos[names.index(j)]) for j in joint_names]
    if pos.shape[0] != 3:
        raise InputError(
            f"{path}: topic {topic!r} has {pos.shape[0]} joints ({', '.join(names)}); name the arm's three "
            "with [ros] joints = [...] in the config"
        )
    angles: list[float] = pos.tolist()
    return angles


class _NeedsGenericError(Exception):
    """The fast path cannot decode this file exactly; rosbags' deserialiser will."""


def read_fast(path: Path, cfg: Mapping[str, Any]) -> Streams | None:
    """The streams through the bulk decoder (cdr_fast) where the file allows: ROS 2 CDR in sqlite3
    (uncompressed) or MCAP storage, the two chosen topics of types and fields the kernel knows,
    with the standard definitions; None otherwise (and where a message does not decode), for the
    generic path. The numbers are those rosbags' deserialiser gives, bit for bit."""
    where = _storage(path)
    if where is None:
        return None
    storage, files, listed = where
    try:
        if storage == "mcap":
            return _fast_mcap(path, files, cfg)
        return _fast_sqlite(path, files, listed, cfg)
    except _NeedsGenericError:
        return None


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


def _check(
    types: Mapping[str, str], topic: str, role: str, cfg: Mapping[str, Any], defs: Any, full: str
) -> int:
    """The cdr_fast layout for ``topic``, or _NeedsGenericError where the fast path does not apply."""
    kind = fast_kind(types[topic], field_path(types[topic], cfg, role), cfg.get("joints"))
    if kind is None:
        raise _NeedsGenericError
    if defs is not None and not definition_matches(full, defs, typestore().fielddefs):
        raise _NeedsGenericError
    return kind


def _parse_definition(encoding: str, text: str, full: str) -> Any:
    """rosbags field definitions from a ROS 2 message definition; None where the file has none
    (rosbags then uses its own); _NeedsGenericError where it is in a form not checked here."""
    if not text.strip():
        return None
    try:
        if encoding == "ros2msg":
            return get_types_from_msg(text, full)
        if encoding == "ros2idl":
            return get_types_from_idl(text)
    except Exception:
        raise _NeedsGenericError from None
    raise _NeedsGenericError


def _stamps(head: NDArray[np.int64], log_ns: NDArray[np.int64], time_source: str) -> NDArray[np.int64]:
    """header.stamp (N,) [ns] where set (non-zero) and ``time_source`` is "header", else log time."""
    if time_source != "header":
        return log_ns
    return np.where(head != 0, head, log_ns)


def _cdr(
    buf: NDArray[np.uint8], start: NDArray[np.int64], end: NDArray[np.int64], kind: int
) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
    head, values, ok = decode_messages(buf, start, end, kind)
    if not ok.all():
        raise _NeedsGenericError  # rosbags decodes it, or says what is wrong with the message
    return head, values


def _fast_sqlite(
    path: Path, files: list[Path], listed: dict[str, int] | None, cfg: Mapping[str, Any]
) -> Streams:
    time_source = str(cfg.get("time", "header"))
    conns = [sqlite3.connect(f"file:{f}?mode=ro&immutable=1", uri=True) for f in files]
    try:
        tables = [
            {r[0] for r in c.execute("SELECT name FROM sqlite_master WHERE type='table'")} for c in conns
        ]
        if not all({"topics", "messages"} <= t for t in tables):
            raise _NeedsGenericError
        if any(c.execute("PRAGMA encoding").fetchone()[0] != "UTF-8" for c in conns):
            raise _NeedsGenericError  # group_concat would convert the blobs
        ids, types, full, formats = _sqlite_topics(conns, listed)
        found = ", ".join(f"{t} ({ty})" for t, ty in sorted(types.items())) or "none"
        force = _choose(path, types, cfg.get("force_topic"), FORCE_TYPES, "force", found)
        pos = _choose(path, types, cfg.get("position_topic"), JOINT_TYPES + POSITION_TYPES, "position", found)
        data = {}
        for topic, role in ((force, "force"), (pos, "position")):
            if formats[topic] != "cdr":
                raise _NeedsGenericError
            defs = _sqlite_definition(conns[0], tables[0], full[topic])
            kind = _check(types, topic, role, cfg, defs, full[topic])
            hint = (listed or {}).get(topic, 0) if len(conns) == 1 else 0
            parts = [
                _sqlite_messages(c, tid[topic], kind, time_source, hint)
                for c, tid in zip(conns, ids, strict=True)
                if topic in tid
            ]
            data[topic] = _joined([p[0] for p in parts], [p[1] for p in parts])
    except sqlite3.Error:
        raise _NeedsGenericError from None
    finally:
        for c in conns:
            c.close()
    return _streams(path, cfg, force, data[force], pos, data[pos], types[pos])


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
    return None if row is None else _parse_definition(str(row[0]), str(row[1]), full)


_BLOCK = 1 << 18
"""Message ids per query: one query hands over the blobs of up to this many rows as one buffer."""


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
    lo, hi = con.execute("SELECT min(id), max(id) FROM messages").fetchone()
    out = StampedValues(expected)
    if lo is None:
        return out.arrays()
    stamps_sql = "CAST(group_concat(timestamp, ',') AS BLOB)" if time_source is not None else "NULL"
    query = (
        f"SELECT CAST(group_concat(data, '') AS BLOB), {stamps_sql}, min(length(data)), max(length(data)), "
        "count(*) FROM messages WHERE id >= ? AND id < ? AND topic_id = ?"
    )
    lengths_query = (
        "SELECT CAST(group_concat(length(data), ',') AS BLOB) FROM messages "
        "WHERE id >= ? AND id < ? AND topic_id = ?"
    )
    last = 0
    for first in range(int(lo), int(hi) + 1, _BLOCK):
        args = (first, first + _BLOCK, topic_id)
        blob, stamp_text, shortest, longest, n = con.execute(query, args).fetchone()
        if not n:
            continue
        buf = np.frombuffer(blob, dtype=np.uint8)
        if shortest == longest:
            start = np.arange(n, dtype=np.int64) * int(shortest)
            end = start + int(shortest)
        else:
            (length_text,) = con.execute(lengths_query, args).fetchone()
            end = np.cumsum(_parse_ints(np.frombuffer(length_text, dtype=np.uint8), int(n)))
            start = np.concatenate(([0], end[:-1]))
        if end[-1] != buf.shape[0]:
            raise _NeedsGenericError
        head, vals = _cdr(buf, start, end, kind)
        if time_source is None:
            if not (head[0] > last and np.all(head[1:] > head[:-1])):
                return None  # a stamp unset (0) or not rising: the log times are needed
            last = int(head[-1])
            out.append(head, vals)
            continue
        log_ns = _parse_ints(np.frombuffer(stamp_text, dtype=np.uint8), int(n))
        if np.any(log_ns[1:] < log_ns[:-1]) or (out.n and log_ns[0] < last):
            raise _NeedsGenericError  # not in time order: rosbags sorts them by log time
        last = int(log_ns[-1])
        out.append(_stamps(head, log_ns, time_source), vals)
    return out.arrays()


@numba.njit(cache=True, nogil=True)
def _parse_ints(text: NDArray[np.uint8], n: int) -> NDArray[np.int64]:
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


def _joined(
    stamps: list[NDArray[np.int64]], values: list[NDArray[np.float64]]
) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
    if not stamps:
        return np.zeros(0, dtype=np.int64), np.zeros((0, 3), dtype=np.float64)
    if len(stamps) == 1:
        return stamps[0], values[0]
    return np.concatenate(stamps), np.concatenate(values)


def _mcap_kind(
    types: Mapping[str, str], topic: str, role: str, cfg: Mapping[str, Any], schema: Any, encoding: str
) -> int:
    """The cdr_fast layout of an MCAP channel (its schema checked), or _NeedsGenericError."""
    if encoding != "cdr" or schema is None:
        raise _NeedsGenericError
    full = schema.name if "/msg/" in schema.name else schema.name.replace("/", "/msg/", 1)
    defs = _parse_definition(schema.encoding, schema.data.decode(errors="replace"), full)
    return _check(types, topic, role, cfg, defs, full)


def _fast_mcap(path: Path, files: list[Path], cfg: Mapping[str, Any]) -> Streams:
    if len(files) != 1:
        raise _NeedsGenericError
    (file,) = files
    time_source = str(cfg.get("time", "header"))
    try:
        with file.open("rb") as fh:
            summary = make_reader(fh).get_summary()
    except Exception:
        raise _NeedsGenericError from None
    if summary is None:
        raise _NeedsGenericError
    types: dict[str, str] = {}
    schema_of: dict[str, Any] = {}
    for ch in summary.channels.values():
        schema = summary.schemas.get(ch.schema_id)
        types[ch.topic] = ros_type(schema.name) if schema else ""
        schema_of[ch.topic] = (schema, ch.message_encoding)
    found = ", ".join(f"{t} ({ty})" for t, ty in sorted(types.items())) or "none"
    force = _choose(path, types, cfg.get("force_topic"), FORCE_TYPES, "force", found)
    pos = _choose(path, types, cfg.get("position_topic"), JOINT_TYPES + POSITION_TYPES, "position", found)
    kinds = {
        topic: _mcap_kind(types, topic, role, cfg, *schema_of[topic])
        for topic, role in ((force, "force"), (pos, "position"))
    }

    def decoder_for(info: ChannelScan) -> Decoder | None:
        if info.topic not in kinds or info.encoding != "cdr":
            return None
        kind = kinds[info.topic]

        def decode(
            buf: NDArray[np.uint8],
            start: NDArray[np.int64],
            end: NDArray[np.int64],
            log_ns: NDArray[np.int64],
            _first: int,
        ) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
            head, vals = _cdr(buf, start, end, kind)
            return _stamps(head, log_ns, time_source), vals

        return decode

    counts = dict(summary.statistics.channel_message_counts) if summary.statistics else {}
    result = scan(file, decoder_for, counts)
    if result.damage is not None:
        raise _NeedsGenericError  # rosbags says where
    data = {}
    for topic in (force, pos):
        stamps, values = result.by_topic(topic).arrays()
        data[topic] = (stamps, values)
    return _streams(path, cfg, force, data[force], pos, data[pos], types[pos])


register_reader(RosbagReader())
