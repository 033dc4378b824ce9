"""Reading a ROS recording with tf against a plain rosbags read of the same file, side by side.

1. An hour at 1 kHz (``--minutes``, default 60; built once, cached in bench/.cache/): a ROS 2
   sqlite3 bag of bench_long's recording (consecutive weighing-machine runs) as a 6-DoF arm
   records it: /netft_data (WrenchStamped in link_ft, the force ON the sensor) at 1 kHz, /tf
   through the arm chain (base_link -> link_1 .. link_6, six transforms a message) at 100 Hz,
   /tf_static (map -> base_link, link_6 -> link_ft, link_ft -> link_probe); positions from tf.
   ``read_log`` end to end against a loop over rosbags' ``messages()`` (what bench_long's ROS 2
   figure is measured against), and against a loop that also deserialises each message
   (``--deserialize``).
2. The short arm layout of tests/ros_fixtures.py (7.2 s at ``--period``, ROS 2 sqlite3 and ROS 1,
   every topic): read_log against a loop that deserialises every message (``--no-short`` skips it).

    python -m bench.bench_ros_frames [--minutes 60] [--deserialize] [--no-short] [--period 0.001]
"""

from __future__ import annotations

import argparse
import shutil
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray
from rosbags.highlevel import AnyReader

from bench.bench_long import CACHE, EPOCH_NS, _recording, place_bag
from impercept.read import read_log
from impercept.read.ros.types import typestore

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from ros_fixtures import (
    LINK6_TO_FT,
    LINKS,
    MAP_TO_BASE,
    PROBE_OFFSET,
    _Msgs,
    arm_chain,
    arm_scene,
    write_arm_bag,
)

TF, WRENCH = "tf2_msgs/msg/TFMessage", "geometry_msgs/msg/WrenchStamped"
TF_EVERY = 10
"""/tf at 1 kHz / 10 = 100 Hz."""


def _plain(path: Path, *, deserialize: bool = True) -> int:
    n = 0
    with AnyReader([path], default_typestore=typestore()) as r:
        for con, _ns, raw in r.messages():
            if deserialize:
                r.deserialize(raw, con.msgtype)
            n += 1
    return n


def _sentinels(count: int, base: float) -> NDArray[np.float64]:
    return base + np.arange(count, dtype=np.float64) * 0.5


def _template(store: Any, typ: str, msg: Any, floats: NDArray[np.float64], secs: list[int]) -> tuple[
    bytes, list[int], list[int]
]:  # fmt: skip
    """A message serialised with sentinel floats and stamps, and where each sentinel float and
    each stamp's sec sits in the bytes (nanosec follows sec)."""
    raw = bytes(store.serialize_cdr(msg, typ))
    where_f = [raw.index(np.float64(v).tobytes()) for v in floats.tolist()]
    where_s = [
        raw.index(np.int32(s).tobytes() + np.uint32(123456789 + i).tobytes()) for i, s in enumerate(secs)
    ]
    return raw, where_f, where_s


def _blobs(
    raw: bytes, where_f: list[int], where_s: list[int], ns: NDArray[np.int64], vals: NDArray[np.float64]
) -> NDArray[np.uint8]:
    """(N, size) messages: the template with each message's stamps (N,) and floats (N, F) put in."""
    n = ns.shape[0]
    out = np.tile(np.frombuffer(raw, dtype=np.uint8), (n, 1))
    sec = (ns // 10**9).astype("<i4").view(np.uint8).reshape(n, 4)
    nsec = (ns % 10**9).astype("<u4").view(np.uint8).reshape(n, 4)
    for at in where_s:
        out[:, at : at + 4], out[:, at + 4 : at + 8] = sec, nsec
    for j, at in enumerate(where_f):
        out[:, at : at + 8] = np.ascontiguousarray(vals[:, j]).astype("<f8").view(np.uint8).reshape(n, 8)
    return out


def _long_messages(minutes: float) -> tuple[list[tuple[str, NDArray[np.int64], NDArray[np.uint8]]], bytes]:
    """(topic, log times, (N, size) CDR) of /netft_data and /tf, and /tf_static's one message,
    each layout checked against rosbags' serialiser on its first messages."""
    store = typestore()
    m = _Msgs(store)
    t, p, f = _recording(minutes)
    ns = EPOCH_NS + np.round(t * 1e9).astype(np.int64)
    r_ft, poses, _q = arm_chain(t, p)
    wrench = -r_ft.inv().apply(f)  # the force ON the sensor, in link_ft
    sent = _sentinels(3, 1001.0)
    msg = m.wrench(EPOCH_NS + 123456789, "link_ft", sent)
    w_raw, w_f, w_s = _template(store, WRENCH, msg, sent, [EPOCH_NS // 10**9])
    w_blobs = _blobs(w_raw, w_f, w_s, ns, wrench)
    k = np.arange(0, t.shape[0], TF_EVERY)
    sent = _sentinels(42, 2001.0)
    trs = [
        m.transform(
            EPOCH_NS + 123456789 + j,
            LINKS[j],
            LINKS[j + 1],
            sent[7 * j : 7 * j + 3],
            sent[7 * j + 3 : 7 * j + 7],
        )
        for j in range(6)
    ]
    tf_raw, tf_f, tf_s = _template(store, TF, m.tf(trs), sent, [EPOCH_NS // 10**9] * 6)
    tf_vals = np.column_stack([np.column_stack([pj[k], rj[k].as_quat()]) for pj, rj in poses])
    tf_blobs = _blobs(tf_raw, tf_f, tf_s, ns[k], tf_vals)
    for i in range(3):  # the same bytes as rosbags serialises
        ref = m.wrench(int(ns[i]), "link_ft", wrench[i])
        assert bytes(store.serialize_cdr(ref, WRENCH)) == w_blobs[i].tobytes(), "wrench layout differs"
        j = int(k[i])
        ref = m.tf(
            [
                m.transform(int(ns[j]), LINKS[e], LINKS[e + 1], poses[e][0][j], poses[e][1][j].as_quat())
                for e in range(6)
            ]
        )
        assert bytes(store.serialize_cdr(ref, TF)) == tf_blobs[i].tobytes(), "tf layout differs"
    static = m.tf([
        m.transform(int(ns[0]), "map", "base_link", MAP_TO_BASE[0], MAP_TO_BASE[1].as_quat()),
        m.transform(int(ns[0]), "link_6", "link_ft", LINK6_TO_FT[0], LINK6_TO_FT[1].as_quat()),
        m.transform(int(ns[0]), "link_ft", "link_probe", PROBE_OFFSET, np.array([0.0, 0.0, 0.0, 1.0])),
    ])  # fmt: skip
    return [("/netft_data", ns, w_blobs), ("/tf", ns[k], tf_blobs)], bytes(store.serialize_cdr(static, TF))


def build_long(minutes: float) -> Path:
    """The cached hour-long arm bag (ROS 2, sqlite3)."""
    from rosbags.rosbag2 import StoragePlugin  # noqa: PLC0415
    from rosbags.rosbag2 import Writer as Writer2  # noqa: PLC0415

    folder = CACHE / f"arm-tf-{minutes:g}min"
    if folder.exists():
        return folder
    t0 = time.perf_counter()
    streams, static = _long_messages(minutes)
    tmp = folder.with_name(folder.name + "-partial")
    shutil.rmtree(tmp, ignore_errors=True)
    CACHE.mkdir(parents=True, exist_ok=True)
    store = typestore()
    with Writer2(tmp, version=9, storage_plugin=StoragePlugin.SQLITE3) as w:
        conns = {
            "/tf_static": w.add_connection("/tf_static", TF, typestore=store),
            "/tf": w.add_connection("/tf", TF, typestore=store),
            "/netft_data": w.add_connection("/netft_data", WRENCH, typestore=store),
        }
        (_, w_ns, w_blobs), (_, tf_ns, tf_blobs) = streams
        w.write(conns["/tf_static"], int(w_ns[0]), static)
        tf_at = 0
        tf_list = tf_ns.tolist()
        for i, stamp in enumerate(w_ns.tolist()):  # in log-time order, as a recorder writes them
            if tf_at < len(tf_list) and tf_list[tf_at] <= stamp:
                w.write(conns["/tf"], stamp, tf_blobs[tf_at].tobytes())
                tf_at += 1
            w.write(conns["/netft_data"], stamp, w_blobs[i].tobytes())
    place_bag(tmp, folder)
    print(f"wrote {folder} in {time.perf_counter() - t0:.1f} s", flush=True)
    return folder


def long_run(minutes: float, deserialize: bool) -> None:
    path = build_long(minutes)
    read_log(Path(__file__).resolve().parents[1] / "sample_logs" / "weighing-machine-ros2")  # kernels loaded
    cfg = {"ros": {"base_frame": "base_link"}}
    t0, c0 = time.perf_counter(), time.process_time()
    n = _plain(path, deserialize=False)
    t_plain, c_plain = time.perf_counter() - t0, time.process_time() - c0
    t_deser = None
    if deserialize:
        t0 = time.perf_counter()
        _plain(path)
        t_deser = time.perf_counter() - t0
    t0, c0 = time.perf_counter(), time.process_time()
    rec = read_log(path, cfg)
    t_read, c_read = time.perf_counter() - t0, time.process_time() - c0
    print(
        f"{minutes:g} min, ROS 2 sqlite3, tf at 100 Hz + wrench at 1 kHz: {n:,} messages ({rec.n_samples:,} "
        f"samples): plain rosbags messages() {t_plain:.2f} s, read_log {t_read:.2f} s: "
        f"{t_read / t_plain:.2f}x (cpu {c_plain:.2f} s vs {c_read:.2f} s: {c_read / c_plain:.2f}x)",
        flush=True,
    )
    if t_deser is not None:
        print(
            f"  plain rosbags messages() + deserialize {t_deser:.2f} s: "
            f"read_log {t_read / t_deser:.2f}x of it"
        )


def short_run(period: float) -> None:
    scene = arm_scene(period_s=period)
    cfg = {"ros": {"base_frame": "base_link"}}
    with tempfile.TemporaryDirectory() as tmp:
        for storage in ("sqlite3", "ros1"):
            path = Path(tmp) / ("arm.bag" if storage == "ros1" else "arm")
            write_arm_bag(scene, path, storage=storage)
            t0 = time.perf_counter()
            n = _plain(path)
            t_plain = time.perf_counter() - t0
            t0 = time.perf_counter()
            rec = read_log(path, cfg)
            t_read = time.perf_counter() - t0
            print(
                f"{storage}: {n} messages ({rec.n_samples} samples): plain rosbags loop {t_plain:.2f} s "
                f"({n / t_plain:,.0f} msg/s), read_log {t_read:.2f} s: {t_read / t_plain:.2f}x"
            )


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--minutes", type=float, default=60.0, help="the long recording (0: none)")
    ap.add_argument(
        "--deserialize", action="store_true", help="also time rosbags deserialising every message"
    )
    ap.add_argument("--no-short", action="store_true")
    ap.add_argument("--period", type=float, default=1e-3)
    args = ap.parse_args()
    if args.minutes > 0:
        long_run(args.minutes, args.deserialize)
    if not args.no_short:
        short_run(args.period)


if __name__ == "__main__":
    main()
