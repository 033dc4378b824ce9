"""ROS 1 bags, ROS 2 bag folders (sqlite3 or mcap storage), standalone .db3 and ROS-encoded .mcap
files, through rosbags (message definitions from the file, ROS 2 Humble types otherwise).

Found by type: geometry_msgs/WrenchStamped (force); for the position, in this order (the joint
encoders are what an arm measures): impercept_msgs/EncoderCounts (counts), sensor_msgs/JointState
(angles: the three named in ``[ros] joints``, or the only three there are), then
geometry_msgs/PoseStamped or PointStamped (tip, base frame).
``[ros] force_topic`` / ``position_topic`` choose among several. Times and the force's sign as in
the MCAP reader: header.stamp where set (``[ros] time = "log"`` for log time), and a
WrenchStamped is the force on the sensor, negated unless ``[ros] force_sign = 1``.
"""

from __future__ import annotations

import functools
import sqlite3
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from mcap.reader import make_reader
from numpy.typing import NDArray
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_types_from_idl, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore
from ruamel.yaml import YAML

from impercept.errors import InputError
from impercept.read.align import streams_from_topics
from impercept.read.base import register_reader
from impercept.read.cdr_fast import decode_messages, definition_matches, fast_kind, join_blobs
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
        force_sign = float(cfg.get("force_sign", -1.0))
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
    force_data: tuple[Sequence[int], Sequence[Sequence[float]]],
    pos: str,
    pos_data: tuple[Sequence[int], Sequence[Sequence[float]]],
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


class _Generic(Exception):
    """The fast path cannot decode this file exactly; rosbags' deserialiser will."""


_FETCH = 65536
"""Rows fetched from sqlite3 at a time: the blobs of one fetch are decoded together."""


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
    except _Generic:
        return None


def _storage(path: Path) -> tuple[str, list[Path], set[str] | None] | None:
    """("sqlite3" or "mcap", the storage files, the topics metadata.yaml lists (None: all in the
    file)) of an uncompressed ROS 2 bag folder or standalone file."""
    if path.is_file():
        kind = {".db3": "sqlite3", ".mcap": "mcap"}.get(path.suffix.lower())
        return (kind, [path], None) if kind else None
    try:
        meta = YAML(typ="safe").load((path / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
        storage = str(meta.get("storage_identifier", ""))
        files = [path / str(f) for f in meta["relative_file_paths"]]
        compressed = bool(meta.get("compression_mode") or meta.get("compression_format"))
        listed = {str(t["topic_metadata"]["name"]) for t in meta.get("topics_with_message_count") or []}
    except Exception:  # let rosbags say what is wrong with it
        return None
    if compressed or storage not in {"sqlite3", "mcap"} or not files or not all(f.is_file() for f in files):
        return None
    return storage, files, listed


def _check(
    types: Mapping[str, str], topic: str, role: str, cfg: Mapping[str, Any], defs: Any, full: str
) -> int:
    """The cdr_fast layout for ``topic``, or _Generic where the fast path does not apply."""
    kind = fast_kind(types[topic], field_path(types[topic], cfg, role), cfg.get("joints"))
    if kind is None:
        raise _Generic
    if defs is not None and not definition_matches(full, defs, typestore().fielddefs):
        raise _Generic
    return kind


def _parse_definition(encoding: str, text: str, full: str) -> Any:
    """rosbags field definitions from a ROS 2 message definition; None where the file has none
    (rosbags then uses its own); _Generic where it is in a form not checked here."""
    if not text.strip():
        return None
    try:
        if encoding == "ros2msg":
            return get_types_from_msg(text, full)
        if encoding == "ros2idl":
            return get_types_from_idl(text)
    except Exception:
        raise _Generic from None
    raise _Generic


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
        raise _Generic  # rosbags decodes it, or says what is wrong with the message
    return head, values


def _fast_sqlite(path: Path, files: list[Path], listed: set[str] | None, cfg: Mapping[str, Any]) -> Streams:
    time_source = str(cfg.get("time", "header"))
    conns = []
    for f in files:
        con = sqlite3.connect(f"file:{f}?mode=ro&immutable=1", uri=True)
        conns.append(con)
    try:
        tables = [
            {r[0] for r in c.execute("SELECT name FROM sqlite_master WHERE type='table'")} for c in conns
        ]
        if not all({"topics", "messages"} <= t for t in tables):
            raise _Generic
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
        found = ", ".join(f"{t} ({ty})" for t, ty in sorted(types.items())) or "none"
        force = _choose(path, types, cfg.get("force_topic"), FORCE_TYPES, "force", found)
        pos = _choose(path, types, cfg.get("position_topic"), JOINT_TYPES + POSITION_TYPES, "position", found)
        data = {}
        for topic, role in ((force, "force"), (pos, "position")):
            if formats[topic] != "cdr":
                raise _Generic
            defs = None
            if "message_definitions" in tables[0]:
                row = (
                    conns[0]
                    .execute(
                        "SELECT encoding, encoded_message_definition FROM message_definitions "
                        "WHERE topic_type = ?",
                        (full[topic],),
                    )
                    .fetchone()
                )
                if row is not None:
                    defs = _parse_definition(str(row[0]), str(row[1]), full[topic])
            kind = _check(types, topic, role, cfg, defs, full[topic])
            stamps: list[NDArray[np.int64]] = []
            values: list[NDArray[np.float64]] = []
            for c, tid in zip(conns, ids, strict=True):
                if topic not in tid:
                    continue
                cur = c.execute(
                    "SELECT timestamp, data FROM messages WHERE topic_id = ? ORDER BY timestamp",
                    (tid[topic],),
                )
                while rows := cur.fetchmany(_FETCH):
                    log_ns = np.fromiter((r[0] for r in rows), dtype=np.int64, count=len(rows))
                    buf, start, end = join_blobs([r[1] for r in rows])
                    del rows
                    head, vals = _cdr(buf, start, end, kind)
                    stamps.append(_stamps(head, log_ns, time_source))
                    values.append(vals)
            data[topic] = _joined(stamps, values)
    except sqlite3.Error:
        raise _Generic from None
    finally:
        for c in conns:
            c.close()
    return _streams(path, cfg, force, data[force], pos, data[pos], types[pos])


def _joined(
    stamps: list[NDArray[np.int64]], values: list[NDArray[np.float64]]
) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
    if not stamps:
        return np.zeros(0, dtype=np.int64), np.zeros((0, 3), dtype=np.float64)
    return np.concatenate(stamps), np.concatenate(values)


def _fast_mcap(path: Path, files: list[Path], cfg: Mapping[str, Any]) -> Streams:
    if len(files) != 1:
        raise _Generic
    (file,) = files
    time_source = str(cfg.get("time", "header"))
    try:
        with file.open("rb") as fh:
            summary = make_reader(fh).get_summary()
    except Exception:
        raise _Generic from None
    if summary is None:
        raise _Generic
    types: dict[str, str] = {}
    schema_of: dict[str, Any] = {}
    for ch in summary.channels.values():
        schema = summary.schemas.get(ch.schema_id)
        types[ch.topic] = ros_type(schema.name) if schema else ""
        schema_of[ch.topic] = (schema, ch.message_encoding)
    found = ", ".join(f"{t} ({ty})" for t, ty in sorted(types.items())) or "none"
    force = _choose(path, types, cfg.get("force_topic"), FORCE_TYPES, "force", found)
    pos = _choose(path, types, cfg.get("position_topic"), JOINT_TYPES + POSITION_TYPES, "position", found)
    kinds = {}
    for topic, role in ((force, "force"), (pos, "position")):
        schema, encoding = schema_of[topic]
        if encoding != "cdr" or schema is None:
            raise _Generic
        full = schema.name if "/msg/" in schema.name else schema.name.replace("/", "/msg/", 1)
        defs = _parse_definition(schema.encoding, schema.data.decode(errors="replace"), full)
        kinds[topic] = _check(types, topic, role, cfg, defs, full)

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

    result = scan(file, decoder_for)
    if result.damage is not None:
        raise _Generic  # rosbags says where
    data = {}
    for topic in (force, pos):
        stamps, values = result.by_topic(topic).arrays()
        data[topic] = (stamps, values)
    return _streams(path, cfg, force, data[force], pos, data[pos], types[pos])


register_reader(RosbagReader())
