"""Generated damage to every log format, each case with its exact outcome.

Refused: InputError (exit 1) with one line naming the file and the place, nothing written.
Salvaged: a warning (impercept.notes) saying what happened, and what was read equal to the
intact file's reading up to the damage. Never: a value, stamp or container fault read silently,
a Python warning leaking out, or a traceback.

ROS and MCAP logs are written with the real writers (rosbags' rosbag1/rosbag2 Writer, mcap's
Writer), receipt (log) times and header stamps set separately so that the two can disagree.
Reading goes through the library (read_log, run_batch); a few CLI runs check the one-line,
no-traceback, nothing-written contract end to end.
"""

from __future__ import annotations

import csv
import dataclasses
import json
import os
import re
import shutil
import socket
import sqlite3
import struct
import warnings
from collections.abc import Callable, Iterator
from functools import cache
from pathlib import Path

import numpy as np
import pytest
from conftest import ROOT
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st
from mcap.writer import Writer as McapWriter
from numpy.typing import NDArray
from rosbags.rosbag1 import Writer as Writer1
from rosbags.rosbag2 import StoragePlugin
from rosbags.rosbag2 import Writer as Writer2
from test_cli import run

from impercept.batch import run_batch
from impercept.errors import InputError, ParameterError
from impercept.notes import warnings_of
from impercept.read import Recording, read_log
from impercept.read.ros.types import typestore
from impercept.read.ros_json import json_schema
from impercept.simulate.weighing_machine import simulate_weighing_machine

SAMPLES = ROOT / "sample_logs"
FUZZ = settings(
    max_examples=int(os.environ.get("IMPERCEPT_FUZZ_EXAMPLES", "6")),
    deadline=None,
    derandomize=True,
    database=None,
    phases=[Phase.explicit, Phase.generate],
    suppress_health_check=[HealthCheck.too_slow],
)
"""Few examples per property, the same ones every run, no shrinking (a failure shows the case
as generated): the suite stays well under a minute. IMPERCEPT_FUZZ_EXAMPLES=200 digs deeper."""

POINT, WRENCH = "/tip/point", "/ft_sensor/wrench"
FORMATS = ("csv", "json-mcap", "ros1", "ros2-sqlite", "ros2-mcap", "cdr-mcap")
N = 240
PERIOD_NS = 5_000_000  # 200 Hz
T0_NS = 1_000_000_000


# --- logs written with the real writers -------------------------------------------------


@dataclasses.dataclass
class Topic:
    """One topic's messages in receipt order: log (receipt) times, header stamps, values."""

    log_ns: NDArray[np.int64]
    head_ns: NDArray[np.int64]
    values: NDArray[np.float64]

    def copy(self) -> Topic:
        return Topic(self.log_ns.copy(), self.head_ns.copy(), self.values.copy())


@cache
def _base() -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    log = simulate_weighing_machine(0, period_s=PERIOD_NS / 1e9)
    return log.p_r_m[:N].copy(), log.f_N[:N].copy()


def intact() -> tuple[Topic, Topic]:
    """(position, force) of a 1.2 s, 200 Hz log received in stamp order."""
    p, f = _base()
    ns = T0_NS + PERIOD_NS * np.arange(N, dtype=np.int64)
    return Topic(ns.copy(), ns.copy(), p.copy()), Topic(ns.copy(), ns.copy(), f.copy())


def _ros_messages(pos: Topic, force: Topic, ros1: bool) -> Iterator[tuple[int, str, bytes]]:
    """(log time, topic, serialised message) of both topics, by log time."""
    store = typestore()
    t = store.types
    ser = store.serialize_ros1 if ros1 else store.serialize_cdr

    def header(ns: int) -> object:
        stamp = t["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=ns % 10**9)
        return t["std_msgs/msg/Header"](stamp=stamp, frame_id="base")

    vec = t["geometry_msgs/msg/Vector3"]
    out = []
    for k in range(pos.values.shape[0]):
        x, y, z = pos.values[k].tolist()
        msg = t["geometry_msgs/msg/PointStamped"](
            header=header(int(pos.head_ns[k])), point=t["geometry_msgs/msg/Point"](x=x, y=y, z=z)
        )
        out.append((int(pos.log_ns[k]), 0, k, POINT, ser(msg, "geometry_msgs/msg/PointStamped")))
    for k in range(force.values.shape[0]):
        fx, fy, fz = (-force.values[k]).tolist()  # the force on the sensor
        wrench = t["geometry_msgs/msg/Wrench"](force=vec(x=fx, y=fy, z=fz), torque=vec(x=0.0, y=0.0, z=0.0))
        msg = t["geometry_msgs/msg/WrenchStamped"](header=header(int(force.head_ns[k])), wrench=wrench)
        out.append((int(force.log_ns[k]), 1, k, WRENCH, ser(msg, "geometry_msgs/msg/WrenchStamped")))
    for log_ns, _o, _k, topic, data in sorted(out, key=lambda m: m[:3]):
        yield log_ns, topic, data


TYPES = {POINT: "geometry_msgs/msg/PointStamped", WRENCH: "geometry_msgs/msg/WrenchStamped"}


def _write_csv(path: Path, pos: Topic, force: Topic) -> None:
    lines = ["time_s,x_m,y_m,z_m,fx_N,fy_N,fz_N"]
    for k in range(pos.values.shape[0]):  # one row holds both: the force topic's stamp
        row = [(int(force.head_ns[k]) - T0_NS) / 1e9, *pos.values[k].tolist(), *force.values[k].tolist()]
        lines.append(",".join(repr(float(v)) for v in row))
    path.write_text("\n".join(lines) + "\n")


def _json_body(topic: str, ns: int, v: list[float]) -> bytes:
    header = {"stamp": {"sec": ns // 10**9, "nanosec": ns % 10**9}, "frame_id": "base"}
    if topic == POINT:
        return json.dumps({"header": header, "point": dict(zip("xyz", v, strict=True))}).encode()
    on_sensor = {a: -x for a, x in zip("xyz", v, strict=True)}
    wrench = {"force": on_sensor, "torque": {"x": 0.0, "y": 0.0, "z": 0.0}}
    return json.dumps({"header": header, "wrench": wrench}).encode()


def _write_json_mcap(path: Path, pos: Topic, force: Topic) -> None:
    with path.open("wb") as fh:
        w = McapWriter(fh)
        w.start(profile="", library="test_fuzz")
        ids = {}
        for topic, full in TYPES.items():
            ros = full.replace("/msg/", "/")
            schema = json.dumps(json_schema(ros)).encode()
            sid = w.register_schema(name=ros, encoding="jsonschema", data=schema)
            ids[topic] = w.register_channel(topic=topic, message_encoding="json", schema_id=sid)
        msgs = [
            (int(tp.log_ns[k]), topic == WRENCH, k, topic, _json_body(topic, int(ns), tp.values[k].tolist()))
            for topic, tp in ((POINT, pos), (WRENCH, force))
            for k, ns in enumerate(tp.head_ns)
        ]
        for log_ns, _o, k, topic, data in sorted(msgs, key=lambda m: m[:3]):
            w.add_message(ids[topic], log_time=log_ns, publish_time=log_ns, data=data, sequence=k)
        w.finish()  # type: ignore[no-untyped-call]


def _write_ros2(fmt: str, path: Path, pos: Topic, force: Topic) -> Path:
    store = typestore()
    folder = path if fmt != "cdr-mcap" else path.with_name(path.name + ".bag")
    plugin = StoragePlugin.SQLITE3 if fmt == "ros2-sqlite" else StoragePlugin.MCAP
    with Writer2(folder, version=9, storage_plugin=plugin) as w2:
        conns = {tp: w2.add_connection(tp, ty, typestore=store) for tp, ty in TYPES.items()}
        for log_ns, topic, data in _ros_messages(pos, force, ros1=False):
            w2.write(conns[topic], log_ns, data)
    if fmt != "cdr-mcap":
        return folder
    (inner,) = folder.glob("*.mcap")
    inner.rename(path)
    shutil.rmtree(folder)
    return path


def write_log(fmt: str, path: Path, pos: Topic, force: Topic) -> Path:
    """The log at ``path`` (a file or a ROS 2 bag folder) in format ``fmt``; returns what to read."""
    if fmt == "csv":
        _write_csv(path, pos, force)
    elif fmt == "json-mcap":
        _write_json_mcap(path, pos, force)
    elif fmt == "ros1":
        with Writer1(path) as w1:
            conns = {tp: w1.add_connection(tp, ty, typestore=typestore()) for tp, ty in TYPES.items()}
            for log_ns, topic, data in _ros_messages(pos, force, ros1=True):
                w1.write(conns[topic], log_ns, data)
    else:
        return _write_ros2(fmt, path, pos, force)
    return path


_counter = iter(range(10**9))


def fresh(tmp: Path, fmt: str) -> Path:
    """A new path for one generated log."""
    suffix = {"csv": ".csv", "json-mcap": ".mcap", "ros1": ".bag", "cdr-mcap": ".mcap"}.get(fmt, "")
    return tmp / f"{fmt}-{next(_counter)}{suffix}"


@pytest.fixture(scope="module")
def tmp(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("fuzz")


@cache
def intact_reading(fmt: str, where: str) -> Recording:
    pos, force = intact()
    return read_log(write_log(fmt, fresh(Path(where), fmt), pos, force))


# --- outcomes ---------------------------------------------------------------------------


def outcome(path: Path) -> tuple[str, Recording | str]:
    """("refused", the one line) or ("read", the recording); a Python warning is a failure."""
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)  # numpy overflow, invalid value
        warnings.simplefilter("error", UserWarning)
        try:
            rec = read_log(path)
        except InputError as exc:
            line = str(exc)
            assert "\n" not in line and line.startswith(str(path)), line
            return "refused", line
    return "read", rec


def refused(path: Path) -> str:
    kind, got = outcome(path)
    assert kind == "refused", f"{path} was read: {got}"
    assert isinstance(got, str)
    return got


def assert_prefix(part: Recording, full: Recording) -> None:
    """What was read is the intact reading's first samples, exactly."""
    n = part.n_samples
    assert 0 < n <= full.n_samples
    np.testing.assert_array_equal(part.time_s, full.time_s[:n])
    np.testing.assert_array_equal(part.p_r_m, full.p_r_m[:n])
    np.testing.assert_array_equal(part.f_N, full.f_N[:n])


def refused_or_salvaged(path: Path, full: Recording) -> str:
    """Damage: refused in one line, or read up to it with a warning; never silently."""
    kind, got = outcome(path)
    if kind == "refused":
        assert isinstance(got, str)
        return "refused"
    assert isinstance(got, Recording)
    notes = warnings_of(got.details)
    assert notes, f"{path}: damaged, read silently ({got.n_samples} of {full.n_samples} samples)"
    assert all(str(path) in n.message for n in notes), notes
    assert_prefix(got, full)
    return "salvaged"


# --- values -----------------------------------------------------------------------------

BAD_VALUES = st.sampled_from([float("nan"), float("inf"), float("-inf"), 1e308, -1e300, 3e5])


@FUZZ
@given(
    fmt=st.sampled_from(FORMATS),
    on_force=st.booleans(),
    k=st.integers(0, N - 1),
    c=st.integers(0, 2),
    value=BAD_VALUES,
)
def test_a_non_finite_or_impossible_value_is_refused_naming_topic_and_message(
    tmp: Path, fmt: str, on_force: bool, k: int, c: int, value: float
) -> None:
    pos, force = intact()
    (force if on_force else pos).values[k, c] = value
    line = refused(write_log(fmt, fresh(tmp, fmt), pos, force))
    if fmt == "csv":
        column = (["fx_N", "fy_N", "fz_N"] if on_force else ["x_m", "y_m", "z_m"])[c]
        assert f"column {column!r}, line {k + 2}" in line, line
    else:
        assert f"topic {WRENCH if on_force else POINT!r}, message {k + 1}" in line, line
    assert ("finite" in line) if not np.isfinite(value) else ("physically possible" in line), line


def test_the_limits_are_the_configs(tmp: Path) -> None:
    """3e5 N is refused by default, read with [limits] force_N = 1e6."""
    pos, force = intact()
    force.values[50, 2] = 3e5
    for fmt in ("csv", "ros2-sqlite"):
        path = write_log(fmt, fresh(tmp, fmt), pos, force)
        assert "raise [limits] force_N" in refused(path)
        rec = read_log(path, {"limits": {"force_N": 1e6}})
        assert rec.f_N[50, 2] == 3e5
    with pytest.raises(ParameterError, match=r"\[limits\]: unknown key 'force'; keys are force_N"):
        read_log(path, {"limits": {"force": 1e6}})
    with pytest.raises(ParameterError, match=r"\[limits\] force_N = 0.0: a positive number"):
        read_log(path, {"limits": {"force_N": 0}})


# --- stamps -----------------------------------------------------------------------------


@FUZZ
@given(
    fmt=st.sampled_from(FORMATS),
    on_force=st.booleans(),
    pairs=st.sets(st.integers(1, N // 4 - 2), min_size=1, max_size=5),
)
def test_messages_received_out_of_stamp_order_are_sorted_with_a_warning(
    tmp: Path, fmt: str, on_force: bool, pairs: set[int]
) -> None:
    """Swap the receipt order of a few disjoint pairs of neighbours (stamps and values move with
    their messages): read as the intact log, with one warning counting them."""
    pos, force = intact()
    swapped = force if (on_force or fmt == "csv") else pos
    for j in pairs:
        a, b = 4 * j, 4 * j + 1
        swapped.head_ns[[a, b]] = swapped.head_ns[[b, a]]
        swapped.values[[a, b]] = swapped.values[[b, a]]
        if fmt == "csv":  # one row holds both
            pos.values[[a, b]] = pos.values[[b, a]]
    rec = read_log(write_log(fmt, fresh(tmp, fmt), pos, force))
    full = intact_reading(fmt, str(tmp))
    np.testing.assert_array_equal(rec.time_s, full.time_s)
    np.testing.assert_array_equal(rec.p_r_m, full.p_r_m)
    np.testing.assert_array_equal(rec.f_N, full.f_N)
    (note,) = warnings_of(rec.details)
    assert note.code == "stamps-reordered"
    where = "column 'time_s'" if fmt == "csv" else f"topic {WRENCH if swapped is force else POINT!r}"
    assert f"{where}: {len(pairs)} of {N}" in note.message, note.message


def _where(fmt: str, topic: str) -> str:
    """How a refusal names the stream and the row kind."""
    return "column 'time_s', line" if fmt == "csv" else f"topic {topic!r}, message"


@FUZZ
@given(
    fmt=st.sampled_from(FORMATS),
    on_force=st.booleans(),
    k=st.integers(0, N - 1),
    periods=st.integers(6, 1000),
    back=st.booleans(),
)
def test_a_stamp_far_out_of_place_is_refused_as_corrupted(
    tmp: Path, fmt: str, on_force: bool, k: int, periods: int, back: bool
) -> None:
    """Message k's stamp moved ``periods`` back or ahead (the first and last too: the one beyond
    their only neighbour stands in for the missing one)."""
    pos, force = intact()
    topic = force if (on_force or fmt == "csv") else pos
    if (k == 0 and back) or (k == N - 1 and not back):
        return  # in order still: a gap, refused by the resampling (test_cli)
    shift = periods * PERIOD_NS * (-1 if back else 1)
    topic.head_ns[k] += shift
    line = refused(write_log(fmt, fresh(tmp, fmt), pos, force))
    where = _where(fmt, WRENCH if topic is force else POINT)
    row = k + 2 if fmt == "csv" else k + 1
    how = r"goes back (\S+) s from" if back else r"is (\S+) s ahead of"
    m = re.search(rf"{re.escape(where)} {row}: time stamp {how}", line)
    assert m is not None, line
    assert float(m[1]) == pytest.approx((periods - 1) * PERIOD_NS / 1e9, rel=5e-3), line
    assert "corrupted" in line


@FUZZ
@given(fmt=st.sampled_from(FORMATS), on_force=st.booleans(), k=st.integers(1, N - 1))
def test_a_repeated_stamp_is_refused(tmp: Path, fmt: str, on_force: bool, k: int) -> None:
    pos, force = intact()
    topic = force if (on_force or fmt == "csv") else pos
    topic.head_ns[k] = topic.head_ns[k - 1]
    line = refused(write_log(fmt, fresh(tmp, fmt), pos, force))
    where = _where(fmt, WRENCH if topic is force else POINT)
    row = k + 2 if fmt == "csv" else k + 1
    assert f"{where} {row}: time stamp repeats" in line, line


# --- containers: the sample logs, cut and damaged ---------------------------------------

SAMPLE_FILES = {
    "csv": "weighing-machine.csv",
    "json-mcap": "weighing-machine.mcap",
    "cdr-mcap": "weighing-machine-ros2.mcap",
    "ros1": "weighing-machine.bag",
    "ros1-encoders": "weighing-machine-encoders.bag",
    "ros2-sqlite": "weighing-machine-ros2",
}


@cache
def sample_reading(kind: str) -> Recording:
    return read_log(SAMPLES / SAMPLE_FILES[kind])


def damaged_copy(tmp: Path, kind: str, edit: object) -> Path:
    """A copy of the sample log with its data file's bytes passed through ``edit``."""
    src = SAMPLES / SAMPLE_FILES[kind]
    dst = tmp / f"{next(_counter)}-{src.name}"
    if src.is_dir():
        shutil.copytree(src, dst)
        (data,) = dst.glob("*.db3")
    else:
        shutil.copyfile(src, dst)
        data = dst
    assert callable(edit)
    data.write_bytes(edit(data.read_bytes()))
    return dst


@FUZZ
@given(kind=st.sampled_from(list(SAMPLE_FILES)), where=st.floats(0.0, 0.999))
def test_a_log_cut_short_is_refused_or_read_up_to_the_cut_with_a_warning(
    tmp: Path, kind: str, where: float
) -> None:
    def cut(data: bytes) -> bytes:
        return data[: max(1, int(where * len(data)))]

    path = damaged_copy(tmp, kind, cut)
    if kind == "csv" and path.read_bytes().endswith(b"\n"):
        # cut at a line end: a shorter CSV, indistinguishable from one written so
        kind_, got = outcome(path)
        if kind_ == "read":
            assert isinstance(got, Recording)
            assert_prefix(got, sample_reading(kind))
        return
    refused_or_salvaged(path, sample_reading(kind))


def test_a_cdr_mcap_missing_its_last_byte_is_salvaged_like_a_json_one(tmp: Path) -> None:
    for kind in ("json-mcap", "cdr-mcap"):
        path = damaged_copy(tmp, kind, lambda b: b[:-1])
        assert refused_or_salvaged(path, sample_reading(kind)) == "salvaged"


def _mcap_records(data: bytes) -> list[tuple[int, int, int]]:
    """(opcode, start of its content, content length) of each top-level MCAP record."""
    out, i = [], 8
    while i + 9 <= len(data) - 8:
        op = data[i]
        (length,) = struct.unpack_from("<Q", data, i + 1)
        out.append((op, i + 9, length))
        i += 9 + length
    return out


MCAP_RECORDS = {"header": 0x01, "footer": 0x02, "chunk": 0x06, "message index": 0x07,
                "chunk index": 0x08, "statistics": 0x0B, "summary offset": 0x0E,
                "data end": 0x0F}  # fmt: skip
SUMMARY_RECORDS = ("footer", "chunk index", "statistics", "summary offset")


def _crc_covers(data: bytes, record: str, start: int, offset: int) -> bool:
    """Whether a CRC of the file covers byte ``offset`` of the record whose content is at ``start``
    (rosbags writes MCAP files without any; mcap's own writer checks chunks and the summary)."""
    recs = _mcap_records(data)
    if record == "chunk":  # the CRC of the records, from the uncompressed size on
        return struct.unpack_from("<I", data, start + 24)[0] != 0 and offset >= 16
    if record in SUMMARY_RECORDS:
        (footer,) = [s for op, s, _n in recs if op == 0x02]
        return struct.unpack_from("<I", data, footer + 16)[0] != 0
    (data_end,) = [s for op, s, _n in recs if op == 0x0F]
    return struct.unpack_from("<I", data, data_end)[0] != 0


@FUZZ
@given(
    kind=st.sampled_from(["json-mcap", "cdr-mcap"]),
    record=st.sampled_from(list(MCAP_RECORDS)),
    which=st.integers(0, 1000),
    at=st.floats(0.0, 0.999),
)
def test_a_byte_flipped_in_an_mcap_record_is_never_read_silently_where_a_crc_covers_it(
    tmp: Path, kind: str, record: str, which: int, at: float
) -> None:
    """Where a CRC covers the byte: refused, or salvaged with a warning. Where none does (the
    header and message indexes of mcap's writer, all of rosbags'), as mcap's own reader: never a
    crash; a record read silently changes nothing, except a message's own bytes in a chunk."""
    src = (SAMPLES / SAMPLE_FILES[kind]).read_bytes()
    hits = [(s, n) for op, s, n in _mcap_records(src) if op == MCAP_RECORDS[record] and n > 0]
    start, length = hits[which % len(hits)]
    offset = int(at * length)
    i = start + offset

    path = damaged_copy(tmp, kind, lambda b: b[:i] + bytes([b[i] ^ 0xFF]) + b[i + 1 :])
    full = sample_reading(kind)
    if _crc_covers(src, record, start, offset):
        refused_or_salvaged(path, full)
        return
    kind_, got = outcome(path)
    if kind_ == "read" and isinstance(got, Recording) and not warnings_of(got.details):
        same = got.n_samples == full.n_samples and np.array_equal(got.f_N, full.f_N)
        assert same or record == "chunk", f"{record} byte {offset}: read silently, not as the intact file"
    elif kind_ == "read":
        refused_or_salvaged(path, full)


def _btree_pages(data: bytes) -> list[int]:
    """Byte offsets of the b-tree page headers of an SQLite file (page 1's after its header)."""
    (size,) = struct.unpack_from(">H", data, 16)
    size = 65536 if size == 1 else size
    out = []
    for p in range(len(data) // size):
        at = p * size + (100 if p == 0 else 0)
        if data[at] in (2, 5, 10, 13):
            out.append(at)
    return out


@FUZZ
@given(which=st.integers(0, 10**6), value=st.sampled_from([0x00, 0x01, 0xFF]))
def test_a_damaged_sqlite_page_is_never_read_silently(tmp: Path, which: int, value: int) -> None:
    def damage(data: bytes) -> bytes:
        pages = _btree_pages(data)[1:]  # page 1, the schema: damage there is refused by SQLite at once
        at = pages[which % len(pages)]
        return data[:at] + bytes([value]) + data[at + 1 :]

    refused_or_salvaged(damaged_copy(tmp, "ros2-sqlite", damage), sample_reading("ros2-sqlite"))


def _ros1_record_headers(data: bytes) -> list[tuple[int, int]]:
    """(start, length) of the header of each top-level record of a ROS 1 bag."""
    out, i = [], len(b"#ROSBAG V2.0\n")
    while i + 4 <= len(data):
        (hlen,) = struct.unpack_from("<I", data, i)
        out.append((i + 4, hlen))
        i += 4 + hlen
        (dlen,) = struct.unpack_from("<I", data, i)
        i += 4 + dlen
    return out


@FUZZ
@given(kind=st.sampled_from(["ros1", "ros1-encoders"]), which=st.integers(0, 10**6), at=st.floats(0, 0.999))
def test_a_byte_flipped_in_a_ros1_record_header_never_changes_what_is_read_silently(
    tmp: Path, kind: str, which: int, at: float
) -> None:
    """ROS 1 bags have no CRC: a flip that leaves every message as it was may pass unseen (as
    in rosbags); one that loses or moves messages is refused or warned about."""

    def flip(data: bytes) -> bytes:
        heads = _ros1_record_headers(data)
        start, length = heads[which % len(heads)]
        i = start + int(at * length)
        return data[:i] + bytes([data[i] ^ 0xFF]) + data[i + 1 :]

    path = damaged_copy(tmp, kind, flip)
    full = sample_reading(kind)
    kind_, got = outcome(path)
    if kind_ == "read" and isinstance(got, Recording) and not warnings_of(got.details):
        assert got.n_samples == full.n_samples
        np.testing.assert_array_equal(got.f_N, full.f_N)
        np.testing.assert_array_equal(got.p_r_m, full.p_r_m)
    elif kind_ == "read":
        refused_or_salvaged(path, full)


# --- entries that are no log ------------------------------------------------------------


def _bad_entries(folder: Path) -> dict[str, str]:
    """Entries with log names that are no log, each with the reason expected for it."""
    folder.mkdir()
    (folder / "a.csv").symlink_to("b.csv")
    (folder / "b.csv").symlink_to("a.csv")
    (folder / "nowhere.bag").symlink_to("missing.bag")
    os.mkfifo(folder / "pipe.mcap")
    with socket.socket(socket.AF_UNIX) as s:
        s.bind(str(folder / "socket.csv"))
    (folder / "not-a-log.mcap").mkdir()
    for suffix in (".csv", ".mcap", ".bag", ".db3"):
        (folder / f"zero{suffix}").write_bytes(b"")
    shutil.copyfile(SAMPLES / "weighing-machine.csv", folder / "vanishes.csv")
    shutil.copyfile(SAMPLES / "weighing-machine.csv", folder / "good.csv")
    return {
        "a.csv": "a loop of symbolic links (",
        "b.csv": "a loop of symbolic links (",
        "nowhere.bag": "a symbolic link to 'missing.bag', which does not exist",
        "pipe.mcap": "a named pipe (FIFO), not a log file",
        "socket.csv": "a socket, not a log file",
        "not-a-log.mcap": "a folder without metadata.yaml",
        "zero.csv": "empty file (0 bytes)",
        "zero.mcap": "empty file (0 bytes)",
        "zero.bag": "empty file (0 bytes)",
        "zero.db3": "empty file (0 bytes)",
        "vanishes.csv": "no such file or folder",
    }


def test_each_bad_entry_of_a_batch_fails_alone_with_its_reason(tmp_path: Path) -> None:
    logs = tmp_path / "logs"
    expected = _bad_entries(logs)
    report = run_batch(
        [logs], tmp_path / "out", write_options={"figure": False},
        on_start=lambda _n: (logs / "vanishes.csv").unlink(),  # after discovery, before its job
    )  # fmt: skip
    by_source = {Path(r.source).name: r for r in report.results}
    assert sorted(by_source) == sorted([*expected, "good.csv"])
    assert by_source["good.csv"].status == "ok" and by_source["good.csv"].segments
    for name, reason in expected.items():
        res = by_source[name]
        assert res.status == "failed" and reason in res.error and "\n" not in res.error, (name, res.error)
        assert not (tmp_path / "out" / res.name).exists()
    assert "a.csv -> b.csv -> a.csv" in by_source["a.csv"].error
    assert report.summary_path is not None
    rows = report.summary_path.read_text().splitlines()
    assert sum(",failed," in r for r in rows) == len(expected)


def test_the_cli_reports_each_bad_entry_in_one_line_and_analyses_the_good_one(tmp_path: Path) -> None:
    logs = tmp_path / "logs"
    expected = _bad_entries(logs)
    (logs / "vanishes.csv").unlink()
    out = run("analyze", logs, "-o", tmp_path / "out", "--no-figure")
    assert out.returncode == 1 and "Traceback" not in out.stderr
    errors = [ln for ln in out.stderr.strip().splitlines() if ln.startswith("impercept: error: ")]
    assert len(errors) == len(expected) - 1, out.stderr  # the others: the good log's line and the tally
    assert (tmp_path / "out" / "good" / "report.json").is_file()


# --- end to end: the one-line contract --------------------------------------------------


def test_a_refused_log_is_one_line_exit_1_nothing_written(tmp_path: Path) -> None:
    pos, force = intact()
    force.values[100, 1] = float("nan")
    bag = write_log("ros2-sqlite", tmp_path / "nan-bag", pos, force)
    cut = tmp_path / "1e308.csv"
    write_log("csv", cut, *intact())
    lines = cut.read_text().splitlines()
    lines[57] = lines[57].rsplit(",", 1)[0] + ",1e308"
    cut.write_text("\n".join(lines) + "\n")
    for log, needle in ((bag, "topic '/ft_sensor/wrench', message 101, fy: nan"), (cut, "line 58")):
        out = run("analyze", log, "-o", tmp_path / "out")
        assert out.returncode == 1, out.stderr
        assert len(out.stderr.strip().splitlines()) == 1 and "Traceback" not in out.stderr, out.stderr
        assert needle in out.stderr and "overflow" not in out.stderr
        assert not (tmp_path / "out").exists() or not any((tmp_path / "out").iterdir())


def test_a_warning_reaches_report_json_summary_csv_and_stderr_with_exit_0(tmp_path: Path) -> None:
    pos, force = intact()
    force.head_ns[[40, 41]] = force.head_ns[[41, 40]]
    force.values[[40, 41]] = force.values[[41, 40]]
    log = write_log("ros2-sqlite", tmp_path / "reordered", pos, force)
    out = run("analyze", log, SAMPLES / "weighing-machine.csv", "-o", tmp_path / "out", "--no-figure")
    assert out.returncode == 0, out.stderr
    (line,) = [ln for ln in out.stderr.strip().splitlines() if ln.startswith("impercept: warning: ")]
    assert "1 of 240 messages arrived after" in line
    report = json.loads((tmp_path / "out" / "reordered" / "report.json").read_text())
    assert report["warnings"] == [
        {"code": "stamps-reordered", "message": line.removeprefix("impercept: warning: "),
         "where": "topic '/ft_sensor/wrench'"}
    ]  # fmt: skip
    for again in (False, True):  # and when up to date, from report.json
        if again:
            out = run("analyze", log, SAMPLES / "weighing-machine.csv", "-o", tmp_path / "out", "--no-figure")
            warned = [ln for ln in out.stderr.strip().splitlines() if ln.startswith("impercept: warning: ")]
            assert out.returncode == 0 and warned == [line], out.stderr
        rows = list(csv.DictReader((tmp_path / "out" / "summary.csv").open()))
        assert {r["log"]: r["status"] for r in rows}["reordered"] == ("skipped" if again else "ok")
        assert {r["log"]: r["warnings"] for r in rows}["reordered"] == report["warnings"][0]["message"]
        assert {r["log"]: r["warnings"] for r in rows}["weighing-machine"] == ""


def test_sqlite_damage_is_found_by_sqlite_itself() -> None:
    """The damage the page test makes is real: SQLite's own check reports it."""
    src = SAMPLES / SAMPLE_FILES["ros2-sqlite"]
    (db,) = src.glob("*.db3")
    data = db.read_bytes()
    assert len(_btree_pages(data)) > 3
    at = _btree_pages(data)[2]
    con = sqlite3.connect(":memory:")
    con.deserialize(data[:at] + b"\xff" + data[at + 1 :])
    try:
        verdict = con.execute("PRAGMA quick_check").fetchone()[0]
    except sqlite3.DatabaseError as exc:
        verdict = str(exc)
    assert verdict != "ok"
    con.deserialize(data)
    assert con.execute("PRAGMA quick_check").fetchone()[0] == "ok"


# --- the table, case by case ------------------------------------------------------


@pytest.mark.parametrize("fmt", ["ros2-sqlite", "ros1", "json-mcap", "cdr-mcap"])
@pytest.mark.parametrize("value", [float("nan"), float("inf")])
def test_table_one_nan_or_inf_force_in_a_ros_or_mcap_log_is_refused(
    tmp: Path, fmt: str, value: float
) -> None:
    pos, force = intact()
    force.values[120, 0] = value
    line = refused(write_log(fmt, fresh(tmp, fmt), pos, force))
    assert f"topic '{WRENCH}', message 121, fx: {-value}" in line and "not a finite number" in line


def test_table_1e308_in_one_csv_cell_is_refused_in_one_line(tmp: Path) -> None:
    path = fresh(tmp, "csv")
    write_log("csv", path, *intact())
    lines = path.read_text().splitlines()
    lines[30] = ",".join([*lines[30].split(",")[:3], "1e308", *lines[30].split(",")[4:]])
    path.write_text("\n".join(lines) + "\n")
    assert refused(path) == (
        f"{path}: column 'z_m', line 31: 1e+308 m is beyond any physically possible position "
        "(the limit: |position| <= 1000 m; 1 such line): a logging or decoding fault; fix or drop "
        "those samples, or raise [limits] position_m in the config if it is real"
    )


def test_table_a_sqlite_bag_with_a_damaged_page_is_refused(tmp: Path) -> None:
    def damage(data: bytes) -> bytes:
        at = _btree_pages(data)[3]
        return data[:at] + b"\xff" + data[at + 1 :]

    line = refused(damaged_copy(tmp, "ros2-sqlite", damage))
    assert "database disk image is malformed" in line and ".recover" in line


def _flip_record(opcode: int, at: int | None = None, nth: int = 0) -> Callable[[bytes], bytes]:
    """Flip the middle byte (or byte ``at``) of the ``nth`` record of an opcode."""

    def flip(data: bytes) -> bytes:
        start, length = [(s, n) for op, s, n in _mcap_records(data) if op == opcode][nth]
        i = start + (length // 2 if at is None else at)
        return data[:i] + bytes([data[i] ^ 0xFF]) + data[i + 1 :]

    return flip


@pytest.mark.parametrize("record", ["statistics", "chunk index", "summary offset", "footer"])
def test_table_a_damaged_mcap_summary_index_or_footer_is_read_whole_with_a_warning(
    tmp: Path, record: str
) -> None:
    path = damaged_copy(tmp, "json-mcap", _flip_record(MCAP_RECORDS[record]))
    assert refused_or_salvaged(path, sample_reading("json-mcap")) == "salvaged"
    rec = read_log(path)
    assert rec.n_samples == sample_reading("json-mcap").n_samples
    (note,) = warnings_of(rec.details)
    assert "the file is damaged at byte" in note.message and "read to the end, 14402 messages" in note.message


def test_table_a_bad_chunk_crc_is_read_up_to_that_chunk_with_a_warning(tmp: Path) -> None:
    path = damaged_copy(tmp, "json-mcap", _flip_record(0x06, at=24, nth=1))  # the second chunk's CRC
    assert refused_or_salvaged(path, sample_reading("json-mcap")) == "salvaged"
    rec = read_log(path)
    (note,) = warnings_of(rec.details)
    assert "crc validation failed in Chunk" in note.message and rec.time_s[-1] < 2.4
    first = damaged_copy(tmp, "json-mcap", _flip_record(0x06, at=24))  # nothing before the damage
    assert "damaged" in refused(first)


def test_table_a_position_stamp_moved_back_in_a_ros2_bag_is_refused_saying_so(tmp: Path) -> None:
    pos, force = intact()
    pos.head_ns[150] -= 581 * PERIOD_NS  # 2.9 s before the message received before it
    line = refused(write_log("ros2-sqlite", fresh(tmp, "ros2-sqlite"), pos, force))
    assert f"topic '{POINT}', message 151: time stamp goes back 2.9 s from message 150" in line


def test_table_small_files_and_metadata(tmp: Path) -> None:
    """8-byte MCAP, empty metadata.yaml, header-only and semicolon CSVs: one line each, with the fix."""
    eight = damaged_copy(tmp, "json-mcap", lambda b: b[:8])
    assert "it holds no records" in refused(eight)
    bag = damaged_copy(tmp, "ros2-sqlite", lambda b: b)
    (bag / "metadata.yaml").write_text("")
    assert "metadata.yaml: empty" in refused_in_one_line(bag)
    header = tmp / "header-only.csv"
    header.write_text("time_s,x_m,y_m,z_m,fx_N,fy_N,fz_N\n")
    assert refused(header) == f"{header}: header only, no samples"
    semi = tmp / "semicolon.csv"
    semi.write_text((SAMPLES / "weighing-machine.csv").read_text().replace(",", ";"))
    assert "[csv] delimiter" in refused(semi)


def refused_in_one_line(path: Path) -> str:
    """A refusal whose line may name a file inside ``path`` (a bag folder's metadata.yaml)."""
    try:
        read_log(path)
    except InputError as exc:
        assert "\n" not in str(exc) and str(exc).startswith(str(path))
        return str(exc)
    raise AssertionError(f"{path} was read")


def test_a_csv_cut_inside_a_number_is_read_up_to_the_line_before_with_a_warning(tmp: Path) -> None:
    """The last value of a cut line lost digits: that line is left out, never read short."""
    data = (SAMPLES / SAMPLE_FILES["csv"]).read_bytes()
    end = data.index(b"\n", len(data) // 3)
    cut = data.rindex(b",", 0, end) - 3  # inside fz_N, the last column read
    path = damaged_copy(tmp, "csv", lambda b: b[:cut])
    assert refused_or_salvaged(path, sample_reading("csv")) == "salvaged"
    rec = read_log(path)
    (note,) = warnings_of(rec.details)
    line = data[:cut].count(b"\n") + 1
    assert note.code == "cut-off" and f"the last line ({line}) has no line end" in note.message
    assert rec.n_samples == line - 2  # the header and the cut line
