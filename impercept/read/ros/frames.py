"""A ROS recording as a robot records it: several candidate streams, frames and a tf tree, turned
into one force stream and one position stream in one base frame.

Every topic of a type impercept understands is decoded (ros/sources.py: a ROS 1 or ROS 2 bag, an
MCAP file with CDR, ROS 1 or JSON channels), its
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

import contextlib
import dataclasses
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from impercept.errors import InputError
from impercept.read.align import streams_from_topics
from impercept.read.ros.choice import Choice, choose
from impercept.read.ros.config import TopicConfig
from impercept.read.ros.scene import ENCODERS, JOINTS, TF, WRENCH, Scene, Topic, read_scene
from impercept.read.ros.sources import Source, open_source
from impercept.read.ros.tf_tree import Edge, TfTree, frame_name
from impercept.read.ros.types import ros_type
from impercept.records import Streams

__all__ = ["frame_lines", "read_with_frames", "scene_streams", "wants_scene"]


def _pose_edge(base: str, t: Topic, child: str) -> Edge:
    """The pose stream as a tf edge base -> its own frame (its orientations at its stamps)."""
    assert t.vector is not None and t.rotation is not None
    q = t.rotation / np.linalg.norm(t.rotation, axis=1, keepdims=True)
    flips = np.concatenate(([False], np.einsum("ij,ij->i", q[1:], q[:-1]) < 0))
    q = q * np.where(np.cumsum(flips) % 2 == 1, -1.0, 1.0)[:, None]
    keep = np.ones(t.count, dtype=bool)
    keep[:-1] = t.stamps_ns[1:] != t.stamps_ns[:-1]
    return Edge(base, child, t.stamps_ns[keep], t.vector[keep], q[keep], static=False)


@dataclasses.dataclass
class _Pair:
    """The two streams as they go to streams_from_topics, and what report.json says of them."""

    f_stamps: NDArray[np.int64]
    f_values: NDArray[np.float64]
    p_stamps: NDArray[np.int64]
    p_values: NDArray[np.float64]
    details: dict[str, Any]
    q_unit: str = ""
    force_frame: str = "base"


def _from_joints(choice: Choice, cfg: TopicConfig) -> _Pair:
    """Encoder counts or joint angles: the kinematics stage turns them and the force."""
    pos, force = choice.position, choice.force
    assert pos is not None and pos.joints is not None and force.vector is not None
    values = pos.joints
    if choice.kind == "joints" and cfg.joints is not None:
        values = pos.joints[:, [pos.joint_names.index(j) for j in cfg.joints]]
    frame = cfg.force_frame or "sensor"
    info = {"from": force.frame_id, "to": "base (kinematics)", "how": f"kinematics ({frame} frame)"}
    return _Pair(
        force.stamps_ns, force.vector, pos.stamps_ns, values,
        {"position_topic": pos.name, "position_type": pos.type, "force_frame": info},
        q_unit="counts" if choice.kind == "encoders" else "rad", force_frame=frame,
    )  # fmt: skip


def _from_tf(scene: Scene, choice: Choice, warnings: list[str]) -> _Pair:
    """The tip's position by tf at the wrench's stamps (where tf covers them), the wrench turned by tf."""
    tree, force = scene.tf, choice.force
    assert tree is not None and force.vector is not None
    f_stamps, f_values = force.stamps_ns, force.vector
    span = tree.span_ns(choice.base_frame, choice.tip_frame)
    lo, hi = span if span is not None else (int(f_stamps[0]), int(f_stamps[-1]))
    inside = (f_stamps >= lo) & (f_stamps <= hi)
    if inside.sum() < 2:
        raise InputError(
            f"{scene.path}: tf links {choice.tip_frame!r} to {choice.base_frame!r} only from {lo / 1e9:.6f} "
            f"to {hi / 1e9:.6f} s, where topic {force.name!r} has {int(inside.sum())} messages"
        )
    f_stamps, f_values = f_stamps[inside], f_values[inside]
    base, tip, wframe = choice.base_frame, choice.tip_frame, force.frame_id
    if wframe and wframe != base and wframe in tree and tree.span_ns(wframe, tip) is None:
        # the tip is fixed in the wrench's frame (static edges between): one lookup through the
        # moving chain, T_base_tip = T_base_wrench T_wrench_tip, serves the positions and the force
        t_bw = tree.lookup(base, wframe, f_stamps, origin_ns=lo)
        p_wt = tree.lookup(wframe, tip, f_stamps[:1]).translation
        p_values = t_bw.apply(np.repeat(p_wt, f_stamps.shape[0], axis=0))
        f_values, info = t_bw.rotate(f_values), {"from": wframe, "to": base, "how": "tf"}
    else:
        p_values = tree.lookup(base, tip, f_stamps, origin_ns=lo).translation
        f_values, info = _turn(scene, tree, None, wframe, base, f_stamps, f_values, warnings)
    return _Pair(
        f_stamps, f_values, f_stamps, p_values,
        {"position_topic": f"tf {choice.base_frame} <- {choice.tip_frame}", "position_type": "tf",
         "tf": {"base_frame": choice.base_frame, "tip_frame": choice.tip_frame}, "force_frame": info},
    )  # fmt: skip


def _from_pose(scene: Scene, choice: Choice, cfg: TopicConfig, warnings: list[str]) -> _Pair:
    """A pose-like topic's positions (into the base frame by tf where it is named and differs),
    the wrench turned by tf or by the pose's orientation where it is in the pose's own frame."""
    pos, force, tree = choice.position, choice.force, scene.tf
    assert pos is not None and pos.vector is not None and force.vector is not None
    p_values = pos.vector
    base = choice.base_frame or pos.frame_id
    if pos.frame_id and pos.frame_id != base:
        if tree is None or pos.frame_id not in tree or base not in tree:
            raise InputError(
                f"{scene.path}: [ros] base_frame = {base!r}, but topic {pos.name!r} is in {pos.frame_id!r} "
                "and no tf relates the two"
            )
        p_values = tree.lookup(base, pos.frame_id, pos.stamps_ns).apply(p_values)
    own = pos.child_frame_id or frame_name(cfg.tip_frame or "")
    edge = _pose_edge(base, pos, own) if pos.rotation is not None and own else None
    f_stamps = force.stamps_ns
    f_values, info = _turn(scene, tree, edge, force.frame_id, base, f_stamps, force.vector, warnings)
    if edge is not None and info["how"] == "pose orientation":
        f_stamps = f_stamps[(f_stamps >= edge.span_ns[0]) & (f_stamps <= edge.span_ns[1])]
    return _Pair(
        f_stamps, f_values, pos.stamps_ns, p_values,
        {"position_topic": pos.name, "position_type": pos.type, "force_frame": info},
    )  # fmt: skip


def scene_streams(scene: Scene, choice: Choice, cfg: TopicConfig) -> Streams:
    """Streams in the base frame from the chosen topics (the kinematics stage still applies to
    encoders and joint angles)."""
    warnings = list(choice.notes)
    if choice.kind in ("encoders", "joints"):
        pair = _from_joints(choice, cfg)
    elif choice.kind == "tf":
        pair = _from_tf(scene, choice, warnings)
    else:
        pair = _from_pose(scene, choice, cfg, warnings)
    streams = streams_from_topics(
        scene.path, choice.force.name, (pair.f_stamps, pair.f_values),
        pair.details["position_topic"], (pair.p_stamps, pair.p_values),
        force_sign=cfg.force_sign, q_unit=pair.q_unit, force_frame=pair.force_frame, in_place=False,
        limits=cfg.limits,
        details={"reader": "rosbag (frames and tf)", "force_topic": choice.force.name, **pair.details,
                 "time": cfg.time_note},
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
                f"{span[0] / 1e9:.6f} to {span[1] / 1e9:.6f} s "
                f"({int(inside.sum())} of {stamps.shape[0]} wrenches)"
            )
        return tree.lookup(base, wframe, stamps).rotate(values), {"from": wframe, "to": base, "how": "tf"}
    if pose_edge is not None and pose_edge.child == wframe:
        lo, hi = pose_edge.span_ns
        inside = (stamps >= lo) & (stamps <= hi)
        pose_tree = TfTree([pose_edge])
        turned = pose_tree.lookup(base, wframe, stamps[inside]).rotate(values[inside])
        return turned, {"from": wframe, "to": base, "how": "pose orientation"}
    warnings.append(
        f"{scene.path}: the wrench is in frame {wframe!r} and the positions in {base!r}, and neither tf "
        f"nor the pose stream relates the two: the force is used as if it were in {base!r}; check it "
        "(a sensor frame turned from the base turns the stiffness with it); for a pose of the sensor's "
        f'own frame, set [ros] tip_frame = "{wframe}"'
    )
    return values, {"from": wframe, "to": base, "how": "none: used as if in the base frame"}


_FRAMED_TYPES = {TF, "geometry_msgs/TransformStamped", "nav_msgs/Odometry"}
_TWO_TOPIC_POSITIONS = (ENCODERS, JOINTS, "geometry_msgs/PoseStamped", "geometry_msgs/PointStamped")


def _two_topics(types: dict[str, str], cfg: TopicConfig) -> tuple[str, str] | None:
    """(force, position) as the two-topic readers would take them, or None where the
    recording has several candidates of one kind (or names frames) and needs choosing."""
    if set(types.values()) & _FRAMED_TYPES or cfg.tip_frame or cfg.base_frame:
        return None
    wrenches = sorted(t for t, k in types.items() if k == WRENCH)
    if cfg.force_topic is None and len(wrenches) > 1:
        return None
    force = cfg.force_topic or (wrenches[0] if wrenches else "")
    position = cfg.position_topic or ""
    for kind in () if position else _TWO_TOPIC_POSITIONS:
        hits = sorted(t for t, k in types.items() if k == kind)
        if len(hits) > 1:
            return None
        if hits:
            position = hits[0]
            break
    return force, position


def wants_scene(path: Path, cfg: TopicConfig) -> bool:
    """Whether the recording needs frames and choices (this module) rather than the two-topic
    readers: it has tf, a TransformStamped or Odometry, a JointState that is not the profile's
    three joints, several candidates of the kind that would be used, or a wrench whose
    ``header.frame_id`` is not the position's (read from the first message of each)."""
    try:
        with open_source(path) as source:
            return _wants(source, cfg)
    except Exception:  # the readers say what is wrong with the file
        return False


def _wants(source: Source, cfg: TopicConfig) -> bool:
    """wants_scene on an open recording (False where a message cannot be decoded)."""
    first: dict[str, Any] = {}
    conns: dict[str, Any] = {}
    for con in source.connections:
        conns.setdefault(con.topic, con)
    types = {t: ros_type(c.msgtype) for t, c in conns.items()}
    pair = _two_topics(types, cfg)
    if pair is None:
        return True
    try:
        for topic in (t for t in pair if t in conns):
            for con, _ns, raw in source.messages([conns[topic]]):
                first[topic] = source.deserialize(raw, con)
                break
    except Exception:  # the readers say what is wrong with the file
        return False
    force, position = pair
    if force not in first or position not in first:
        return False  # the two-topic readers say what is missing
    if types[position] in (JOINTS, ENCODERS):
        names = getattr(first[position], "name", ())
        return types[position] == JOINTS and cfg.joints is None and len(names) != 3
    w, p = (frame_name(str(getattr(getattr(first[t], "header", None), "frame_id", ""))) for t in pair)
    return bool(w) and bool(p) and w != p


def read_with_frames(path: Path, cfg: TopicConfig) -> Streams | None:
    """The streams through this module where the recording needs it (``wants_scene``), else None.
    The recording is opened once for the decision and the reading."""
    with contextlib.ExitStack() as stack:
        try:
            source = stack.enter_context(open_source(path))
        except Exception:  # the readers say what is wrong with the file
            return None
        if not _wants(source, cfg):
            return None
        # one pass: tf and the wrenches in bulk, the other topics' log times and frames (enough to
        # choose); a second pass only for a chosen topic decoded one message at a time (poses, joints)
        listed = read_scene(path, cfg, full=set(), source=source)
        choice = choose(listed, cfg)
        used = {choice.force.name} | ({choice.position.name} if choice.position is not None else set())
        missing = {name for name in used if not listed.topics[name].decoded}
        scene = listed
        if missing:
            more = read_scene(path, cfg, full=missing, tf=listed.tf, only=missing, source=source)
            scene = dataclasses.replace(listed, topics={**listed.topics, **more.topics})
    force = scene.topics[choice.force.name]
    position = scene.topics[choice.position.name] if choice.position is not None else None
    return scene_streams(scene, dataclasses.replace(choice, force=force, position=position), cfg)


def frame_lines(path: Path, cfg: TopicConfig) -> list[str]:
    """For ``impercept inspect``: each usable topic's frame, the tf edges, and which streams
    analyze would choose and why (or why it cannot)."""
    scene = read_scene(path, cfg, full=set())
    out = ["frames:"]
    for name, t in sorted(scene.topics.items()):
        child = f" -> {t.child_frame_id}" if t.child_frame_id else ""
        out.append(f"  {name}: {t.frame_id or '(no frame_id)'}{child}")
    if scene.tf is not None:
        out.append(f"tf ({', '.join(f'{k}: {n} messages' for k, n in sorted(scene.tf_topics.items()))}):")
        out += [f"  {line}" for line in scene.tf.describe()]
    try:
        choice = choose(scene, cfg)
    except InputError as exc:
        return [*out, f"choice: none ({exc})"]
    pos = f"tf {choice.base_frame} <- {choice.tip_frame}" if choice.position is None else choice.position.name
    out.append(f"choice: force {choice.force.name}, positions from {pos} ({choice.kind})")
    if choice.passed_over:
        out.append(
            f"  preferred to {', '.join(choice.passed_over)} by the order EncoderCounts, a JointState of the "
            "profile's joints, tf, poses; [ros] position_topic chooses one"
        )
    for note in choice.notes:
        text = note.removeprefix(f"{path}: ")
        out += [f"  {line}" if i == 0 else f"    {line}" for i, line in enumerate(text.splitlines())]
    return out
