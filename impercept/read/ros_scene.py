"""A ROS recording as a robot records it: several candidate streams, frames and a tf tree, turned
into one force stream and one position stream in one base frame.

Every topic of a type impercept understands is decoded (rosbags, any ROS 1 or ROS 2 file), its
connections merged, its messages taken in header-stamp order:

- force: geometry_msgs/WrenchStamped (the force ON the sensor, negated unless ``force_sign = 1``);
- positions, in this order of preference (the first class with a usable stream is used):
  1. impercept_msgs/EncoderCounts (the Mini-Robot's encoders, through the kinematics profile);
  2. sensor_msgs/JointState whose joints match the kinematics profile: the joints named in
     ``[ros] joints`` where given, else exactly the profile's joint count (3). A JointState that
     does not match is skipped with a note, never fed to the profile's kinematics;
  3. tf (``/tf``, ``/tf_static``): the tip frame is ``[ros] tip_frame``, else the leaf below the
     wrench's ``header.frame_id``, else that frame; the base is ``[ros] base_frame``, else the
     root of the tree;
  4. geometry_msgs/PoseStamped, TransformStamped, PointStamped, nav_msgs/Odometry.
- force frame: each wrench is turned from its ``header.frame_id`` into the base frame, by tf, or
  by the orientation of the pose stream where the wrench is in the pose's own frame (the
  ``child_frame_id`` of a TransformStamped or Odometry, or ``[ros] tip_frame`` for a
  PoseStamped); a frame that cannot be related to the base is used as it is, with a warning.
  What was done goes to report.json as ``input.force_frame`` {from, to, how}.

Choosing among candidates of one kind (two wrench topics, two poses): the stream covering the
most of the other stream's time span, then the one with the most messages; the choice, the
alternatives and the config lines that fix it go to the warnings (stderr and report.json) and to
``input.choice``.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray
from rosbags.highlevel import AnyReader

from impercept.errors import InputError
from impercept.read.align import streams_from_topics
from impercept.read.records import Streams
from impercept.read.tf_tree import Edge, TfBuilder, TfTree, frame_name

__all__ = ["POSE_TYPES", "Choice", "Scene", "Topic", "choose", "read_scene", "scene_streams"]

WRENCH = "geometry_msgs/WrenchStamped"
ENCODERS = "impercept_msgs/EncoderCounts"
JOINTS = "sensor_msgs/JointState"
TF = "tf2_msgs/TFMessage"
POSE_TYPES = (
    "geometry_msgs/PoseStamped",
    "geometry_msgs/TransformStamped",
    "geometry_msgs/PointStamped",
    "nav_msgs/Odometry",
)
_VALUE = {
    WRENCH: (("wrench", "force"), None),
    "geometry_msgs/PoseStamped": (("pose", "position"), ("pose", "orientation")),
    "geometry_msgs/TransformStamped": (("transform", "translation"), ("transform", "rotation")),
    "geometry_msgs/PointStamped": (("point",), None),
    "nav_msgs/Odometry": (("pose", "pose", "position"), ("pose", "pose", "orientation")),
}
_IDENTITY = np.array([0.0, 0.0, 0.0, 1.0])


@dataclasses.dataclass
class Topic:
    """One topic's messages in header-stamp order (log time where a stamp is unset)."""

    name: str
    type: str
    stamps_ns: NDArray[np.int64]
    frame_id: str = ""
    child_frame_id: str = ""
    vector: NDArray[np.float64] | None = None
    """(N, 3): force, point or position."""
    rotation: NDArray[np.float64] | None = None
    """(N, 4) x y z w: the pose's orientation (PoseStamped, TransformStamped, Odometry)."""
    joint_names: tuple[str, ...] = ()
    joints: NDArray[np.float64] | None = None
    """(N, J) JointState positions or (N, 3) encoder counts."""
    connections: int = 1

    @property
    def count(self) -> int:
        return int(self.stamps_ns.shape[0])

    @property
    def span_ns(self) -> tuple[int, int]:
        return (int(self.stamps_ns[0]), int(self.stamps_ns[-1])) if self.count else (0, 0)


@dataclasses.dataclass
class Scene:
    """What a recording holds: its usable topics, the other topics' types, and its tf tree."""

    path: Path
    topics: dict[str, Topic]
    others: dict[str, str]
    """topic -> type of the topics that are not used (listed in messages)."""
    tf: TfTree | None
    tf_topics: dict[str, int]
    """/tf, /tf_static: how many messages each had."""

    def of_type(self, *types: str) -> list[Topic]:
        return [t for _n, t in sorted(self.topics.items()) if t.type in types]

    def listing(self) -> str:
        every = {**{n: t.type for n, t in self.topics.items()}, **self.others}
        return ", ".join(f"{n} ({ty})" for n, ty in sorted(every.items())) or "none"


def _ros_type(name: str) -> str:
    return name.replace("/msg/", "/")


def _attr(msg: Any, path: Sequence[str]) -> Any:
    for key in path:
        msg = getattr(msg, key)
    return msg


def _stamp(msg: Any) -> int:
    """header.stamp [ns] of a ROS 1 or ROS 2 message; 0 when absent or unset."""
    try:
        st = msg.header.stamp
    except AttributeError:
        return 0
    return int(st.sec) * 1_000_000_000 + int(getattr(st, "nanosec", getattr(st, "nsec", 0)))


def _xyz(v: Any) -> tuple[float, float, float]:
    return float(v.x), float(v.y), float(v.z)


def _xyzw(q: Any) -> tuple[float, float, float, float]:
    return float(q.x), float(q.y), float(q.z), float(q.w)


@dataclasses.dataclass
class _Collect:
    type: str
    stamps: list[int] = dataclasses.field(default_factory=list)
    values: list[Any] = dataclasses.field(default_factory=list)
    rotations: list[Any] = dataclasses.field(default_factory=list)
    frame_id: str | None = None
    child: str = ""
    names: tuple[str, ...] | None = None
    connections: int = 0


def read_scene(path: Path, cfg: Mapping[str, Any], typestore: Any) -> Scene:  # noqa: C901, PLR0912
    """Every usable topic of a ROS 1 bag, ROS 2 bag or ROS-encoded MCAP, through rosbags.
    ``cfg``: the ``[ros]`` table (time, force_field, position_field)."""
    time_source = str(cfg.get("time", "header"))
    force_field = tuple(str(cfg["force_field"]).split(".")) if cfg.get("force_field") else None
    position_field = tuple(str(cfg["position_field"]).split(".")) if cfg.get("position_field") else None
    got: dict[str, _Collect] = {}
    others: dict[str, str] = {}
    tf = TfBuilder()
    tf_counts: dict[str, int] = {}
    try:
        with AnyReader([path], default_typestore=typestore) as reader:
            wanted = []
            for con in reader.connections:
                kind = _ros_type(con.msgtype)
                if kind in _VALUE or kind in (ENCODERS, JOINTS, TF):
                    c = got.setdefault(con.topic, _Collect(kind))
                    c.connections += 1
                    wanted.append(con)
                else:
                    others[con.topic] = kind
            for con, log_ns, raw in reader.messages(connections=wanted):
                msg = reader.deserialize(raw, con.msgtype)
                c = got[con.topic]
                if c.type == TF:
                    static = con.topic.rstrip("/").endswith("tf_static")
                    tf_counts[con.topic] = tf_counts.get(con.topic, 0) + 1
                    for tr in msg.transforms:
                        t = _stamp(tr) or log_ns
                        tf.add(tr.header.frame_id, tr.child_frame_id, t, _xyz(tr.transform.translation),
                               _xyzw(tr.transform.rotation), static=static)  # fmt: skip
                    continue
                head = _stamp(msg) if time_source == "header" else 0
                c.stamps.append(head or log_ns)
                if c.frame_id is None:
                    c.frame_id = frame_name(str(getattr(getattr(msg, "header", None), "frame_id", "")))
                    c.child = frame_name(str(getattr(msg, "child_frame_id", "")))
                if c.type == ENCODERS:
                    counts = [float(v) for v in msg.counts]
                    if len(counts) != 3:
                        raise InputError(
                            f"{path}: topic {con.topic!r}, message {len(c.values) + 1}: "
                            f"{len(counts)} encoder counts, need 3"
                        )
                    c.values.append(counts)
                    continue
                if c.type == JOINTS:
                    names = tuple(str(n) for n in msg.name)
                    if c.names is None:
                        c.names = names
                    elif names != c.names:
                        raise InputError(
                            f"{path}: topic {con.topic!r}, message {len(c.values) + 1}: joints {list(names)}, "
                            f"where the first message had {list(c.names)}"
                        )
                    c.values.append(np.asarray(msg.position, dtype=np.float64))
                    continue
                where, rot = _VALUE[c.type]
                custom = force_field if c.type == WRENCH else position_field
                try:
                    c.values.append(_xyz(_attr(msg, custom or where)))
                except AttributeError as exc:
                    raise InputError(
                        f"{path}: topic {con.topic!r}, message {len(c.values) + 1}: no field "
                        f"{'.'.join(custom or where)} ({exc})"
                    ) from None
                if rot is not None:
                    c.rotations.append(_xyzw(_attr(msg, rot)))
    except InputError:
        raise
    except Exception as exc:  # rosbags raises many kinds; each is a file it cannot read
        raise InputError(f"{path}: cannot read it as a ROS bag: {exc}") from None
    topics = {}
    for name, c in got.items():
        if c.type == TF or not c.stamps:
            if c.type != TF:
                others[name] = f"{c.type}, no messages"
            continue
        stamps = np.asarray(c.stamps, dtype=np.int64)
        order = np.argsort(stamps, kind="stable")  # header-stamp order
        stamps = stamps[order]
        values = np.asarray(c.values, dtype=np.float64)[order]
        rotations = np.asarray(c.rotations, dtype=np.float64)[order] if c.rotations else None
        topic = Topic(name, c.type, stamps, c.frame_id or "", c.child, connections=c.connections)
        if c.type in (ENCODERS, JOINTS):
            topic.joints, topic.joint_names = values, c.names or ()
        else:
            topic.vector, topic.rotation = values, rotations
        topics[name] = topic
    return Scene(path, topics, others, None if tf.empty else tf.tree(f"{path}: tf"), tf_counts)


@dataclasses.dataclass(frozen=True)
class Choice:
    """The streams analyze uses, and why."""

    force: Topic
    position: Topic | None
    """None: positions from tf."""
    kind: str
    """"encoders", "joints", "tf" or "pose"."""
    base_frame: str
    tip_frame: str
    notes: tuple[str, ...]
    """Why, what was skipped and the alternatives (warnings where a choice was made)."""
    toml: str
    """The config lines that make this choice explicit."""


def _overlap(a: tuple[int, int], b: tuple[int, int]) -> float:
    """How much of span b the span a covers (0..1)."""
    width = b[1] - b[0]
    inter = min(a[1], b[1]) - max(a[0], b[0])
    if width <= 0:
        return 1.0 if inter >= 0 else 0.0
    return max(0.0, inter / width)


def _best(cands: list[Topic], other: tuple[int, int] | None) -> tuple[Topic, list[str]]:
    """The candidate covering the most of ``other`` (a span), then with the most messages;
    and a line per candidate saying so."""

    def score(t: Topic) -> tuple[float, int]:
        return (_overlap(t.span_ns, other) if other else 1.0, t.count)

    ranked = sorted(cands, key=lambda t: (-score(t)[0], -score(t)[1], t.name))
    lines = [
        f"{t.name} ({t.count} messages"
        + (f", {100 * score(t)[0]:.0f}% of the other stream's span" if other else "")
        + ")"
        for t in ranked
    ]
    return ranked[0], lines


def _joint_match(t: Topic, cfg: Mapping[str, Any], n_joints: int) -> str | None:
    """None where the JointState fits the kinematics, else why not."""
    names = cfg.get("joints")
    if names is not None:
        missing = [j for j in names if j not in t.joint_names]
        return f"it has no joint {missing[0]!r} ([ros] joints)" if missing else None
    if len(t.joint_names) != n_joints and (t.joints is None or t.joints.shape[1] != n_joints):
        return (
            f"it has {len(t.joint_names)} joints ({', '.join(t.joint_names)}) and the kinematics profile "
            f"{n_joints}"
        )
    return None


def choose(scene: Scene, cfg: Mapping[str, Any], n_joints: int = 3) -> Choice:  # noqa: C901, PLR0912
    """The force and position streams (INTERFACE: ``[ros] force_topic``, ``position_topic``,
    ``tip_frame``, ``base_frame`` to choose), by the rules in this module's docstring."""
    path = scene.path
    notes: list[str] = []
    wrenches = scene.of_type(WRENCH)
    wanted_force = cfg.get("force_topic")
    if wanted_force is not None:
        t = scene.topics.get(str(wanted_force))
        if t is None or t.type != WRENCH:
            what = "no such topic" if t is None else f"it is {t.type}"
            raise InputError(
                f"{path}: [ros] force_topic = {wanted_force!r}: {what}; topics: {scene.listing()}"
            )
        wrenches = [t]
    if not wrenches:
        raise InputError(
            f"{path}: no force topic of type {WRENCH}; topics: {scene.listing()}; "
            "name one with [ros] force_topic in the config"
        )
    # the position class
    wanted_pos = cfg.get("position_topic")
    classes: list[tuple[str, list[Topic]]] = []
    if wanted_pos is not None:
        t = scene.topics.get(str(wanted_pos))
        if t is None or t.type == WRENCH:
            what = "no such topic" if t is None else f"it is {t.type}"
            raise InputError(
                f"{path}: [ros] position_topic = {wanted_pos!r}: {what}; topics: {scene.listing()}"
            )
        if t.type == JOINTS:
            why = _joint_match(t, cfg, n_joints)
            if why:
                raise InputError(
                    f"{path}: [ros] position_topic = {wanted_pos!r}: {why}; the kinematics cannot use it "
                    "(for an arm with tf, leave position_topic out: the tip comes from tf)"
                )
        kind = {ENCODERS: "encoders", JOINTS: "joints"}.get(t.type, "pose")
        classes.append((kind, [t]))
    else:
        classes.append(("encoders", scene.of_type(ENCODERS)))
        fitting = []
        for t in scene.of_type(JOINTS):
            why = _joint_match(t, cfg, n_joints)
            if why:
                notes.append(f"{path}: topic {t.name!r} (JointState) is not used for positions: {why}")
            else:
                fitting.append(t)
        classes.append(("joints", fitting))
        classes.append(("tf", []))
        classes.append(("pose", scene.of_type(*POSE_TYPES)))
    kind, cands = "", []
    for k, c in classes:
        if k == "tf" and wanted_pos is None and scene.tf is not None:
            kind = "tf"
            break
        if c:
            kind, cands = k, c
            break
    if not kind:
        raise InputError(
            f"{path}: no position topic (EncoderCounts, a JointState of the profile's {n_joints} joints, tf, "
            f"or {', '.join(POSE_TYPES)}); topics: {scene.listing()}"
            + ("; " + "; ".join(n.split(": ", 1)[1] for n in notes) if notes else "")
        )
    # the base and tip frames where tf gives the positions
    tip = base = ""
    if kind == "tf":
        assert scene.tf is not None
        first_wrench = wrenches[0] if len(wrenches) == 1 else max(wrenches, key=lambda w: w.count)
        tip, base = _tf_frames(scene, scene.tf, cfg, first_wrench.frame_id)
        span = scene.tf.span_ns(base, tip)
        other: tuple[int, int] | None = span
    else:
        other = (min(t.span_ns[0] for t in cands), max(t.span_ns[1] for t in cands))
    force, lines = _best(wrenches, other)
    toml = [f'force_topic = "{force.name}"']
    if len(wrenches) > 1:
        notes.append(
            f"{path}: force from {force.name!r}, chosen of {len(wrenches)} WrenchStamped topics by the "
            f"stream covering the most of the position stream's span, then the most messages: "
            f"{'; '.join(lines)}"
        )
    position = None
    if kind != "tf":
        position, lines = _best(cands, force.span_ns)
        toml.append(f'position_topic = "{position.name}"')
        if len(cands) > 1:
            notes.append(
                f"{path}: positions from {position.name!r}, chosen of {len(cands)} {kind} topics by the "
                f"stream covering the most of the force stream's span, then the most messages: {'; '.join(lines)}"
            )
        base = frame_name(str(cfg.get("base_frame", ""))) or position.frame_id
    else:
        toml += [f'tip_frame = "{tip}"', f'base_frame = "{base}"']
    snippet = "[ros]\n" + "\n".join(toml) + "\n"
    if any("chosen of" in n for n in notes):
        notes.append(f"{path}: to make this choice explicit, put in the config:\n{snippet}")
    return Choice(force, position, kind, base, tip, tuple(notes), snippet)


def _tf_frames(scene: Scene, tree: TfTree, cfg: Mapping[str, Any], wrench_frame: str) -> tuple[str, str]:
    """(tip, base) as the module docstring says."""
    tip = frame_name(str(cfg.get("tip_frame", "")))
    if not tip:
        if not wrench_frame or wrench_frame not in tree:
            raise InputError(
                f"{scene.path}: positions would come from tf, but the wrench's frame "
                f"{wrench_frame or '(empty)'!r} is not in it (tf frames: {', '.join(sorted(tree.frames()))}); "
                'name the tip with [ros] tip_frame = "..."'
            )
        leaves = tree.leaves_below(wrench_frame)
        if len(leaves) > 1:
            raise InputError(
                f"{scene.path}: frame {wrench_frame!r} has several leaves below it ({', '.join(leaves)}); "
                'name the tip with [ros] tip_frame = "..."'
            )
        tip = leaves[0]
    if tip not in tree:
        raise InputError(
            f"{scene.path}: [ros] tip_frame = {tip!r} is not in tf (frames: {', '.join(sorted(tree.frames()))})"
        )
    base = frame_name(str(cfg.get("base_frame", ""))) or tree.root(tip)
    if base not in tree:
        raise InputError(
            f"{scene.path}: [ros] base_frame = {base!r} is not in tf (frames: {', '.join(sorted(tree.frames()))})"
        )
    return tip, base


def _pose_edge(base: str, t: Topic) -> Edge:
    """The pose stream as a tf edge base -> its own frame (its orientations at its stamps)."""
    assert t.vector is not None and t.rotation is not None
    q = t.rotation / np.linalg.norm(t.rotation, axis=1, keepdims=True)
    flips = np.concatenate(([False], np.einsum("ij,ij->i", q[1:], q[:-1]) < 0))
    q = q * np.where(np.cumsum(flips) % 2 == 1, -1.0, 1.0)[:, None]
    keep = np.ones(t.count, dtype=bool)
    keep[:-1] = t.stamps_ns[1:] != t.stamps_ns[:-1]
    return Edge(base, t.child_frame_id or "(pose)", t.stamps_ns[keep], t.vector[keep], q[keep], static=False)


def scene_streams(scene: Scene, choice: Choice, cfg: Mapping[str, Any]) -> Streams:  # noqa: C901, PLR0912
    """Streams in the base frame from the chosen topics (the kinematics stage still applies to
    encoders and joint angles)."""
    path = scene.path
    force = choice.force
    assert force.vector is not None
    sign = float(cfg.get("force_sign", -1.0))
    warnings = list(choice.notes)
    f_stamps, f_values = force.stamps_ns, force.vector
    wframe = force.frame_id
    frame_info: dict[str, Any]
    q_unit = ""
    force_frame = "base"
    details: dict[str, Any] = {"reader": "rosbag (frames and tf)", "force_topic": force.name}
    if choice.kind in ("encoders", "joints"):
        pos = choice.position
        assert pos is not None and pos.joints is not None
        q_unit = "counts" if choice.kind == "encoders" else "rad"
        if choice.kind == "joints" and cfg.get("joints") is not None:
            values = pos.joints[:, [pos.joint_names.index(j) for j in cfg["joints"]]]
        else:
            values = pos.joints
        force_frame = "sensor" if str(cfg.get("force_frame", "sensor")) == "sensor" else "base"
        frame_info = {"from": wframe, "to": "base (kinematics)", "how": f"kinematics ({force_frame} frame)"}
        p_stamps, p_values = pos.stamps_ns, values
        details["position_topic"] = pos.name
        details["position_type"] = pos.type
    elif choice.kind == "tf":
        tree = scene.tf
        assert tree is not None
        span = tree.span_ns(choice.base_frame, choice.tip_frame)
        lo, hi = span if span is not None else (int(f_stamps[0]), int(f_stamps[-1]))
        inside = (f_stamps >= lo) & (f_stamps <= hi)
        if inside.sum() < 2:
            raise InputError(
                f"{path}: tf links {choice.tip_frame!r} to {choice.base_frame!r} only from {lo / 1e9:.6f} to "
                f"{hi / 1e9:.6f} s, where topic {force.name!r} has {int(inside.sum())} messages"
            )
        f_stamps, f_values = f_stamps[inside], f_values[inside]
        p_stamps = f_stamps
        p_values = tree.lookup(choice.base_frame, choice.tip_frame, p_stamps, origin_ns=lo).translation
        f_values, frame_info = _turn(
            scene, tree, None, wframe, choice.base_frame, f_stamps, f_values, warnings
        )
        details["position_topic"] = f"tf {choice.base_frame} <- {choice.tip_frame}"
        details["position_type"] = "tf"
        details["tf"] = {"base_frame": choice.base_frame, "tip_frame": choice.tip_frame}
    else:
        pos = choice.position
        assert pos is not None and pos.vector is not None
        p_stamps, p_values = pos.stamps_ns, pos.vector
        base = choice.base_frame
        tree = scene.tf
        if pos.frame_id and base and pos.frame_id != base:
            if tree is None or pos.frame_id not in tree or base not in tree:
                raise InputError(
                    f"{path}: [ros] base_frame = {base!r}, but topic {pos.name!r} is in {pos.frame_id!r} and "
                    "no tf relates the two"
                )
            p_values = tree.lookup(base, pos.frame_id, p_stamps).apply(p_values)
        own = pos.child_frame_id or frame_name(str(cfg.get("tip_frame", "")))
        pose_edge = _pose_edge(base or pos.frame_id, pos) if pos.rotation is not None and own else None
        if pose_edge is not None:
            pose_edge = dataclasses.replace(pose_edge, child=own)
        f_values, frame_info = _turn(
            scene, tree, pose_edge, wframe, base or pos.frame_id, f_stamps, f_values, warnings
        )
        if frame_info["how"] == "pose orientation":
            inside = (f_stamps >= pose_edge.span_ns[0]) & (f_stamps <= pose_edge.span_ns[1])  # type: ignore[union-attr]
            f_stamps = f_stamps[inside]
        details["position_topic"] = pos.name
        details["position_type"] = pos.type
    details["force_frame"] = frame_info
    streams = streams_from_topics(
        path, force.name, (f_stamps, f_values), details["position_topic"], (p_stamps, p_values),
        force_sign=sign, q_unit=q_unit, force_frame=force_frame, in_place=False,
        details={**details, "time": "header.stamp (log time where unset)" if str(cfg.get("time", "header")) == "header" else "log time"},
    )  # fmt: skip
    streams.details["choice"] = {"kind": choice.kind, "config": choice.toml}
    if warnings:
        streams.details["warnings"] = [*streams.details.get("warnings", []), *warnings]
    return streams


def _turn(
    scene: Scene,
    tree: TfTree | None,
    pose_edge: Edge | None,
    wframe: str,
    base: str,
    stamps: NDArray[np.int64],
    values: NDArray[np.float64],
    warnings: list[str],
) -> tuple[NDArray[np.float64], dict[str, Any]]:
    """The wrenches (N, 3) turned from ``wframe`` into ``base``, and how."""
    if not wframe or wframe == base:
        return values, {"from": wframe or "(empty)", "to": base, "how": "already in the base frame"}
    if tree is not None and wframe in tree and base in tree:
        span = tree.span_ns(base, wframe)
        if span is not None and (stamps[0] < span[0] or stamps[-1] > span[1]):
            inside = (stamps >= span[0]) & (stamps <= span[1])
            raise InputError(
                f"{scene.path}: tf relates the wrench's frame {wframe!r} to {base!r} only from "
                f"{span[0] / 1e9:.6f} to {span[1] / 1e9:.6f} s ({int(inside.sum())} of {stamps.shape[0]} wrenches)"
            )
        return tree.lookup(base, wframe, stamps).rotate(values), {"from": wframe, "to": base, "how": "tf"}
    if pose_edge is not None and pose_edge.child == wframe:
        lo, hi = pose_edge.span_ns
        inside = (stamps >= lo) & (stamps <= hi)
        pose_tree = TfTree([pose_edge])
        turned = pose_tree.lookup(base, wframe, stamps[inside]).rotate(values[inside])
        return turned, {"from": wframe, "to": base, "how": "pose orientation"}
    warnings.append(
        f"{scene.path}: the wrench is in frame {wframe!r} and the positions in {base!r}, and neither tf nor the "
        f"pose stream relates the two: the force is used as if it were in {base!r}; check it (a sensor frame "
        "turned from the base turns the stiffness with it)"
    )
    return values, {"from": wframe, "to": base, "how": "none: used as if in the base frame"}
