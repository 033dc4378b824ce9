"""The tf tree against hand-derived transforms and scipy's rotations (an independent slerp)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation, Slerp

from impercept.errors import InputError
from impercept.read.ros.tf_tree import TfBuilder, quat_to_matrix, tree_from_messages

S = 1_000_000_000


def _q(axis: str, deg: float) -> list[float]:
    """x y z w of a rotation of ``deg`` about a coordinate axis, written out by hand."""
    h = math.radians(deg) / 2
    v = {"x": [1, 0, 0], "y": [0, 1, 0], "z": [0, 0, 1]}[axis]
    return [math.sin(h) * c for c in v] + [math.cos(h)]


def _homogeneous(p: list[float], q: list[float]) -> NDArray[np.float64]:
    m = np.eye(4)
    m[:3, :3] = Rotation.from_quat(q).as_matrix()
    m[:3, 3] = p
    return m


def test_chain_of_known_rotations_maps_a_point_as_derived_by_hand() -> None:
    # base -> a: Rz(90) then (1, 0, 0); a -> b: Rx(90) then (0, 2, 0), both static.
    # (0, 0, 1) in b -> Rx(90) (0, 0, 1) + (0, 2, 0) = (0, -1, 0) + (0, 2, 0) = (0, 1, 0) in a
    #               -> Rz(90) (0, 1, 0) + (1, 0, 0) = (-1, 0, 0) + (1, 0, 0) = (0, 0, 0) in base
    tree = tree_from_messages(
        [
            ("base", "a", 0, [1, 0, 0], _q("z", 90), True),
            ("/a", "b", 0, [0, 2, 0], _q("x", 90), True),  # ROS 1's leading slash is the same frame
        ]
    )
    t = np.array([0, 5 * S, -7 * S], dtype=np.int64)  # static edges hold at any time
    tr = tree.lookup("base", "b", t)
    np.testing.assert_allclose(tr.apply(np.tile([0.0, 0.0, 1.0], (3, 1))), np.zeros((3, 3)), atol=1e-15)
    # a force along b's z is along a's -y, then base's +x
    np.testing.assert_allclose(
        tr.rotate(np.tile([0.0, 0.0, 2.0], (3, 1))), np.tile([2.0, 0, 0], (3, 1)), atol=1e-15
    )
    assert tree.root("b") == "base"
    assert tree.leaves_below("base") == ["b"]


def test_composition_against_its_inverse_and_4x4_matrices_across_branches() -> None:
    rng = np.random.default_rng(3)
    quats = Rotation.random(4, random_state=5).as_quat()
    trans = rng.normal(size=(4, 3))
    edges = [("w", "a", 0), ("a", "b", 1), ("w", "c", 2), ("c", "d", 3)]
    tree = tree_from_messages([(p, c, 0, trans[i], quats[i], True) for p, c, i in edges])
    t = np.zeros(2, dtype=np.int64)
    h = [_homogeneous(trans[i].tolist(), quats[i].tolist()) for i in range(4)]
    want = np.linalg.inv(h[2] @ h[3]) @ (h[0] @ h[1])  # T_d_b = T_w_d^-1 T_w_b
    got = tree.lookup("d", "b", t)
    np.testing.assert_allclose(got.matrices()[0], want[:3, :3], atol=1e-14)
    np.testing.assert_allclose(got.translation[0], want[:3, 3], atol=1e-14)
    back = tree.lookup("b", "d", t).compose(got)  # T_b_d T_d_b = identity
    np.testing.assert_allclose(back.translation, 0.0, atol=1e-14)
    np.testing.assert_allclose(back.matrices(), np.tile(np.eye(3), (2, 1, 1)), atol=1e-14)
    np.testing.assert_allclose(tree.lookup("b", "b", t).translation, 0.0)


def test_slerp_midpoint_and_linear_translation_between_stamps() -> None:
    # about z from 0 to 90 degrees in 1 s: at 0.5 s, 45 degrees; the translation halfway
    tree = tree_from_messages(
        [
            ("base", "tool", 0, [0, 0, 0], _q("z", 0), False),
            ("base", "tool", S, [2, 0, 4], _q("z", 90), False),
        ]
    )
    got = tree.lookup("base", "tool", np.array([S // 2, S // 4, 0, S], dtype=np.int64))
    np.testing.assert_allclose(got.rotation[0], _q("z", 45), atol=1e-15)
    np.testing.assert_allclose(got.rotation[1], _q("z", 22.5), atol=1e-15)
    np.testing.assert_allclose(got.translation[:2], [[1, 0, 2], [0.5, 0, 1]], atol=1e-15)
    np.testing.assert_array_equal(got.rotation[3], _q("z", 90))  # at a stamp: the stored value


def test_the_shorter_arc_whatever_the_sign_of_the_published_quaternion() -> None:
    # -q is the same rotation as q: a driver may publish either; 10 -> 30 degrees passes 20
    q1 = [-c for c in _q("y", 30)]
    tree = tree_from_messages(
        [("a", "b", 0, [0, 0, 0], _q("y", 10), False), ("a", "b", 2 * S, [0, 0, 0], q1, False)]
    )
    m = quat_to_matrix(tree.lookup("a", "b", np.array([S], dtype=np.int64)).rotation)[0]
    np.testing.assert_allclose(m, Rotation.from_euler("y", 20, degrees=True).as_matrix(), atol=1e-15)


def test_a_time_varying_chain_against_scipy_slerp_at_many_times() -> None:
    rng = np.random.default_rng(11)
    stamps = np.sort(rng.choice(np.arange(0, 10 * S, S // 1000), size=50, replace=False)).astype(np.int64)
    build = TfBuilder()
    rots, trans = [], []
    for name, parent in (("l1", "base"), ("l2", "l1"), ("tip", "l2")):
        r = Rotation.random(stamps.shape[0], random_state=int(rng.integers(1 << 30)))
        p = rng.normal(size=(stamps.shape[0], 3))
        build.add_arrays(parent, name, stamps, p, r.as_quat())
        rots.append(Slerp(stamps.astype(np.float64), r))
        trans.append(p)
    build.add("tip", "probe", 0, [0.0, 0.0, 0.1], _q("x", 180), static=True)
    tree = build.tree()
    t = rng.integers(stamps[0], stamps[-1], size=2000, dtype=np.int64)
    got = tree.lookup("base", "probe", t)
    acc = np.tile(np.eye(4), (t.shape[0], 1, 1))
    for r, p in zip(rots, trans, strict=True):
        step = np.tile(np.eye(4), (t.shape[0], 1, 1))
        step[:, :3, :3] = r(t.astype(np.float64)).as_matrix()
        step[:, :3, 3] = np.column_stack([np.interp(t, stamps, p[:, a]) for a in range(3)])
        acc = acc @ step
    acc = acc @ _homogeneous([0.0, 0.0, 0.1], _q("x", 180))
    np.testing.assert_allclose(got.matrices(), acc[:, :3, :3], atol=1e-12)
    np.testing.assert_allclose(got.translation, acc[:, :3, 3], atol=1e-12)


def test_refuses_to_extrapolate_naming_the_frame_and_its_span() -> None:
    tree = tree_from_messages(
        [
            ("base", "l1", 0, [0, 0, 0], _q("z", 0), True),
            ("l1", "tip", 2 * S, [0, 0, 0], _q("z", 0), False),
            ("l1", "tip", 3 * S, [0, 0, 0], _q("z", 10), False),
        ]
    )
    tree.lookup("base", "tip", np.array([2 * S, 3 * S], dtype=np.int64))
    with pytest.raises(
        InputError,
        match=r"frame 'tip' \(from 'l1'\) is known from t = 1\.000000 to 2\.000000 s only; "
        r"asked at t = 2\.500000",
    ):
        tree.lookup("base", "tip", np.array([2 * S, 3 * S + S // 2], dtype=np.int64), origin_ns=S)
    assert tree.span_ns("base", "tip") == (2 * S, 3 * S)


def test_unknown_disconnected_and_two_parent_frames_are_refused() -> None:
    tree = tree_from_messages(
        [("a", "b", 0, [0, 0, 0], _q("z", 0), True), ("c", "d", 0, [0, 0, 0], _q("z", 0), True)]
    )
    with pytest.raises(InputError, match="no frame 'e'"):
        tree.lookup("a", "e", np.zeros(1, dtype=np.int64))
    with pytest.raises(InputError, match="separate trees"):
        tree.lookup("a", "d", np.zeros(1, dtype=np.int64))
    with pytest.raises(InputError, match="two parents"):
        tree_from_messages(
            [("a", "b", 0, [0, 0, 0], _q("z", 0), True), ("c", "b", 0, [0, 0, 0], _q("z", 0), True)]
        )
    with pytest.raises(InputError, match="not a unit quaternion"):
        tree_from_messages([("a", "b", 0, [0, 0, 0], [0, 0, 0, 2], True)])
