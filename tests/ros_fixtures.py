"""One simulated recording written in the layouts real robots record, with the rosbags writers.

The recording is the weighing machine (impercept.simulate) at 100 Hz: tip positions ``p`` and
the force ``f`` the tip applies, both in the robot's base frame ``base_link``. It is expressed as

- ``arm``: what a 6-DoF arm with a Net F/T sensor records (ROS 1, ROS 2 sqlite3, ROS 2 mcap,
  MCAP with ROS 1 channels, MCAP with JSON channels):
  ``/joint_states`` (6 joints), ``/tip_pose`` (PoseStamped in base_link), ``/netft_data``
  (WrenchStamped in ``link_ft`` at every sample), ``/forcetorque`` (the same wrench re-published,
  every third message over the middle of the log), ``/tf`` (base_link -> link_1 .. link_6, time
  varying, every sample) and ``/tf_static`` (map -> base_link, link_6 -> link_ft, link_ft ->
  link_probe). The sensor frame is turned 180 degrees about base_link's x axis (and turns a
  little about its own z over the log); the wrench is the force ON the sensor, -R^T f.
- ``tf_only``: the wrench and the tf tree, nothing else; ``tf_late``: the same with /tf starting
  a quarter into the log (the robot's state publisher started late).
- ``pose_only``: ``/tip_pose`` and the wrench in link_ft, no tf (the pose's orientation is the
  sensor's: ``[ros] tip_frame = "link_ft"`` says so).
- ``transform_only``: ``/tool_pose`` (TransformStamped base_link -> tool0) and the wrench in tool0.
- ``unsorted``: ``arm`` with the wrench's messages written out of header-stamp order.
- ``reaction_csv``: a CSV with other column names, positions in mm and the reaction force.
- ``two_files``: a force CSV and a pose CSV, each with its own time column.

Every edge of the chain is exact at the sample times (tf is published at every sample), so each
layout must give the base-frame CSV's numbers up to rounding.
"""

from __future__ import annotations

import csv
import dataclasses
import json
import shutil
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
from mcap.writer import Writer as McapWriter
from numpy.typing import NDArray
from rosbags.rosbag1 import Writer as Writer1
from rosbags.rosbag2 import StoragePlugin
from rosbags.rosbag2 import Writer as Writer2
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from scipy.spatial.transform import Rotation

from impercept.simulate.log import SimulatedLog
from impercept.simulate.weighing_machine import simulate_weighing_machine

__all__ = ["ArmScene", "arm_chain", "arm_scene", "write_arm_bag", "write_reaction_csv", "write_two_files"]

JOINTS = tuple(f"joint_{i}" for i in range(1, 7))
LINKS = ("base_link", *(f"link_{i}" for i in range(1, 7)))
PROBE_OFFSET = np.array([0.0, 0.0, 0.05])
"""link_ft -> link_probe: the probe's tip 5 cm along the sensor's z."""
MAP_TO_BASE = (np.array([1.5, -0.4, 0.0]), Rotation.from_euler("z", 30, degrees=True))
"""map -> base_link: the robot stands somewhere in the room, turned 30 degrees."""
LINK6_TO_FT = (np.array([0.0, 0.0, 0.02]), Rotation.from_euler("z", 45, degrees=True))
"""link_6 -> link_ft: the sensor bolted to the flange, turned 45 degrees about the flange axis."""

T2 = "geometry_msgs/msg/"


@dataclasses.dataclass(frozen=True)
class ArmScene:
    """The recording and the transforms every layout is built from, at the sample times."""

    sim: SimulatedLog
    stamps_ns: NDArray[np.int64]
    r_ft: Rotation
    """R_base_ft(t): the sensor frame in base_link."""
    link_poses: list[tuple[NDArray[np.float64], Rotation]]
    """T_parent_child(t) of base_link -> link_1, ..., link_5 -> link_6."""
    joint_angles: NDArray[np.float64]
    """(N, 6) what /joint_states says (not the Mini-Robot's kinematics)."""

    @property
    def wrench_ft(self) -> NDArray[np.float64]:
        """The force ON the sensor in link_ft: -R_base_ft^T f."""
        out: NDArray[np.float64] = -self.r_ft.inv().apply(self.sim.f_N)
        return out

    @property
    def p_ft(self) -> NDArray[np.float64]:
        """link_ft's origin in base_link: the tip minus the probe offset turned into base_link."""
        out: NDArray[np.float64] = self.sim.p_r_m - self.r_ft.apply(PROBE_OFFSET)
        return out


def arm_scene(seed: int = 4, period_s: float = 0.01) -> ArmScene:
    """The weighing machine at 100 Hz and a 6-joint chain that puts link_probe at its tip."""
    sim = simulate_weighing_machine(seed, period_s=period_s)
    stamps = np.asarray(np.round(sim.time_s * 1e9), dtype=np.int64) + 1_700_000_000 * 10**9
    r_ft, poses, q = arm_chain(sim.time_s, sim.p_r_m)
    return ArmScene(sim, stamps, r_ft, poses, q)


def arm_chain(
    t: NDArray[np.float64], tip: NDArray[np.float64]
) -> tuple[Rotation, list[tuple[NDArray[np.float64], Rotation]], NDArray[np.float64]]:
    """(R_base_ft, T_parent_child of base_link -> link_1 .. link_5 -> link_6, joint angles (N, 6))
    at times ``t`` of a 6-joint chain whose link_probe is at ``tip`` (N, 3) in base_link."""
    n = t.shape[0]
    # the sensor: 180 degrees about x, and a slow turn about its own z
    r_ft = Rotation.from_euler("x", 180, degrees=True) * Rotation.from_rotvec(
        np.column_stack([np.zeros(n), np.zeros(n), 0.3 * np.sin(0.4 * t)])
    )
    q = np.column_stack([0.2 * np.sin(0.3 * t + k) + 0.1 * k for k in range(6)])
    axes = ("z", "y", "y", "x", "y", "z")
    offsets = [np.array([0.0, 0.0, 0.1]), np.array([0.0, 0.0, 0.3]), np.array([0.3, 0.0, 0.0]),
               np.array([0.1, 0.0, 0.0]), np.array([0.0, 0.0, 0.1])]  # fmt: skip
    poses: list[tuple[NDArray[np.float64], Rotation]] = []
    p_acc, r_acc = np.zeros((n, 3)), Rotation.identity(n)
    for k in range(5):  # joints 1..5: any motion
        rot = Rotation.from_euler(axes[k], q[:, k : k + 1])
        poses.append((np.tile(offsets[k], (n, 1)), rot))
        p_acc, r_acc = p_acc + r_acc.apply(offsets[k]), r_acc * rot
    # joint 6 closes the chain: T_5_6 = T_base_5^-1 T_base_6, T_base_6 = T_base_ft T_6_ft^-1
    r6 = r_ft * LINK6_TO_FT[1].inv()
    p6 = tip - r_ft.apply(PROBE_OFFSET) - r6.apply(LINK6_TO_FT[0])
    poses.append((r_acc.inv().apply(p6 - p_acc), r_acc.inv() * r6))
    return r_ft, poses, q


TF_MSG = "geometry_msgs/TransformStamped[] transforms\n"


def _store(ros1: bool = False) -> Any:
    """ROS 2 Humble's types, or ROS 1 Noetic's (Header with seq) plus tf2_msgs/TFMessage."""
    if not ros1:
        return get_typestore(Stores.ROS2_HUMBLE)
    store = get_typestore(Stores.ROS1_NOETIC)
    store.register(get_types_from_msg(TF_MSG, "tf2_msgs/msg/TFMessage"))
    return store


class _Msgs:
    """Message constructors of a typestore."""

    def __init__(self, store: Any) -> None:
        self.t = store.types
        self.ros1 = "seq" in dict(store.fielddefs["std_msgs/msg/Header"][1])
        self.seq = 0

    def header(self, ns: int, frame: str) -> Any:
        stamp = self.t["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=ns % 10**9)
        if self.ros1:
            self.seq += 1
            return self.t["std_msgs/msg/Header"](seq=self.seq, stamp=stamp, frame_id=frame)
        return self.t["std_msgs/msg/Header"](stamp=stamp, frame_id=frame)

    def vec(self, v: NDArray[np.float64]) -> Any:
        return self.t[T2 + "Vector3"](x=float(v[0]), y=float(v[1]), z=float(v[2]))

    def quat(self, q: NDArray[np.float64]) -> Any:
        return self.t[T2 + "Quaternion"](x=float(q[0]), y=float(q[1]), z=float(q[2]), w=float(q[3]))

    def transform(
        self, ns: int, parent: str, child: str, p: NDArray[np.float64], q: NDArray[np.float64]
    ) -> Any:
        tr = self.t[T2 + "Transform"](translation=self.vec(p), rotation=self.quat(q))
        return self.t[T2 + "TransformStamped"](
            header=self.header(ns, parent), child_frame_id=child, transform=tr
        )

    def wrench(self, ns: int, frame: str, f: NDArray[np.float64]) -> Any:
        w = self.t[T2 + "Wrench"](force=self.vec(f), torque=self.vec(np.zeros(3)))
        return self.t[T2 + "WrenchStamped"](header=self.header(ns, frame), wrench=w)

    def pose(self, ns: int, frame: str, p: NDArray[np.float64], q: NDArray[np.float64]) -> Any:
        point = self.t[T2 + "Point"](x=float(p[0]), y=float(p[1]), z=float(p[2]))
        pose = self.t[T2 + "Pose"](position=point, orientation=self.quat(q))
        return self.t[T2 + "PoseStamped"](header=self.header(ns, frame), pose=pose)

    def joints(self, ns: int, q: NDArray[np.float64]) -> Any:
        return self.t["sensor_msgs/msg/JointState"](
            header=self.header(ns, ""), name=list(JOINTS), position=np.asarray(q, dtype=np.float64),
            velocity=np.zeros(0), effort=np.zeros(0),
        )  # fmt: skip

    def tf(self, transforms: list[Any]) -> Any:
        return self.t["tf2_msgs/msg/TFMessage"](transforms=transforms)


_TYPES = {
    "/joint_states": "sensor_msgs/msg/JointState",
    "/tip_pose": T2 + "PoseStamped",
    "/netft_data": T2 + "WrenchStamped",
    "/forcetorque": T2 + "WrenchStamped",
    "/tf": "tf2_msgs/msg/TFMessage",
    "/tf_static": "tf2_msgs/msg/TFMessage",
    "/tool_pose": T2 + "TransformStamped",
}


def _arm_messages(scene: ArmScene, layout: str, m: _Msgs) -> Iterator[tuple[str, int, Any]]:
    """(topic, log time [ns], message) in the order a recorder writes them."""
    n = scene.stamps_ns.shape[0]
    ns = scene.stamps_ns.tolist()
    wrench = scene.wrench_ft
    q_ft = scene.r_ft.as_quat()
    if layout in {"arm", "tf_only", "unsorted", "tf_late"}:
        statics = [
            m.transform(ns[0], "map", "base_link", MAP_TO_BASE[0], MAP_TO_BASE[1].as_quat()),
            m.transform(ns[0], "link_6", "link_ft", LINK6_TO_FT[0], LINK6_TO_FT[1].as_quat()),
            m.transform(ns[0], "link_ft", "link_probe", PROBE_OFFSET, np.array([0.0, 0.0, 0.0, 1.0])),
        ]
        yield "/tf_static", ns[0], m.tf(statics)
    links = [(p, r.as_quat()) for p, r in scene.link_poses]
    sub = set(range(n // 5, 4 * n // 5, 3))
    order = list(range(n))
    if layout == "unsorted":  # a driver that publishes late now and then: header stamps out of log order
        rng = np.random.default_rng(1)
        for k in rng.choice(n - 1, size=n // 10, replace=False).tolist():
            order[k], order[k + 1] = order[k + 1], order[k]
    for k in range(n):
        t = ns[k]
        if layout in {"arm", "tf_only", "unsorted"} or (layout == "tf_late" and k >= n // 4):
            yield (
                "/tf",
                t,
                m.tf(
                    [m.transform(t, LINKS[j], LINKS[j + 1], links[j][0][k], links[j][1][k]) for j in range(6)]
                ),
            )
        if layout in {"arm", "unsorted"}:
            yield "/joint_states", t, m.joints(t, scene.joint_angles[k])
        if layout in {"arm", "unsorted", "pose_only"}:
            yield "/tip_pose", t, m.pose(t, "base_link", scene.sim.p_r_m[k], q_ft[k])
        if layout == "transform_only":
            yield "/tool_pose", t, m.transform(t, "base_link", "tool0", scene.sim.p_r_m[k], q_ft[k])
            yield "/netft_data", t, m.wrench(t, "tool0", wrench[k])
            continue
        j = order[k]  # in "unsorted", the wrench stamped ns[j] is logged at ns[k]
        yield "/netft_data", t, m.wrench(ns[j], "link_ft", wrench[j])
        if layout in {"arm", "unsorted"} and k in sub:
            yield "/forcetorque", t, m.wrench(t, "link_ft", wrench[k])


def _as_json(msg: Any, *, nsec: bool) -> Any:
    """A rosbags message as the JSON a bridge writes: objects by field name, arrays as lists;
    ``nsec``: stamps as {"sec", "nsec"} (ROS 1 bridges), else {"sec", "nanosec"}."""
    if isinstance(msg, np.ndarray):
        return msg.tolist()
    if isinstance(msg, list):
        return [_as_json(v, nsec=nsec) for v in msg]
    if not dataclasses.is_dataclass(msg):
        return msg
    out = {f.name: _as_json(getattr(msg, f.name), nsec=nsec) for f in dataclasses.fields(msg)}
    if nsec and "nanosec" in out:
        out["nsec"] = out.pop("nanosec")
    return out


def _write_mcap(messages: list[tuple[str, int, Any]], path: Path, store: Any, encoding: str) -> Path:
    """The messages as a standalone MCAP file, ``encoding`` "ros1" (ros1msg schemas from the
    typestore, ROS 1 serialisation) or "json" (/tf with ROS 1 style nsec stamps, the rest nanosec)."""
    path.unlink(missing_ok=True)
    with path.open("wb") as fh:
        w = McapWriter(fh)
        w.start(profile="ros1" if encoding == "ros1" else "", library="impercept tests")
        ids = {}
        for topic in dict.fromkeys(topic for topic, _t, _msg in messages):
            typ = _TYPES[topic]
            name = typ.replace("/msg/", "/")
            if encoding == "ros1":
                text, _md5 = store.generate_msgdef(typ, ros_version=1)
                sid = w.register_schema(name=name, encoding="ros1msg", data=text.encode())
            else:
                schema = {"title": name, "type": "object"}
                sid = w.register_schema(name=name, encoding="jsonschema", data=json.dumps(schema).encode())
            ids[topic] = w.register_channel(topic=topic, message_encoding=encoding, schema_id=sid)
        for k, (topic, t, msg) in enumerate(messages):
            if encoding == "ros1":
                data = store.serialize_ros1(msg, _TYPES[topic])
            else:
                data = json.dumps(_as_json(msg, nsec=topic == "/tf")).encode()
            w.add_message(ids[topic], log_time=t, publish_time=t, data=data, sequence=k)
        w.finish()  # type: ignore[no-untyped-call]
    return path


def write_arm_bag(scene: ArmScene, path: Path, *, layout: str = "arm", storage: str = "ros1") -> Path:
    """The scene as a ROS 1 bag (storage "ros1"), a ROS 2 bag folder ("sqlite3", "mcap"), or a
    standalone MCAP file with ROS 1 channels ("mcap-ros1") or JSON channels ("mcap-json")."""
    store = _store(ros1=storage in ("ros1", "mcap-ros1"))
    m = _Msgs(store)
    messages = list(_arm_messages(scene, layout, m))
    if storage in ("mcap-ros1", "mcap-json"):
        return _write_mcap(messages, path, store, storage.removeprefix("mcap-"))
    topics = list(dict.fromkeys(topic for topic, _t, _msg in messages))
    if storage == "ros1":
        path.unlink(missing_ok=True)
        with Writer1(path) as w:
            conns = {}
            for topic in topics:
                latch = {"latching": 1} if topic == "/tf_static" else {}
                conns[topic] = w.add_connection(topic, _TYPES[topic], typestore=store, **latch)
            # /tf from two publishers, as a ROS 1 bag records it: one connection each
            relay = (
                w.add_connection("/tf", _TYPES["/tf"], typestore=store, callerid="/tf_relay")
                if "/tf" in conns
                else None
            )
            for i, (topic, t, msg) in enumerate(messages):
                con = relay if topic == "/tf" and relay is not None and i % 2 else conns[topic]
                w.write(con, t, store.serialize_ros1(msg, _TYPES[topic]))
        return path
    shutil.rmtree(path, ignore_errors=True)
    plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
    with Writer2(path, version=9, storage_plugin=plugin) as w2:
        conns = {topic: w2.add_connection(topic, _TYPES[topic], typestore=store) for topic in topics}
        for topic, t, msg in messages:
            w2.write(conns[topic], t, store.serialize_cdr(msg, _TYPES[topic]))
    return path


def write_reaction_csv(scene: ArmScene, path: Path) -> Path:
    """Another lab's CSV: ``t [s];X [mm];...;Fx [N]`` with ``;`` between, positions in mm and the
    reaction force on the tool (the opposite of the force the tip applies)."""
    lines = ["t [s];X [mm];Y [mm];Z [mm];Fx [N];Fy [N];Fz [N]"]
    p_mm = scene.sim.p_r_m * 1000.0
    f = -scene.sim.f_N
    for k, t in enumerate(scene.sim.time_s.tolist()):
        lines.append(";".join([f"{t:.6f}", *map(repr, p_mm[k].tolist()), *map(repr, f[k].tolist())]))
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def write_two_files(
    scene: ArmScene, force_path: Path, pose_path: Path, *, pose_every: int = 1
) -> tuple[Path, Path]:
    """A force CSV (time_s, fx_N..fz_N) and a pose CSV (time_s, x_m..z_m), both in the base
    frame, each file with its own time column: the pose at every ``pose_every``-th sample."""
    t = scene.sim.time_s
    f = scene.sim.f_N
    rows = [
        "time_s,fx_N,fy_N,fz_N",
        *(f"{t[k]:.6f}," + ",".join(map(repr, f[k].tolist())) for k in range(t.shape[0])),
    ]
    force_path.write_text("\n".join(rows) + "\n", encoding="utf-8")
    p = scene.sim.p_r_m
    rows = [
        "time_s,x_m,y_m,z_m",
        *(f"{t[k]:.6f}," + ",".join(map(repr, p[k].tolist())) for k in range(0, t.shape[0], pose_every)),
    ]
    pose_path.write_text("\n".join(rows) + "\n", encoding="utf-8")
    return force_path, pose_path


def base_csv(scene: ArmScene, path: Path) -> Path:
    """The base-frame CSV every layout is compared with (INTERFACE.md's columns)."""
    scene.sim.write_csv(path)
    return path


def assert_same_segment_tables(got_csv: str, want_csv: str, rtol: float) -> None:
    """Two segments.csv texts: the same header, the same empty cells, the same infinities (k_env
    of a rigid direction), every other number within ``rtol`` relative."""

    def numbers(text: str) -> tuple[list[str], NDArray[np.float64]]:
        rows = list(csv.reader(text.splitlines()))

        def num(x: str) -> float:
            try:
                return float(x)
            except ValueError:
                return float("nan")

        return rows[0], np.array([[num(x) for x in r] for r in rows[1:]])

    head_g, g = numbers(got_csv)
    head_w, w = numbers(want_csv)
    assert head_g == head_w
    assert g.shape == w.shape
    np.testing.assert_array_equal(np.isnan(g), np.isnan(w))
    np.testing.assert_array_equal(g[np.isinf(w)], w[np.isinf(w)])
    ok = np.isfinite(w)
    rel = np.abs(g[ok] - w[ok]) / np.maximum(np.abs(w[ok]), 1e-9)
    assert rel.max() <= rtol, f"max relative difference {rel.max():.3g}"
