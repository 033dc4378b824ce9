"""The bulk readers (numba CDR decoding, one-pass MCAP scan, sqlite3 blocks, CSV straight into
numpy) give exactly what the generic, message-by-message paths give."""

from __future__ import annotations

import json
import shutil
import sqlite3
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from conftest import ROOT, SAMPLE_LOG
from mcap.writer import CompressionType, Writer

from impercept.errors import InputError
from impercept.read import Streams, read_log
from impercept.read.formats.csv_log import CsvLayout, _parse_numbers, _parse_plain
from impercept.read.formats.rosbag2 import Rosbag2Reader as RosbagReader
from impercept.read.formats.rosbag2 import read_fast
from impercept.read.mcap_scan import iter_batches
from impercept.read.ros.cdr_fast import (
    KIND_COUNTS,
    KIND_JOINTS,
    KIND_VECTOR,
    decode_messages,
    definition_matches,
    fast_kind,
    join_blobs,
)
from impercept.read.ros.types import VALUE_PATHS, attr_path, message_stamp_ns, ros_type, typestore
from impercept.read.ros_json import json_schema

SAMPLES = ROOT / "sample_logs"


def _same(a: Streams, b: Streams) -> None:
    """Number for number, and the same description."""
    np.testing.assert_array_equal(a.time_s, b.time_s)
    np.testing.assert_array_equal(a.p_r_m, b.p_r_m)
    np.testing.assert_array_equal(a.f_N, b.f_N)
    np.testing.assert_array_equal(a.rows, b.rows)
    assert (a.q is None) == (b.q is None)
    if a.q is not None and b.q is not None:
        np.testing.assert_array_equal(a.q, b.q)
    assert (a.q_unit, a.force_frame, a.details) == (b.q_unit, b.force_frame, b.details)


def _fast_equals_generic(path: Path, ros: dict[str, Any] | None = None) -> None:
    cfg = ros or {}
    fast = read_fast(path, cfg)
    assert fast is not None, "the fast path should take this file"
    _same(fast, RosbagReader().read_generic(path, cfg))


@pytest.mark.parametrize(
    "name",
    [
        "weighing-machine-ros2",
        "weighing-machine-ros2.mcap",
        "weighing-machine-ros2/weighing-machine-ros2.db3",
    ],
)
def test_fast_path_is_the_generic_path_on_the_samples(name: str) -> None:
    _fast_equals_generic(SAMPLES / name)
    _fast_equals_generic(SAMPLES / name, {"time": "log"})


@pytest.mark.parametrize("bag", ["test_bag_sqlite3", "test_bag_mcap", "test_bag_mcap/test_bag_mcap.mcap"])
def test_fast_path_is_the_generic_path_on_other_tools_bags(shared_data: Path, bag: str) -> None:
    """Bags written by ROS tools: JointState positions and stamps that differ from log times."""
    path = shared_data / "bags" / bag
    _fast_equals_generic(path)
    _fast_equals_generic(path, {"position_topic": "/test/geometry_msgs/pose_stamped"})
    _fast_equals_generic(path, {"position_topic": "/test/geometry_msgs/point_stamped", "time": "log"})


def _messages_of(path: Path) -> dict[str, tuple[str, list[bytes]]]:
    from rosbags.highlevel import AnyReader  # noqa: PLC0415

    out: dict[str, tuple[str, list[bytes]]] = {}
    with AnyReader([path], default_typestore=typestore()) as r:
        for con in r.connections:
            if fast_kind(ros_type(con.msgtype), VALUE_PATHS.get(ros_type(con.msgtype), ()), None) is not None:
                out[con.topic] = (con.msgtype, [bytes(raw) for _c, _t, raw in r.messages(connections=[con])])
    return out


def _generic(blobs: list[bytes], msgtype: str, kind: int) -> tuple[np.ndarray, np.ndarray]:
    store = typestore()
    stamps, values = [], []
    for raw in blobs:
        msg = store.deserialize_cdr(raw, msgtype)
        stamps.append(message_stamp_ns(msg) or 0)
        if kind == KIND_VECTOR:
            v = attr_path(msg, VALUE_PATHS[ros_type(msgtype)])
            values.append([v.x, v.y, v.z])
        else:
            seq = msg.counts if kind == KIND_COUNTS else msg.position  # type: ignore[attr-defined]
            values.append([float(c) for c in seq] if len(seq) == 3 else [np.nan] * 3)
    return np.array(stamps, dtype=np.int64), np.array(values, dtype=np.float64)


def _kernel_equals_rosbags(blobs: list[bytes], msgtype: str) -> None:
    kind = fast_kind(ros_type(msgtype), VALUE_PATHS.get(ros_type(msgtype), ()), None)
    assert kind is not None
    buf, start, end = join_blobs(blobs)
    stamps, values, ok = decode_messages(buf, start, end, kind)
    want_stamps, want = _generic(blobs, msgtype, kind)
    np.testing.assert_array_equal(values[ok], want[ok])
    np.testing.assert_array_equal(stamps[ok], want_stamps[ok])
    assert np.isnan(want[~ok]).all()  # flagged only where the generic reader refuses it too


def test_kernel_is_rosbags_message_by_message(shared_data: Path) -> None:
    for path in (SAMPLES / "weighing-machine-ros2", shared_data / "bags" / "test_bag_sqlite3"):
        found = _messages_of(path)
        assert found
        for msgtype, blobs in found.values():
            _kernel_equals_rosbags(blobs, msgtype)


def _header(store: Any, ns: int, frame: str) -> Any:
    t = store.types
    return t["std_msgs/msg/Header"](
        stamp=t["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=ns % 10**9), frame_id=frame
    )


def _varied(little_endian: bool) -> dict[str, list[bytes]]:
    """CDR messages of every fast type with frame ids of every length modulo 8, negative
    seconds, counts and joint lists of other lengths than three."""
    store = typestore()
    t = store.types
    rng = np.random.default_rng(1)
    out: dict[str, list[bytes]] = {}

    def put(msgtype: str, msg: Any) -> None:
        out.setdefault(msgtype, []).append(
            bytes(store.serialize_cdr(msg, msgtype, little_endian=little_endian))
        )

    for k in range(40):
        ns = int(rng.integers(-(2**40), 2**40))
        head = _header(store, ns, "f" * (k % 9))
        x, y, z = (float(v) for v in rng.standard_normal(3) * 10.0 ** rng.integers(-300, 300, 3))
        vec = t["geometry_msgs/msg/Vector3"](x=x, y=y, z=z)
        put(
            "geometry_msgs/msg/WrenchStamped",
            t["geometry_msgs/msg/WrenchStamped"](
                header=head, wrench=t["geometry_msgs/msg/Wrench"](force=vec, torque=vec)
            ),
        )
        put(
            "geometry_msgs/msg/PointStamped",
            t["geometry_msgs/msg/PointStamped"](
                header=head, point=t["geometry_msgs/msg/Point"](x=x, y=y, z=z)
            ),
        )
        pose = t["geometry_msgs/msg/Pose"](
            position=t["geometry_msgs/msg/Point"](x=x, y=y, z=z),
            orientation=t["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0),
        )
        put("geometry_msgs/msg/PoseStamped", t["geometry_msgs/msg/PoseStamped"](header=head, pose=pose))
        n = 3 if k % 5 else k % 7
        counts = rng.integers(-(2**62), 2**62, n).astype(np.int64)
        put(
            "impercept_msgs/msg/EncoderCounts",
            t["impercept_msgs/msg/EncoderCounts"](header=head, counts=counts),
        )
        names = [("j" * (1 + (k + i) % 6)) for i in range(n)]
        put(
            "sensor_msgs/msg/JointState",
            t["sensor_msgs/msg/JointState"](
                header=head,
                name=names,
                position=rng.standard_normal(n),
                velocity=rng.standard_normal(k % 3),
                effort=np.zeros(0),
            ),
        )
    return out


@pytest.mark.parametrize("little_endian", [True, False])
def test_kernel_is_rosbags_on_every_layout_little_and_big_endian(little_endian: bool) -> None:
    for msgtype, blobs in _varied(little_endian).items():
        _kernel_equals_rosbags(blobs, msgtype)


def test_kernel_flags_what_it_cannot_decode() -> None:
    blobs = _varied(True)["geometry_msgs/msg/WrenchStamped"][:3]
    damaged = [blobs[0][:30], b"\x00\x07\x00\x00" + blobs[1][4:], blobs[2]]  # cut; unknown encapsulation
    _stamps, values, ok = decode_messages(*join_blobs(damaged), KIND_VECTOR)
    assert ok.tolist() == [False, False, True] and np.isnan(values[:2]).all()
    joints = _varied(True)["sensor_msgs/msg/JointState"]
    _stamps, _values, ok = decode_messages(*join_blobs(joints), KIND_JOINTS)
    assert not ok.all() and ok.any()


def test_only_the_standard_definitions_go_fast() -> None:
    from rosbags.typesys import get_types_from_msg  # noqa: PLC0415

    store = typestore()
    text, _digest = store.generate_msgdef("geometry_msgs/msg/PointStamped", ros_version=2)
    full = "geometry_msgs/msg/PointStamped"
    assert definition_matches(full, get_types_from_msg(text, full), store.fielddefs)
    other = text.replace("float64 z", "float32 z")
    assert not definition_matches(full, get_types_from_msg(other, full), store.fielddefs)
    assert fast_kind("sensor_msgs/JointState", (), ["a", "b", "c"]) is None  # named joints: generic
    assert fast_kind("geometry_msgs/WrenchStamped", ("wrench", "torque"), None) is None


def test_named_joints_and_other_fields_take_the_generic_path(shared_data: Path) -> None:
    path = shared_data / "bags" / "test_bag_sqlite3"
    names = RosbagReader().read_generic(path, {}).details  # the three joints' names are in the bag
    assert names["position_type"] == "sensor_msgs/JointState"
    assert read_fast(path, {"force_field": "wrench.torque"}) is None


def _copy_bag(tmp_path: Path) -> tuple[Path, Path]:
    bag = tmp_path / "bag"
    shutil.copytree(SAMPLES / "weighing-machine-ros2", bag)
    return bag, bag / "weighing-machine-ros2.db3"


def test_sqlite_rows_out_of_time_order_are_sorted_as_rosbags_does(tmp_path: Path) -> None:
    bag, db = _copy_bag(tmp_path)
    with sqlite3.connect(db) as con:
        con.execute("UPDATE messages SET id = 100000 - id")  # row order now runs backwards in time
    assert read_fast(bag, {}) is None  # not in time order: the generic path sorts
    _same(read_log_streams(bag), read_log_streams(SAMPLES / "weighing-machine-ros2"))


def test_sqlite_log_times_out_of_order_under_rising_header_stamps(tmp_path: Path) -> None:
    """Header stamps set and rising in row order: their order, whatever the log times say."""
    bag, db = _copy_bag(tmp_path)
    store = typestore()
    with sqlite3.connect(db) as con:
        for rid, tid, raw in con.execute(
            "SELECT id, topic_id, data FROM messages ORDER BY id LIMIT 2"
        ).fetchall():
            msgtype = "geometry_msgs/msg/PointStamped" if tid == 1 else "geometry_msgs/msg/WrenchStamped"
            msg = store.deserialize_cdr(raw, msgtype)
            msg.header.stamp.nanosec = 1  # type: ignore[attr-defined]  # the first stamps were 0: unset
            con.execute(
                "UPDATE messages SET data = ? WHERE id = ?", (bytes(store.serialize_cdr(msg, msgtype)), rid)
            )
        # each topic's messages received in pairs swapped (the topics alternate row by row):
        # rosbags takes them in log-time order, then sorted by stamp (read.validate), as the rows
        con.execute("UPDATE messages SET timestamp = timestamp + 1500000 WHERE id % 4 IN (1, 2)")
    fast, generic = read_fast(bag, {}), RosbagReader().read_generic(bag, {})
    assert fast is not None
    notes = generic.details.pop("warnings")  # rosbags handed them over in log-time order
    assert [n.code for n in notes] == ["stamps-reordered"] * 2
    assert all("of 7201 messages arrived after a later-stamped one" in n.message for n in notes)
    _same(fast, generic)
    header, log = read_log_streams(bag), RosbagReader().read(bag, {"ros": {"time": "log"}})
    assert not np.array_equal(header.f_N, log.f_N)  # with the log times, the disorder shows


def read_log_streams(path: Path) -> Streams:
    from impercept.read import find_reader  # noqa: PLC0415

    return find_reader(path).read(path, {})


def test_sqlite_messages_of_varying_length(tmp_path: Path) -> None:
    """Frame ids of different lengths: blobs of different sizes in one block."""
    bag, db = _copy_bag(tmp_path)
    store = typestore()
    with sqlite3.connect(db) as con:
        rows = con.execute("SELECT id, data FROM messages WHERE topic_id = 1").fetchall()
        for k, (rid, raw) in enumerate(rows[:500]):
            msg = store.deserialize_cdr(raw, "geometry_msgs/msg/PointStamped")
            msg.header.frame_id = "x" * (k % 11)  # type: ignore[attr-defined]
            con.execute(
                "UPDATE messages SET data = ? WHERE id = ?",
                (bytes(store.serialize_cdr(msg, "geometry_msgs/msg/PointStamped")), rid),
            )
    _fast_equals_generic(bag)


def _json_mcap(path: Path, compression: CompressionType, chunk_size: int = 4096) -> None:
    """The sample recording's first 2000 samples as JSON channels, in small chunks."""
    ref = read_log(SAMPLE_LOG)
    with path.open("wb") as fh:
        w = Writer(fh, compression=compression, chunk_size=chunk_size)
        w.start()
        ids = {}
        for topic, ros in (("/p", "geometry_msgs/PointStamped"), ("/w", "geometry_msgs/WrenchStamped")):
            sid = w.register_schema(
                name=ros, encoding="jsonschema", data=json.dumps(json_schema(ros)).encode()
            )
            ids[topic] = w.register_channel(topic=topic, message_encoding="json", schema_id=sid)
        for k in range(2000):
            ns = round(float(ref.time_s[k]) * 1e9) + 10**9
            head = {"stamp": {"sec": ns // 10**9, "nanosec": ns % 10**9}, "frame_id": "base"}
            p, f = ref.p_r_m[k].tolist(), (-ref.f_N[k]).tolist()
            point = {"header": head, "point": dict(zip("xyz", p, strict=True))}
            wrench = {
                "header": head,
                "wrench": {"force": dict(zip("xyz", f, strict=True)), "torque": point["point"]},
            }
            w.add_message(ids["/p"], log_time=ns, publish_time=ns, data=json.dumps(point).encode())
            w.add_message(ids["/w"], log_time=ns, publish_time=ns, data=json.dumps(wrench).encode())
        w.finish()  # type: ignore[no-untyped-call]


def test_json_mcap_in_compressed_chunks_reads_chunk_by_chunk(tmp_path: Path) -> None:
    ref = read_log(SAMPLE_LOG)
    logs = []
    for compression in (CompressionType.NONE, CompressionType.ZSTD, CompressionType.LZ4):
        path = tmp_path / f"{compression.name}.mcap"
        _json_mcap(path, compression)
        batches = [b.channel.shape[0] for b in iter_batches(path)]
        assert len(batches) > 20 and max(batches) < 200 and sum(batches) == 4000  # one batch per chunk
        logs.append(read_log(path))
    for rec in logs:
        np.testing.assert_array_equal(rec.p_r_m, ref.p_r_m[:2000])
        np.testing.assert_array_equal(rec.f_N, ref.f_N[:2000])
        assert rec.details["time_origin_ns"] == 10**9


def test_json_mcap_cut_inside_a_compressed_chunk_warns(tmp_path: Path) -> None:
    path = tmp_path / "z.mcap"
    _json_mcap(path, CompressionType.ZSTD, chunk_size=20000)
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(path.read_bytes()[: path.stat().st_size * 2 // 3])
    rec = read_log(cut)
    (warning,) = map(str, rec.details["warnings"])
    assert "damaged at byte" in warning and "analysed up to t =" in warning
    assert 0.4 * 2000 < rec.n_samples < 0.8 * 2000


def test_csv_straight_into_numpy_is_the_line_by_line_reading(tmp_path: Path) -> None:
    layout = CsvLayout()
    for path in (SAMPLE_LOG, SAMPLES / "weighing-machine-encoders.csv"):
        text = path.read_text()
        lines = text.splitlines()
        header = lines[0].split(",")
        cols = [0, 1, 2, 3, 4, 5, 6]
        body_at = len(lines[0]) + 1
        fast = _parse_plain(path, body_at, cols, layout)
        assert fast is not None
        slow = _parse_numbers(path, lines, header, cols, layout)
        np.testing.assert_array_equal(fast[0], slow[0])
        np.testing.assert_array_equal(fast[1], slow[1])
    crlf = tmp_path / "crlf.csv"
    crlf.write_bytes(SAMPLE_LOG.read_bytes().replace(b"\n", b"\r\n"))
    np.testing.assert_array_equal(read_log(crlf).f_N, read_log(SAMPLE_LOG).f_N)


def test_unusual_csv_lines_take_the_careful_path(tmp_path: Path) -> None:
    lines = SAMPLE_LOG.read_text().splitlines()
    blank = tmp_path / "blank.csv"
    blank.write_text("\n".join([*lines[:100], "", *lines[100:]]) + "\n")
    assert _parse_plain(blank, len(lines[0]) + 1, list(range(7)), CsvLayout()) is None
    np.testing.assert_array_equal(read_log(blank).f_N, read_log(SAMPLE_LOG).f_N)
    bad = tmp_path / "bad.csv"
    fields = lines[40].split(",")
    fields[6] = "n/a"
    bad.write_text("\n".join([*lines[:40], ",".join(fields), *lines[41:]]) + "\n")
    with pytest.raises(InputError, match=r"column 'fz_N', line 41: 'n/a' is not a number"):
        read_log(bad)
    short = tmp_path / "short.csv"
    short.write_text("\n".join([*lines[:40], lines[40].rsplit(",", 3)[0], *lines[41:]]) + "\n")
    with pytest.raises(InputError, match=r"line 41 has 5 fields, the header has 8"):
        read_log(short)


def test_csv_numbers_are_float_bit_for_bit(tmp_path: Path) -> None:
    """repr, %.18e (19 digits, near halfway) and %.6g forms of doubles of every magnitude, read
    by the CSV reader's fast path (pyarrow), are what float() makes of them; what float() does
    not read as a finite number sends the file to the careful path."""
    import struct  # noqa: PLC0415

    rng = np.random.default_rng(3)
    values = [float(v) for v in rng.standard_normal(15000) * 10.0 ** rng.integers(-300, 300, 15000)]
    values += [
        float(v) for v in rng.integers(0, 2**63, 15000, dtype=np.int64).view(np.float64) if np.isfinite(v)
    ]
    texts = [repr(v) for v in values] + [f"{v:.18e}" for v in values[::5]] + [f"{v:.6g}" for v in values[::5]]
    texts += [
        "9007199254740993",
        "9007199254740992.5",
        "7.2057594037927933e16",
        "1e23",
        "8.988465674311579e307",
        "12345678901234567890",
        "4.9e-324",
    ]
    texts += [
        "-0.0",
        "+3.5",
        "  2.5",
        ".5",
        "5.",
        "1E-5",
        "0.1",
        "123456789012345678",
        "2.2250738585072014e-308",
    ]
    path = tmp_path / "numbers.csv"
    path.write_text("".join(f"{t},{t},{t},{t},{t},{t},{t}\n" for t in texts))
    got = _parse_plain(path, 0, list(range(7)), CsvLayout())
    assert got is not None
    for text, value in zip(texts, got[0][:, 3].tolist(), strict=True):
        assert struct.pack("<d", value) == struct.pack("<d", float(text)), text
    np.testing.assert_array_equal(got[0], got[0][:, :1] * np.ones(7))
    for other in ["inf", "nan", "-inf", "1e", "1.2.3", "0x10", "1_000", "", "-", "e5", "1e999999"]:
        path.write_text("".join(f"{t},{t},{t},{t},{t},{t},{t}\n" for t in ["1.5", other, "2.5"]))
        assert _parse_plain(path, 0, list(range(7)), CsvLayout()) is None, other


def test_csv_in_many_blocks_with_more_lines_than_guessed(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Small blocks on two threads, and lines that get shorter after the first 64 KiB (the row
    count guessed from them is too small): the same numbers as the line-by-line reading."""
    from impercept.read.formats import csv_log  # noqa: PLC0415

    monkeypatch.setattr(csv_log, "_BLOCK", 4096)
    lines = SAMPLE_LOG.read_text().splitlines()
    path = tmp_path / "grow.csv"
    body = [line + ("," + "x" * 80 if k < 1500 else ",") for k, line in enumerate(lines[1:])]
    path.write_text("\n".join([lines[0] + ",note", *body]))  # no final newline
    fast = _parse_plain(path, len(lines[0]) + 6, list(range(7)), CsvLayout())
    assert fast is not None
    slow = _parse_numbers(
        path, path.read_text().splitlines(), [*lines[0].split(","), "note"], list(range(7)), CsvLayout()
    )
    np.testing.assert_array_equal(fast[0], slow[0])
    np.testing.assert_array_equal(fast[1], slow[1])
