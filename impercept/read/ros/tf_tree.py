"""The tf tree of a ROS recording: frames linked by time-varying and static transforms, looked up
between any two frames at many times at once.

An edge ``parent -> child`` holds, at its stamps t_i, the transform T_parent_child (translation
p_i, unit quaternion q_i, x y z w): a point x_child in the child frame is, in the parent frame,

    x_parent = R(q_i) x_child + p_i                         (the tf2 convention)

Between two stamps the translation is interpolated linearly and the rotation by slerp, as tf2
does; a static edge (``/tf_static``) holds at all times; outside a time-varying edge's stamps a
lookup is refused (tf2's ExtrapolationException), naming the edge and the span it covers.
Lookups between frames compose the edges up to the frames' common ancestor and down again,
vectorised over the query times (numpy, no Python loop over samples).
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from impercept.errors import InputError
from impercept.read.ros.tf_kernel import chain_lookup, rotate_rows

__all__ = [
    "Edge",
    "TfBuilder",
    "TfTree",
    "Transforms",
    "frame_name",
    "quat_multiply",
    "quat_rotate",
    "quat_to_matrix",
    "slerp",
    "tree_from_messages",
]

_SLERP_LINEAR_BELOW = 1e-6
"""Angles [rad] between neighbouring quaternions below which slerp is replaced by normalised
linear interpolation (the two agree there to far below double rounding of the rotation)."""


def frame_name(frame_id: str) -> str:
    """A frame id as tf2 compares them: ROS 1's leading slash dropped ("/base_link" = "base_link")."""
    return frame_id.strip().lstrip("/")


def quat_multiply(a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]:
    """Hamilton product a b of quaternions (..., 4) as x y z w: R(a b) = R(a) R(b)."""
    ax, ay, az, aw = a[..., 0], a[..., 1], a[..., 2], a[..., 3]
    bx, by, bz, bw = b[..., 0], b[..., 1], b[..., 2], b[..., 3]
    return np.stack(
        (
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
            aw * bw - ax * bx - ay * by - az * bz,
        ),
        axis=-1,
    )


def quat_rotate(q: NDArray[np.float64], v: NDArray[np.float64]) -> NDArray[np.float64]:
    """R(q) v for unit quaternions q (..., 4) and vectors v (..., 3):
    v' = v + 2 w (u x v) + 2 u x (u x v), u = (x, y, z)."""
    if q.ndim == 2 and v.ndim == 2 and q.shape[0] == v.shape[0] > 64:
        rows: NDArray[np.float64] = rotate_rows(
            np.ascontiguousarray(q, dtype=np.float64), np.ascontiguousarray(v, dtype=np.float64)
        )
        return rows
    u = q[..., :3]
    w = q[..., 3:4]
    uv = np.cross(u, v)
    out: NDArray[np.float64] = v + 2.0 * (w * uv + np.cross(u, uv))
    return out


def quat_to_matrix(q: NDArray[np.float64]) -> NDArray[np.float64]:
    """Rotation matrices (..., 3, 3) of unit quaternions (..., 4) x y z w."""
    x, y, z, w = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    m = np.empty((*q.shape[:-1], 3, 3), dtype=np.float64)
    m[..., 0, 0] = 1 - 2 * (y * y + z * z)
    m[..., 0, 1] = 2 * (x * y - z * w)
    m[..., 0, 2] = 2 * (x * z + y * w)
    m[..., 1, 0] = 2 * (x * y + z * w)
    m[..., 1, 1] = 1 - 2 * (x * x + z * z)
    m[..., 1, 2] = 2 * (y * z - x * w)
    m[..., 2, 0] = 2 * (x * z - y * w)
    m[..., 2, 1] = 2 * (y * z + x * w)
    m[..., 2, 2] = 1 - 2 * (x * x + y * y)
    return m


def _conjugate(q: NDArray[np.float64]) -> NDArray[np.float64]:
    """q^-1 of a unit quaternion (x y z w): (-x, -y, -z, w)."""
    out = q.copy()
    out[..., :3] *= -1.0
    return out


def slerp(q0: NDArray[np.float64], q1: NDArray[np.float64], u: NDArray[np.float64]) -> NDArray[np.float64]:
    """Spherical linear interpolation between unit quaternions (N, 4) at fractions u (N,):
    q(u) = sin((1 - u) th) / sin th q0 + sin(u th) / sin th q1, cos th = q0 . q1 (the shorter
    arc: q1 negated where q0 . q1 < 0; q and -q are one rotation)."""
    dot = np.einsum("ij,ij->i", q0, q1)
    q1 = np.where((dot < 0)[:, None], -q1, q1)
    dot = np.abs(dot)
    th = np.arccos(np.clip(dot, -1.0, 1.0))
    small = th < _SLERP_LINEAR_BELOW
    s = np.sin(np.where(small, 1.0, th))
    w0 = np.where(small, 1.0 - u, np.sin((1.0 - u) * th) / s)
    w1 = np.where(small, u, np.sin(u * th) / s)
    q = w0[:, None] * q0 + w1[:, None] * q1
    out: NDArray[np.float64] = q / np.linalg.norm(q, axis=1, keepdims=True)
    return out


@dataclasses.dataclass(frozen=True)
class Transforms:
    """T_target_source at N times: x_target = R(rotation) x_source + translation."""

    translation: NDArray[np.float64]
    """(N, 3) [m]"""
    rotation: NDArray[np.float64]
    """(N, 4) unit quaternions x y z w"""

    def apply(self, v: NDArray[np.float64]) -> NDArray[np.float64]:
        """Points (N, 3) of the source frame in the target frame."""
        return quat_rotate(self.rotation, v) + self.translation

    def rotate(self, v: NDArray[np.float64]) -> NDArray[np.float64]:
        """Free vectors (N, 3) (forces) of the source frame in the target frame: R v."""
        return quat_rotate(self.rotation, v)

    def matrices(self) -> NDArray[np.float64]:
        """R (N, 3, 3)."""
        return quat_to_matrix(self.rotation)

    def compose(self, inner: Transforms) -> Transforms:
        """self o inner: T_a_c from self = T_a_b and inner = T_b_c."""
        return Transforms(
            quat_rotate(self.rotation, inner.translation) + self.translation,
            quat_multiply(self.rotation, inner.rotation),
        )

    def inverse(self) -> Transforms:
        """T_b_a from T_a_b: R^T, -R^T p."""
        conj = _conjugate(self.rotation)
        return Transforms(-quat_rotate(conj, self.translation), conj)


@dataclasses.dataclass(frozen=True)
class Edge:
    """parent -> child: T_parent_child at each stamp (sorted, distinct), or always (static)."""

    parent: str
    child: str
    stamps_ns: NDArray[np.int64]
    translation: NDArray[np.float64]
    rotation: NDArray[np.float64]
    static: bool

    @property
    def span_ns(self) -> tuple[int, int]:
        return int(self.stamps_ns[0]), int(self.stamps_ns[-1])

    @functools.cached_property
    def theta(self) -> NDArray[np.float64]:
        """(M,) [rad] the angle from each rotation to the next, th_i = acos(q_i . q_i+1) (the
        rows share a hemisphere); 0 below _SLERP_LINEAR_BELOW and for the last row."""
        out = np.zeros(self.rotation.shape[0])
        if out.shape[0] > 1:
            dot = np.einsum("ij,ij->i", self.rotation[:-1], self.rotation[1:])
            th = np.arccos(np.clip(dot, -1.0, 1.0))
            out[:-1] = np.where(th < _SLERP_LINEAR_BELOW, 0.0, th)
        return out

    def rows(self) -> tuple[NDArray[np.int64], NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """(stamps, translations, rotations, angles) as the lookup kernel takes them: one row if static."""
        if self.static:
            return self.stamps_ns[-1:], self.translation[-1:], self.rotation[-1:], np.zeros(1)
        return self.stamps_ns, self.translation, self.rotation, self.theta

    def check_span(self, t_ns: NDArray[np.int64], *, origin_ns: int = 0) -> None:
        """InputError where a time lies outside a time-varying edge's stamps (tf2 does not
        extrapolate), naming the frame, its span and the first time asked outside it."""
        if self.static or t_ns.shape[0] == 0:
            return
        lo, hi = self.span_ns
        t_min, t_max = int(t_ns.min()), int(t_ns.max())
        if lo <= t_min and t_max <= hi:
            return
        outside = (t_ns < lo) | (t_ns > hi)
        bad = int(t_ns[np.flatnonzero(outside)[0]])
        raise InputError(
            f"tf: frame {self.child!r} (from {self.parent!r}) is known from t = {(lo - origin_ns) / 1e9:.6f} "
            f"to {(hi - origin_ns) / 1e9:.6f} s only; asked at t = {(bad - origin_ns) / 1e9:.6f} s "
            f"({int(outside.sum())} of {t_ns.shape[0]} times outside); tf does not extrapolate"
        )


class TfTree:
    """Frames and the edges between them; every frame has at most one parent (as in tf2)."""

    def __init__(self, edges: Iterable[Edge]) -> None:
        self._up: dict[str, Edge] = {}
        for e in edges:
            seen = self._up.get(e.child)
            if seen is not None and seen.parent != e.parent:
                raise InputError(
                    f"tf: frame {e.child!r} has two parents, {seen.parent!r} and {e.parent!r}; "
                    "a tf tree gives each frame one"
                )
            self._up[e.child] = e

    @property
    def edges(self) -> tuple[Edge, ...]:
        return tuple(self._up[c] for c in sorted(self._up))

    def frames(self) -> set[str]:
        return set(self._up) | {e.parent for e in self._up.values()}

    def __contains__(self, frame: object) -> bool:
        return isinstance(frame, str) and frame_name(frame) in self.frames()

    def chain_up(self, frame: str) -> list[str]:
        """frame, its parent, ..., its root."""
        out = [frame_name(frame)]
        while out[-1] in self._up:
            out.append(self._up[out[-1]].parent)
            if len(out) > len(self._up) + 1:
                raise InputError(f"tf: the frames above {frame!r} form a loop: {' -> '.join(out)}")
        return out

    def root(self, frame: str) -> str:
        return self.chain_up(frame)[-1]

    def roots(self) -> list[str]:
        return sorted({self.root(f) for f in self.frames()})

    def children(self, frame: str) -> list[str]:
        name = frame_name(frame)
        return sorted(c for c, e in self._up.items() if e.parent == name)

    def leaves_below(self, frame: str) -> list[str]:
        """The frames below ``frame`` with no child of their own (``frame`` itself if a leaf)."""
        kids = self.children(frame)
        if not kids:
            return [frame_name(frame)]
        return sorted({leaf for k in kids for leaf in self.leaves_below(k)})

    def path(self, target: str, source: str) -> tuple[list[Edge], list[Edge]]:
        """(edges from the common ancestor down to target, from it down to source), each ordered
        from the ancestor downwards; InputError where the frames are not connected."""
        target, source = frame_name(target), frame_name(source)
        for f in (target, source):
            if f not in self.frames():
                known = ", ".join(sorted(self.frames())) or "none"
                raise InputError(f"tf: no frame {f!r} in the recording's tf (frames: {known})")
        up_t, up_s = self.chain_up(target), self.chain_up(source)
        common = next((f for f in up_s if f in set(up_t)), None)
        if common is None:
            raise InputError(
                f"tf: frames {source!r} (under {up_s[-1]!r}) and {target!r} (under {up_t[-1]!r}) "
                "are in separate trees; no transform links them"
            )
        down_t = [self._up[f] for f in reversed(up_t[: up_t.index(common)])]
        down_s = [self._up[f] for f in reversed(up_s[: up_s.index(common)])]
        return down_t, down_s

    def span_ns(self, target: str, source: str) -> tuple[int, int] | None:
        """The times at which target <- source can be looked up (None: at all times, all static)."""
        a, b = self.path(target, source)
        spans = [e.span_ns for e in (*a, *b) if not e.static]
        if not spans:
            return None
        return max(s[0] for s in spans), min(s[1] for s in spans)

    def lookup(self, target: str, source: str, t_ns: NDArray[np.int64], *, origin_ns: int = 0) -> Transforms:
        """T_target_source at the times t_ns (N,) [ns]: x_target = R x_source + p.

        T_target_source = T_anc_target^-1 T_anc_source, T_anc_f the product of the edges from the
        common ancestor down to f. ``origin_ns``: the time zero of the messages' seconds."""
        t = np.ascontiguousarray(t_ns, dtype=np.int64)
        down_t, down_s = self.path(target, source)
        edges = [*down_t, *down_s]
        for e in edges:
            e.check_span(t, origin_ns=origin_ns)
        if not edges:
            n = t.shape[0]
            return Transforms(np.zeros((n, 3)), np.tile(np.array([0.0, 0.0, 0.0, 1.0]), (n, 1)))
        rows = [e.rows() for e in edges]
        offsets = np.concatenate(([0], np.cumsum([r[0].shape[0] for r in rows]))).astype(np.int64)
        p, q = chain_lookup(
            t,
            np.concatenate([r[0] for r in rows]),
            np.concatenate([r[1] for r in rows]),
            np.concatenate([r[2] for r in rows]),
            np.concatenate([r[3] for r in rows]),
            offsets,
            len(down_t),
        )
        return Transforms(p, q)

    def describe(self) -> list[str]:
        """One line per edge: parent -> child, static or how many transforms over which span."""
        out = []
        for e in self.edges:
            if e.static:
                out.append(f"{e.parent} -> {e.child} (static)")
            else:
                lo, hi = e.span_ns
                out.append(
                    f"{e.parent} -> {e.child} ({e.stamps_ns.shape[0]} transforms, {(hi - lo) / 1e9:.3f} s)"
                )
        return out


def _continuous(q: NDArray[np.float64]) -> NDArray[np.float64]:
    """Unit quaternions (M, 4), each in the hemisphere of the one before (q and -q are one
    rotation; slerp between neighbours then takes the shorter arc without a test)."""
    q = q / np.linalg.norm(q, axis=1, keepdims=True)
    if q.shape[0] < 2:
        return q
    flips = np.einsum("ij,ij->i", q[1:], q[:-1]) < 0
    sign = np.concatenate(([1.0], np.where(np.cumsum(flips) % 2 == 1, -1.0, 1.0)))
    out: NDArray[np.float64] = q * sign[:, None]
    return out


class TfBuilder:
    """Collects the TransformStamped of /tf and /tf_static as a reader decodes them."""

    def __init__(self) -> None:
        self._moving: dict[tuple[str, str], tuple[list[Any], list[Any], list[Any]]] = {}
        self._static: dict[tuple[str, str], tuple[Sequence[float], Sequence[float]]] = {}
        self._chunks: dict[
            tuple[str, str], list[tuple[NDArray[np.int64], NDArray[np.float64], NDArray[np.float64]]]
        ] = {}

    def add(
        self, parent: str, child: str, stamp_ns: int, translation: Sequence[float],
        rotation: Sequence[float], *, static: bool,
    ) -> None:  # fmt: skip
        """One transform: T_parent_child at stamp_ns (translation xyz, rotation xyzw)."""
        key = (frame_name(parent), frame_name(child))
        if static:
            self._static[key] = (translation, rotation)  # a later /tf_static message replaces it
            return
        lists = self._moving.setdefault(key, ([], [], []))
        lists[0].append(int(stamp_ns))
        lists[1].append(translation)
        lists[2].append(rotation)

    def add_arrays(
        self, parent: str, child: str, stamps_ns: NDArray[np.int64], translation: NDArray[np.float64],
        rotation: NDArray[np.float64],
    ) -> None:  # fmt: skip
        """Many time-varying transforms of one edge at once ((M,), (M, 3), (M, 4))."""
        chunks = self._chunks.setdefault((frame_name(parent), frame_name(child)), [])
        chunks.append(
            (
                np.asarray(stamps_ns, dtype=np.int64).reshape(-1),
                np.asarray(translation, dtype=np.float64).reshape(-1, 3),
                np.asarray(rotation, dtype=np.float64).reshape(-1, 4),
            )
        )

    def same_as(self, other: TfBuilder) -> bool:
        """The same transforms, stamps and numbers, bit for bit (in the order given)."""
        if set(self._static) != set(other._static) or set(self._moving) != set(other._moving):
            return False
        for key, (p, q) in self._static.items():
            if not (np.array_equal(p, other._static[key][0]) and np.array_equal(q, other._static[key][1])):
                return False
        for key, lists in self._moving.items():
            if not all(
                np.array_equal(np.asarray(a), np.asarray(b))
                for a, b in zip(lists, other._moving[key], strict=True)
            ):
                return False
        return not self._chunks and not other._chunks

    @property
    def empty(self) -> bool:
        return not self._moving and not self._static and not self._chunks

    def tree(self, where: str = "tf") -> TfTree:
        """Per edge sorted by stamp (a repeated stamp keeps the last one given); an edge on
        /tf_static holds always, with its last transform."""
        grouped: dict[
            tuple[str, str], tuple[NDArray[np.int64], NDArray[np.float64], NDArray[np.float64]]
        ] = {}
        for key in {*self._moving, *self._chunks}:
            ns, ps, qs = self._moving.get(key, ([], [], []))
            parts = [
                (np.asarray(ns, dtype=np.int64), np.asarray(ps, dtype=np.float64).reshape(-1, 3),
                 np.asarray(qs, dtype=np.float64).reshape(-1, 4)),
                *self._chunks.get(key, []),
            ]  # fmt: skip
            grouped[key] = (
                np.concatenate([p[0] for p in parts]),
                np.concatenate([p[1] for p in parts]),
                np.concatenate([p[2] for p in parts]),
            )
        return _tree(grouped, self._static, where)


def tree_from_messages(
    transforms: Iterable[tuple[str, str, int, Sequence[float], Sequence[float], bool]],
    *,
    where: str = "tf",
) -> TfTree:
    """The tree from (parent frame, child frame, stamp [ns], translation xyz, rotation xyzw,
    static) of every TransformStamped in /tf and /tf_static, in any order."""
    build = TfBuilder()
    for parent, child, ns, p, q, static in transforms:
        build.add(parent, child, ns, p, q, static=static)
    return build.tree(where)


def _tree(
    grouped: Mapping[tuple[str, str], tuple[NDArray[np.int64], NDArray[np.float64], NDArray[np.float64]]],
    static: Mapping[tuple[str, str], tuple[Sequence[float], Sequence[float]]],
    where: str,
) -> TfTree:
    edges = []
    for (parent, child), (stamps, ps, qs) in grouped.items():
        if (parent, child) in static:
            continue  # published on both: tf2 treats the static one as holding always
        ns, p, q = stamps, ps, qs
        if np.any(ns[1:] < ns[:-1]):
            order = np.argsort(ns, kind="stable")
            ns, p, q = ns[order], p[order], q[order]
        _check_rotations(q, parent, child, where)
        keep = np.ones(ns.shape[0], dtype=bool)
        keep[:-1] = ns[1:] != ns[:-1]  # a repeated stamp: the last one given
        edges.append(Edge(parent, child, ns[keep], p[keep], _continuous(q[keep]), static=False))
    for (parent, child), (p1, q1) in static.items():
        q = np.asarray(q1, dtype=np.float64).reshape(1, 4)
        _check_rotations(q, parent, child, where)
        edges.append(
            Edge(parent, child, np.zeros(1, dtype=np.int64), np.asarray(p1, dtype=np.float64).reshape(1, 3),
                 _continuous(q), static=True)
        )  # fmt: skip
    return TfTree(edges)


def _check_rotations(q: NDArray[np.float64], parent: str, child: str, where: str) -> None:
    norm = np.linalg.norm(q, axis=1)
    bad = np.flatnonzero(~np.isfinite(norm) | (np.abs(norm - 1.0) > 1e-3))
    if bad.size:
        x, y, z, w = q[bad[0]].tolist()
        raise InputError(
            f"{where}: transform {parent!r} -> {child!r} number {int(bad[0]) + 1} (in stamp order): rotation "
            f"({x:.6g}, {y:.6g}, {z:.6g}, {w:.6g}) is not a unit quaternion (norm {norm[bad[0]]:.6g})"
        )
