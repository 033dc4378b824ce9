"""The bulk decoders against rosbags' deserialiser on real serialised messages, ROS 1 and ROS 2,
at a realistic epoch (stamps near 1.7e18 ns, beyond float64's exact integers)."""

from __future__ import annotations

import numpy as np
import pytest
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from impercept.read.ros.cdr_fast import decode_messages, fast_kind
from impercept.read.ros.tf_cdr import decode_tf

T = "geometry_msgs/msg/"
EPOCH = 1_700_000_000


def _store(ros1: bool):  # type: ignore[no-untyped-def]
    """ROS 1 Noetic's types (a Header with seq) or ROS 2 Humble's, each with tf2_msgs/TFMessage."""
    if not ros1:
        return get_typestore(Stores.ROS2_HUMBLE)
    store = get_typestore(Stores.ROS1_NOETIC)
    store.register(
        get_types_from_msg("geometry_msgs/TransformStamped[] transforms\n", "tf2_msgs/msg/TFMessage")
    )
    return store


def _header(store, ns: int, frame: str):  # type: ignore[no-untyped-def]
    stamp = store.types["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=ns % 10**9)
    if "seq" in dict(store.fielddefs["std_msgs/msg/Header"][1]):
        return store.types["std_msgs/msg/Header"](seq=7, stamp=stamp, frame_id=frame)
    return store.types["std_msgs/msg/Header"](stamp=stamp, frame_id=frame)


def _serialize(store, msg, typ: str, ros1: bool) -> bytes:  # type: ignore[no-untyped-def]
    return bytes(store.serialize_ros1(msg, typ) if ros1 else store.serialize_cdr(msg, typ))


def _join(raws: list[bytes]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:  # type: ignore[type-arg]
    lengths = np.array([len(r) for r in raws], dtype=np.int64)
    ends = np.cumsum(lengths)
    return np.frombuffer(b"".join(raws), dtype=np.uint8), ends - lengths, ends


@pytest.mark.parametrize("ros1", [False, True])
def test_wrench_stamps_at_a_realistic_epoch_are_exact(ros1: bool) -> None:
    store = _store(ros1)
    v = store.types[T + "Vector3"]
    stamps = [EPOCH * 10**9 + k * 10_000_001 for k in range(50)]
    raws = [
        _serialize(store, store.types[T + "WrenchStamped"](
            header=_header(store, ns, "link_ft"),
            wrench=store.types[T + "Wrench"](
                force=v(x=0.1 * k, y=-1.0, z=k / 3), torque=v(x=0.0, y=0.0, z=0.0)
            ),
        ), T + "WrenchStamped", ros1)
        for k, ns in enumerate(stamps)
    ]  # fmt: skip
    buf, s, e = _join(raws)
    head, values, ok = decode_messages(
        buf, s, e, fast_kind("geometry_msgs/WrenchStamped", ("wrench", "force"), None), ros1=ros1
    )
    assert ok.all()
    np.testing.assert_array_equal(head, np.array(stamps, dtype=np.int64))
    np.testing.assert_array_equal(values, [[0.1 * k, -1.0, k / 3] for k in range(50)])


@pytest.mark.parametrize("ros1", [False, True])
def test_tf_messages_decode_as_rosbags_decodes_them(ros1: bool) -> None:
    store = _store(ros1)
    rng = np.random.default_rng(2)
    raws, want = [], []
    for m in range(30):
        transforms = []
        for j in range(m % 4):  # 0 to 3 transforms, names of several lengths
            ns = EPOCH * 10**9 + m * 3_333_333 + j
            p, q = rng.normal(size=3), rng.normal(size=4)
            parent, child = ("map", "base_link") if j == 0 else (f"link_{j}", f"/link_{j}_child{'x' * m}")
            tr = store.types[T + "Transform"](
                translation=store.types[T + "Vector3"](x=p[0], y=p[1], z=p[2]),
                rotation=store.types[T + "Quaternion"](x=q[0], y=q[1], z=q[2], w=q[3]),
            )
            transforms.append(
                store.types[T + "TransformStamped"](
                    header=_header(store, ns, parent), child_frame_id=child, transform=tr
                )
            )
            want.append((m, ns, parent, child, [*p, *q]))
        raws.append(
            _serialize(
                store,
                store.types["tf2_msgs/msg/TFMessage"](transforms=transforms),
                "tf2_msgs/msg/TFMessage",
                ros1,
            )
        )
    buf, s, e = _join(raws)
    msg, stamp, f0, fl, c0, cl, vals, ok = decode_tf(buf, s, e, ros1=ros1)
    assert ok.all()
    blob = buf.tobytes()
    got = [
        (
            int(msg[i]),
            int(stamp[i]),
            blob[f0[i] : f0[i] + fl[i]].decode(),
            blob[c0[i] : c0[i] + cl[i]].decode(),
            vals[i].tolist(),
        )
        for i in range(msg.shape[0])
    ]
    assert got == want


def test_a_cut_off_tf_message_is_flagged() -> None:
    store = _store(False)
    tr = store.types[T + "TransformStamped"](
        header=_header(store, EPOCH * 10**9, "a"), child_frame_id="b",
        transform=store.types[T + "Transform"](
            translation=store.types[T + "Vector3"](x=1.0, y=2.0, z=3.0),
            rotation=store.types[T + "Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0),
        ),
    )  # fmt: skip
    raw = _serialize(
        store, store.types["tf2_msgs/msg/TFMessage"](transforms=[tr]), "tf2_msgs/msg/TFMessage", False
    )
    buf, s, e = _join([raw, raw[:-9]])
    msg, *_rest, ok = decode_tf(buf, s, e, ros1=False)
    assert ok.tolist() == [True, False]
    assert msg.tolist() == [0]


def test_transforms_are_grouped_by_their_name_bytes() -> None:
    """The hash grouping of tf transforms by (frame_id, child_frame_id) agrees with grouping the
    bytes themselves, and the byte check refuses a grouping that puts different names together."""
    from impercept.read.ros.bulk import BulkTf  # noqa: PLC0415
    from impercept.read.ros.tf_cdr import name_hashes, same_names  # noqa: PLC0415

    names = [b"base_link", b"link_1", b"link_2", b"link_10", b"link_1", b"", b"a"]
    pairs = [(0, 1), (1, 2), (1, 3), (0, 1), (2, 4), (5, 6), (6, 5), (1, 2), (3, 1)]
    buf_parts, f0, fl, c0, cl, at = [], [], [], [], [], 0
    for a, b in pairs:
        for name, starts, lengths in ((names[a], f0, fl), (names[b], c0, cl)):
            starts.append(at)
            lengths.append(len(name))
            buf_parts.append(name)
            at += len(name)
    buf = np.frombuffer(b"".join(buf_parts), dtype=np.uint8)
    arrays = [np.asarray(x, dtype=np.int64) for x in (f0, fl, c0, cl)]
    hashes = name_hashes(buf, *arrays)
    _h, first, inverse = np.unique(hashes, return_index=True, return_inverse=True)
    assert same_names(buf, *arrays, first[inverse.reshape(-1)])
    _u, first_b, inverse_b = BulkTf._distinct_rows(buf, *arrays)
    want = [(names[a], names[b]) for a, b in pairs]
    for grouping in (first[inverse.reshape(-1)], first_b[inverse_b]):
        got = [want[int(r)] for r in grouping]
        assert got == want  # each transform's group representative has its very names
    wrong = np.zeros(len(pairs), dtype=np.int64)  # everything grouped with the first transform
    assert not same_names(buf, *arrays, wrong)
