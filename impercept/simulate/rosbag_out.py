"""Simulated logs as ROS 1 bags and ROS 2 bag folders, written with rosbags.

Topics as a ROS driver would record them: /tip/point (geometry_msgs/PointStamped, base frame) and
/ft_sensor/wrench (geometry_msgs/WrenchStamped, the force ON the sensor: the opposite of f),
stamped with the sample times.
"""

from __future__ import annotations

import dataclasses
import shutil
from pathlib import Path
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray
from rosbags.rosbag1 import Writer as Writer1
from rosbags.rosbag2 import StoragePlugin
from rosbags.rosbag2 import Writer as Writer2

from impercept.read.ros.types import typestore

__all__ = ["Samples", "write_ros1_bag", "write_ros2_bag"]


class Samples(Protocol):
    """What is written: a simulated log (impercept.simulate.log.SimulatedLog) or its like."""

    @property
    def time_s(self) -> NDArray[np.float64]: ...
    @property
    def p_r_m(self) -> NDArray[np.float64]: ...
    @property
    def f_N(self) -> NDArray[np.float64]: ...  # noqa: N802 - the log's own name
    def encoder_view(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]: ...


@dataclasses.dataclass(frozen=True)
class _Tip:
    time_s: NDArray[np.float64]
    p_r_m: NDArray[np.float64]
    f_N: NDArray[np.float64]

POINT, WRENCH = "geometry_msgs/msg/PointStamped", "geometry_msgs/msg/WrenchStamped"
ENCODERS = "impercept_msgs/msg/EncoderCounts"


def _messages(log: Samples | _Tip, store: Any):  # type: ignore[no-untyped-def]
    t = store.types
    header_t, time_t, vec_t, point_t = (
        t["std_msgs/msg/Header"],
        t["builtin_interfaces/msg/Time"],
        t["geometry_msgs/msg/Vector3"],
        t["geometry_msgs/msg/Point"],
    )
    for k in range(len(log.time_s)):
        ns = round(float(log.time_s[k]) * 1e9)
        header = header_t(stamp=time_t(sec=ns // 10**9, nanosec=ns % 10**9), frame_id="base")
        p, f = log.p_r_m[k].tolist(), log.f_N[k].tolist()
        point = t[POINT](header=header, point=point_t(x=p[0], y=p[1], z=p[2]))
        wrench = t[WRENCH](
            header=header,
            wrench=t["geometry_msgs/msg/Wrench"](
                force=vec_t(x=-f[0], y=-f[1], z=-f[2]), torque=vec_t(x=0.0, y=0.0, z=0.0)
            ),
        )
        yield ns, point, wrench


def write_ros2_bag(log: Samples, folder: Path, *, storage: str = "sqlite3") -> None:
    """A ROS 2 bag folder (metadata.yaml and one sqlite3 or mcap file)."""
    store = typestore()
    tmp = folder.with_name(f".{folder.name}.partial")
    shutil.rmtree(tmp, ignore_errors=True)
    plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
    with Writer2(tmp, version=9, storage_plugin=plugin) as w:
        c_point = w.add_connection("/tip/point", POINT, typestore=store)
        c_wrench = w.add_connection("/ft_sensor/wrench", WRENCH, typestore=store)
        for ns, point, wrench in _messages(log, store):
            w.write(c_point, ns, store.serialize_cdr(point, POINT))
            w.write(c_wrench, ns, store.serialize_cdr(wrench, WRENCH))
    if folder.exists():
        shutil.rmtree(folder)
    # the storage file is named after the folder it was written in
    for f in tmp.iterdir():
        if f.name.startswith(tmp.name):
            f.rename(tmp / f.name.replace(tmp.name, folder.name, 1))
    meta = tmp / "metadata.yaml"
    meta.write_text(meta.read_text().replace(tmp.name, folder.name))
    tmp.rename(folder)


def write_ros1_bag(log: Samples, path: Path, *, encoders: bool = False) -> None:
    """A ROS 1 bag with the message definitions embedded. ``encoders``: as the Mini-Robot records
    it, /joint_encoders (impercept_msgs/EncoderCounts) and the wrench in the sensor frame."""
    store = typestore()
    tmp = path.with_name(f".{path.name}.partial")
    tmp.unlink(missing_ok=True)
    with Writer1(tmp) as w:
        c_wrench = w.add_connection("/ft_sensor/wrench", WRENCH, typestore=store)
        if encoders:
            c_enc = w.add_connection("/joint_encoders", ENCODERS, typestore=store)
            counts, f_sensor = log.encoder_view()
            view = _Tip(log.time_s, log.p_r_m, f_sensor)
            enc_t, header_t, time_t = (
                store.types[ENCODERS],
                store.types["std_msgs/msg/Header"],
                store.types["builtin_interfaces/msg/Time"],
            )
            for k, (ns, _point, wrench) in enumerate(_messages(view, store)):
                header = header_t(stamp=time_t(sec=ns // 10**9, nanosec=ns % 10**9), frame_id="base")
                enc = enc_t(header=header, counts=counts[k].astype(np.int64))
                w.write(c_enc, ns, store.serialize_ros1(enc, ENCODERS))
                w.write(c_wrench, ns, store.serialize_ros1(wrench, WRENCH))
        else:
            c_point = w.add_connection("/tip/point", POINT, typestore=store)
            for ns, point, wrench in _messages(log, store):
                w.write(c_point, ns, store.serialize_ros1(point, POINT))
                w.write(c_wrench, ns, store.serialize_ros1(wrench, WRENCH))
    tmp.replace(path)
