"""ROS 1 bags and JSON MCAP decoded in bulk (the chunks in file order; the compiled decoder,
pyarrow's JSON reader) give rosbags' and json.loads' numbers bit for bit; a bag cut off or not
closed is read up to the damage with a warning."""

from __future__ import annotations

import struct
from pathlib import Path

import numpy as np
import pytest
from conftest import ROOT
from rosbags.rosbag1 import Writer

from impercept.errors import InputError
from impercept.read import read_log
from impercept.read.formats.rosbag1 import read_bulk
from impercept.read.ros.config import TopicConfig
from impercept.read.ros.generic import read_generic
from impercept.read.ros.types import ros1_typestore
from impercept.records import Streams

SAMPLES = ROOT / "sample_logs"


def _same(a: Streams, b: Streams) -> None:
    for name in ("time_s", "p_r_m", "f_N", "rows"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
    assert (a.q is None) == (b.q is None)
    if a.q is not None and b.q is not None:
        np.testing.assert_array_equal(a.q, b.q)
    assert (a.q_unit, a.force_frame, a.details) == (b.q_unit, b.force_frame, b.details)


@pytest.mark.parametrize("name", ["weighing-machine.bag", "weighing-machine-encoders.bag"])
@pytest.mark.parametrize("time", ["header", "log"])
def test_bulk_is_rosbags(name: str, time: str) -> None:
    cfg = TopicConfig(time=time)
    _same(read_bulk(SAMPLES / name, cfg), read_generic(SAMPLES / name, cfg))


def _noetic_bag(path: Path, compression: Writer.CompressionFormat | None, n: int = 3000) -> None:
    """A bag as ROS 1 records it: Noetic's definitions (std_msgs/Header with seq), chunks
    compressed or not; the header stamps run 0.3 ms behind the log times."""
    store = ros1_typestore()
    t = store.types
    rng = np.random.default_rng(5)
    w = Writer(path)
    if compression is not None:
        w.set_compression(compression)
    with w:
        cw = w.add_connection("/ft", "geometry_msgs/msg/WrenchStamped", typestore=store)
        cp = w.add_connection("/tip", "geometry_msgs/msg/PointStamped", typestore=store)
        vec = t["geometry_msgs/msg/Vector3"]
        for k in range(n):
            ns = 1_600_000_000_000_000_000 + k * 1_000_000
            head = t["std_msgs/msg/Header"](
                seq=k,
                stamp=t["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=ns % 10**9),
                frame_id="b",
            )
            f, p = rng.standard_normal(3).tolist(), (0.2 + 0.01 * rng.standard_normal(3)).tolist()
            wrench = t["geometry_msgs/msg/WrenchStamped"](
                header=head, wrench=t["geometry_msgs/msg/Wrench"](force=vec(*f), torque=vec(0.0, 0.0, 0.0))
            )
            point = t["geometry_msgs/msg/PointStamped"](header=head, point=t["geometry_msgs/msg/Point"](*p))
            w.write(cw, ns + 300_000, store.serialize_ros1(wrench, "geometry_msgs/msg/WrenchStamped"))
            w.write(cp, ns + 300_000, store.serialize_ros1(point, "geometry_msgs/msg/PointStamped"))


@pytest.mark.parametrize("compression", [None, Writer.CompressionFormat.BZ2, Writer.CompressionFormat.LZ4])
def test_noetic_bags_in_bulk(compression: Writer.CompressionFormat | None, tmp_path: Path) -> None:
    bag = tmp_path / "noetic.bag"
    _noetic_bag(bag, compression)
    for time in ("header", "log"):
        cfg = TopicConfig(time=time)
        bulk = read_bulk(bag, cfg)
        _same(bulk, read_generic(bag, cfg))
        assert bulk.time_s.shape == (3000,)
    assert read_log(bag).details["time_origin_ns"] == 1_600_000_000_000_000_000


def test_cut_bag_is_read_up_to_the_last_whole_chunk(tmp_path: Path) -> None:
    intact = tmp_path / "intact.bag"
    _noetic_bag(intact, None, n=20000)
    full = read_log(intact)
    data = intact.read_bytes()
    cut = tmp_path / "cut.bag"
    cut.write_bytes(data[: len(data) // 2])
    rec = read_log(cut)
    (warning,) = map(str, rec.details["warnings"])
    assert (
        warning.startswith(f"{cut}: the bag is damaged at byte ") and "read in order up to there, " in warning
    )
    n = rec.n_samples
    assert 0.2 * full.n_samples < n < 0.6 * full.n_samples
    np.testing.assert_array_equal(rec.time_s, full.time_s[:n])
    np.testing.assert_array_equal(rec.f_N, full.f_N[:n])
    np.testing.assert_array_equal(rec.p_r_m, full.p_r_m[:n])
    messages = int(warning.split("read in order up to there, ")[1].split(" ")[0])
    assert messages in (2 * n, 2 * n + 1)  # the two streams, the last position perhaps unpaired


def test_bag_cut_in_its_first_chunk_is_refused(tmp_path: Path) -> None:
    data = (SAMPLES / "weighing-machine.bag").read_bytes()
    cut = tmp_path / "stub.bag"
    cut.write_bytes(data[:5000])
    with pytest.raises(InputError) as info:
        read_log(cut)
    assert str(info.value).startswith(f"{cut}: not a readable ROS 1 bag: damaged at byte ")
    assert "before any message" in str(info.value) and "\n" not in str(info.value)


def test_bag_that_was_not_closed_is_read_with_a_warning(tmp_path: Path) -> None:
    """A recording interrupted before the index was written: the bag header says 0 chunks and
    index_pos 0 (rosbags refuses it: "reindex before reading")."""
    data = bytearray((SAMPLES / "weighing-machine.bag").read_bytes())
    for name in (b"index_pos=", b"chunk_count="):
        at = data.index(name, 13, 200) + len(name)
        size = 8 if name == b"index_pos=" else 4
        data[at : at + size] = bytes(size)
    assert struct.unpack_from("<Q", data, data.index(b"index_pos=") + 10)[0] == 0
    bag = tmp_path / "open.bag"
    bag.write_bytes(bytes(data))
    rec = read_log(bag)
    (warning,) = map(str, rec.details["warnings"])
    assert "the bag header counts 0 chunks, the file holds " in warning and "not closed" in warning
    assert "every chunk was read" in warning
    full = read_log(SAMPLES / "weighing-machine.bag")
    np.testing.assert_array_equal(rec.f_N, full.f_N)


@pytest.mark.parametrize("ros1", [False, True])
def test_compiled_decoder_keeps_epoch_stamps_exact(ros1: bool) -> None:
    """Header stamps of a recording made today exceed 2**53 ns: sec * 1e9 + nanosec in int64."""
    from impercept.read.ros.cdr_fast import KIND_VECTOR, decode_messages, join_blobs  # noqa: PLC0415
    from impercept.read.ros.types import typestore  # noqa: PLC0415

    store = ros1_typestore() if ros1 else typestore()
    t = store.types
    blobs, want = [], []
    for sec, nsec in ((1_600_000_000, 1_000_001), (2**31 - 1, 999_999_999), (0, 7), (1_700_000_123, 0)):
        head = t["std_msgs/msg/Header"](
            stamp=t["builtin_interfaces/msg/Time"](sec=sec, nanosec=nsec),
            frame_id="b",
            **({"seq": 3} if ros1 else {}),
        )
        msg = t["geometry_msgs/msg/PointStamped"](
            header=head, point=t["geometry_msgs/msg/Point"](1.0, 2.0, 3.0)
        )
        kind = "geometry_msgs/msg/PointStamped"
        blobs.append(bytes(store.serialize_ros1(msg, kind) if ros1 else store.serialize_cdr(msg, kind)))
        want.append(sec * 10**9 + nsec)
    stamps, values, ok = decode_messages(*join_blobs(blobs), KIND_VECTOR, ros1=ros1)
    assert ok.all() and stamps.tolist() == want
    np.testing.assert_array_equal(values, [[1.0, 2.0, 3.0]] * 4)


def test_ros2_fast_path_with_epoch_stamps_is_rosbags(tmp_path: Path) -> None:
    from rosbags.rosbag2 import Writer as Writer2  # noqa: PLC0415

    from impercept.read.formats.rosbag2 import read_fast  # noqa: PLC0415
    from impercept.read.ros.types import typestore  # noqa: PLC0415

    store = typestore()
    t = store.types
    bag = tmp_path / "epoch"
    with Writer2(bag, version=9) as w:
        cw = w.add_connection("/ft", "geometry_msgs/msg/WrenchStamped", typestore=store)
        cp = w.add_connection("/tip", "geometry_msgs/msg/PointStamped", typestore=store)
        vec = t["geometry_msgs/msg/Vector3"]
        for k in range(500):
            ns = 1_700_000_000_000_000_000 + k * 1_000_000
            head = t["std_msgs/msg/Header"](
                stamp=t["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=ns % 10**9), frame_id="b"
            )
            wr = t["geometry_msgs/msg/WrenchStamped"](
                header=head,
                wrench=t["geometry_msgs/msg/Wrench"](force=vec(0.1 * k, 0.0, 1.0), torque=vec(0.0, 0.0, 0.0)),
            )
            pt = t["geometry_msgs/msg/PointStamped"](
                header=head, point=t["geometry_msgs/msg/Point"](0.2, 0.1, 1e-4 * k)
            )
            w.write(cw, ns, store.serialize_cdr(wr, "geometry_msgs/msg/WrenchStamped"))
            w.write(cp, ns, store.serialize_cdr(pt, "geometry_msgs/msg/PointStamped"))
    fast = read_fast(bag, TopicConfig())
    assert fast is not None
    _same(fast, read_generic(bag, TopicConfig()))
    assert fast.details["time_origin_ns"] == 1_700_000_000_000_000_000
    np.testing.assert_array_equal(fast.time_s, np.arange(500) / 1e3)


def _json_messages(values: list[float], stamps: list[dict[str, object] | None]) -> list[bytes]:
    import json  # noqa: PLC0415

    out = []
    for k, stamp in enumerate(stamps):
        msg: dict[str, object] = {
            "point": {"x": values[3 * k], "y": values[3 * k + 1], "z": values[3 * k + 2]}
        }
        if stamp is not None:
            msg["header"] = {"stamp": stamp, "frame_id": "b"}
        out.append(json.dumps(msg).encode())
    return out


def test_json_in_bulk_is_json_loads_bit_for_bit() -> None:
    """Doubles of every magnitude (repr, %.17g, integers), stamps as ROS 2 and ROS 1 name them,
    zero or absent: what stamp_ns and vector make of each message with json.loads."""
    import json  # noqa: PLC0415

    from impercept.read.ros.cdr_fast import join_blobs  # noqa: PLC0415
    from impercept.read.ros_json import decode_json_batch, stamp_ns, vector  # noqa: PLC0415

    rng = np.random.default_rng(11)
    n = 3000
    values = [float(v) for v in rng.standard_normal(3 * n) * 10.0 ** rng.integers(-300, 300, 3 * n)]
    values[:6] = [0.0, -0.0, 1.0, 5e-324, 1.7976931348623157e308, 123456789012345678.0]
    stamps: list[dict[str, object] | None] = []
    for k in range(n):
        sec, nsec = 1_700_000_000 + k, int(rng.integers(0, 10**9))
        stamps.append(
            [
                {"sec": sec, "nanosec": nsec},
                {"secs": sec, "nsecs": nsec},
                {"sec": sec, "nsec": nsec},
                None,
                {"sec": 0, "nanosec": 0},
            ][k % 5]
        )
    blobs = _json_messages(values, stamps)
    got = decode_json_batch(*join_blobs(blobs), ("point",))
    assert got is not None
    head, vals = got
    for k, blob in enumerate(blobs):
        msg = json.loads(blob)
        assert tuple(vals[k].tolist()) == vector(msg, ("point",)), k
        assert int(head[k]) == (stamp_ns(msg) or 0), k
    assert np.signbit(vals[0, 1])  # -0.0 kept


@pytest.mark.parametrize(
    "text",
    [
        b'{"point": {"x": 1, "y": 2, "z": null}}',  # json.loads then says what is wrong
        b'{"point": {"x": "1.5", "y": 2, "z": 3}}',  # float("1.5"): json.loads' reading
        b'{"point": {"x": 1,\n "y": 2, "z": 3}}',
        b'{"point": {"x": 1, "y": 2}}',
        b'{"header": {"stamp": {"sec": 1.5}}, "point": {"x": 1, "y": 2, "z": 3}}',
        b"not json",
    ],
)
def test_json_in_bulk_declines_what_json_loads_must_read(text: bytes) -> None:
    from impercept.read.ros.cdr_fast import join_blobs  # noqa: PLC0415
    from impercept.read.ros_json import decode_json_batch  # noqa: PLC0415

    good = b'{"point": {"x": 1, "y": 2, "z": 3}}'
    assert decode_json_batch(*join_blobs([good, good]), ("point",)) is not None
    assert decode_json_batch(*join_blobs([good, text, good]), ("point",)) is None
