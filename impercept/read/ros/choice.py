"""Which of a recording's streams analyze uses (ros/frames.py's docstring gives the rules), and
why: the notes that go to the warnings and the config lines that make the choice explicit."""

from __future__ import annotations

import dataclasses

from impercept.errors import InputError
from impercept.read.ros.config import TopicConfig
from impercept.read.ros.scene import ENCODERS, JOINTS, POSE_TYPES, WRENCH, Scene, Topic
from impercept.read.ros.tf_tree import TfTree, frame_name

__all__ = ["Choice", "choose"]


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
    passed_over: tuple[str, ...] = ()
    """Usable position topics of a class less preferred than the one used (for inspect)."""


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


def _joint_match(t: Topic, cfg: TopicConfig, n_joints: int) -> str | None:
    """None where the JointState fits the kinematics, else why not."""
    names = cfg.joints
    if names is not None:
        missing = [j for j in names if j not in t.joint_names]
        return f"it has no joint {missing[0]!r} ([ros] joints)" if missing else None
    if len(t.joint_names) != n_joints and (t.joints is None or t.joints.shape[1] != n_joints):
        return (
            f"it has {len(t.joint_names)} joints ({', '.join(t.joint_names)}) and the kinematics profile "
            f"{n_joints}"
        )
    return None


def _named(scene: Scene, role: str, wanted: str, allowed: tuple[str, ...] | None) -> Topic:
    """The topic the config names for ``role``, or InputError saying why it cannot be."""
    t = scene.topics.get(wanted)
    if t is not None and (t.type in allowed if allowed else t.type != WRENCH):
        return t
    what = "no such topic" if t is None else f"it is {t.type}"
    raise InputError(f"{scene.path}: [ros] {role}_topic = {wanted!r}: {what}; topics: {scene.listing()}")


def _wrenches(scene: Scene, cfg: TopicConfig) -> list[Topic]:
    if cfg.force_topic is not None:
        return [_named(scene, "force", cfg.force_topic, (WRENCH,))]
    found = scene.of_type(WRENCH)
    if not found:
        raise InputError(
            f"{scene.path}: no force topic of type {WRENCH}; topics: {scene.listing()}; "
            "name one with [ros] force_topic in the config"
        )
    return found


def _position_class(
    scene: Scene, cfg: TopicConfig, n_joints: int, notes: list[str]
) -> tuple[str, list[Topic]]:
    """("encoders" | "joints" | "tf" | "pose", its candidates), the first class that has any."""
    path = scene.path
    if cfg.position_topic is not None:
        t = _named(scene, "position", cfg.position_topic, None)
        why = _joint_match(t, cfg, n_joints) if t.type == JOINTS else None
        if why:
            raise InputError(
                f"{path}: [ros] position_topic = {t.name!r}: {why}; the kinematics cannot use it "
                "(for an arm with tf, leave position_topic out: the tip comes from tf)"
            )
        return {ENCODERS: "encoders", JOINTS: "joints"}.get(t.type, "pose"), [t]
    fitting = []
    for t in scene.of_type(JOINTS):
        why = _joint_match(t, cfg, n_joints)
        if why:
            notes.append(f"{path}: topic {t.name!r} (JointState) is not used for positions: {why}")
        else:
            fitting.append(t)
    if cfg.joints is not None and scene.tf is not None:
        notes += [
            f"{path}: positions from {len(cfg.joints)} of the {len(t.joint_names)} joints of {t.name!r} "
            f"([ros] joints) through the kinematics profile; the recording also has tf: if these are not "
            "the profile's arm, leave [ros] joints out and the tip comes from tf"
            for t in fitting
            if len(t.joint_names) > len(cfg.joints)
        ]
    classes = [("encoders", scene.of_type(ENCODERS)), ("joints", fitting)]
    for kind, cands in classes:
        if cands:
            return kind, cands
    if scene.tf is not None:
        return "tf", []
    poses = scene.of_type(*POSE_TYPES)
    if poses:
        return "pose", poses
    raise InputError(
        f"{path}: no position topic (EncoderCounts, a JointState of the profile's {n_joints} joints, tf, "
        f"or {', '.join(POSE_TYPES)}); topics: {scene.listing()}"
        + ("; " + "; ".join(n.split(": ", 1)[1] for n in notes) if notes else "")
        + (
            f"; if {n_joints} of its joints are the profile's arm, name the arm's three with [ros] joints = "
            "[...]; another arm needs tf, a pose topic or its own kinematics profile (--kinematics)"
            if notes
            else ""
        )
    )


_RULE = "the stream covering the most of the {other} stream's span, then the most messages"


def choose(scene: Scene, cfg: TopicConfig, n_joints: int = 3) -> Choice:
    """The force and position streams (``[ros] force_topic``, ``position_topic``, ``tip_frame``,
    ``base_frame`` choose), by the rules in ros/frames.py's docstring."""
    path = scene.path
    notes: list[str] = []
    wrenches = _wrenches(scene, cfg)
    kind, cands = _position_class(scene, cfg, n_joints, notes)
    tip = base = ""
    if kind == "tf":
        assert scene.tf is not None
        tip, base = _tf_frames(scene, scene.tf, cfg, max(wrenches, key=lambda w: w.count).frame_id)
        other = scene.tf.span_ns(base, tip)
    else:
        other = (min(t.span_ns[0] for t in cands), max(t.span_ns[1] for t in cands))
    force, lines = _best(wrenches, other)
    toml = [f'force_topic = "{force.name}"']
    if len(wrenches) > 1:
        notes.append(
            f"{path}: force from {force.name!r}, chosen of {len(wrenches)} WrenchStamped topics by "
            f"{_RULE.format(other='position')}: {'; '.join(lines)}"
        )
    position = None
    if kind == "tf":
        toml += [f'tip_frame = "{tip}"', f'base_frame = "{base}"']
    else:
        position, lines = _best(cands, force.span_ns)
        toml.append(f'position_topic = "{position.name}"')
        if len(cands) > 1:
            notes.append(
                f"{path}: positions from {position.name!r}, chosen of {len(cands)} {kind} topics by "
                f"{_RULE.format(other='force')}: {'; '.join(lines)}"
            )
        base = frame_name(cfg.base_frame or "") or position.frame_id
    snippet = f"[{cfg.table}]\n" + "\n".join(toml) + "\n"
    if any("chosen of" in n for n in notes):
        notes.append(f"{path}: to make this choice explicit, put in the config:\n{snippet}")
    order = ("encoders", "joints", "tf", "pose")
    lower = [
        t.name for t in scene.of_type(*POSE_TYPES, ENCODERS) if order.index(_kind_of(t)) > order.index(kind)
    ]
    return Choice(force, position, kind, base, tip, tuple(notes), snippet, tuple(lower))


def _kind_of(t: Topic) -> str:
    return {ENCODERS: "encoders", JOINTS: "joints"}.get(t.type, "pose")


def _tf_frames(scene: Scene, tree: TfTree, cfg: TopicConfig, wrench_frame: str) -> tuple[str, str]:
    """(tip, base) as the module docstring says."""
    tip = frame_name(cfg.tip_frame or "")
    frames = ", ".join(sorted(tree.frames()))
    if not tip:
        if not wrench_frame or wrench_frame not in tree:
            raise InputError(
                f"{scene.path}: positions would come from tf, but the wrench's frame "
                f"{wrench_frame or '(empty)'!r} is not in it (tf frames: {frames}); "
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
        raise InputError(f"{scene.path}: [ros] tip_frame = {tip!r} is not in tf (frames: {frames})")
    base = frame_name(cfg.base_frame or "") or tree.root(tip)
    if base not in tree:
        raise InputError(f"{scene.path}: [ros] base_frame = {base!r} is not in tf (frames: {frames})")
    return tip, base
