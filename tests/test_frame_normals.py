"""The contact frame's normals in the merge within contacts (segment/refine._Segments.frame_normals,
directions.contact_normal ``stiffest``): each side's left eigenvector of K with the largest
eigenvalue within the friction cone of its mean force. A fit over the stretch where a wiping push
ramps up along one stroke direction determines friction's coupling of the push to that tangent
(K_tn) strongly, and a left eigenvector of its tangential block then lies as near the mean force as
the normal does; along it, or along the mean force, v^T K v reads the coupling, not the surface."""

from __future__ import annotations

import math

import numpy as np

from impercept.segment.directions import contact_normal
from impercept.segment.refine import contact_frame

K_N = 600.0
"""The surface's apparent normal stiffness [N/m], the same on both sides of the boundary."""


def _theta(k: np.ndarray) -> np.ndarray:
    """theta_I (10, 3) with K[a, b] = theta_I[1 + b, a] (directions.contact_normal's layout)."""
    theta = np.zeros((10, 3))
    theta[1:4, :] = k.T
    return theta


def _ramp_fit() -> np.ndarray:
    """K of a fit over a push ramp on a surface with normal z: f_z = K_N z, f_x = 200 x - 1600 z
    (a strong coupling of the push to the stroke's tangent x). Its left eigenvectors, u^T K =
    lambda u^T: z (lambda = K_N, column x gives u_x = 0 unless lambda = 200); y (lambda = 0); and
    for lambda = 200, u_z = -1600 u_x / (200 - K_N) = 4 u_x: (1, 0, 4) / sqrt(17), 14 degrees off z."""
    return np.array([[200.0, 0.0, -1600.0], [0.0, 0.0, 0.0], [0.0, 0.0, K_N]])


def test_the_stiffest_left_eigenvector_in_the_cone_is_the_normal_not_the_nearest() -> None:
    k = _ramp_fit()
    mean = np.array([0.3, 0.0, 1.0])  # the mean force, tilted 16.7 degrees off z (offset, friction)
    spurious = np.array([1.0, 0.0, 4.0]) / math.sqrt(17.0)
    # the tangential eigenvector is nearer the mean force (cos 0.9989) than the normal (cos 0.958)
    assert spurious @ mean / np.linalg.norm(mean) > 0.998
    assert mean[2] / np.linalg.norm(mean) < 0.96
    np.testing.assert_allclose(contact_normal(_theta(k), mean), spurious, atol=1e-12)
    n = contact_normal(_theta(k), mean, stiffest=True)
    assert n is not None
    np.testing.assert_allclose(n, [0.0, 0.0, 1.0], atol=1e-12)
    np.testing.assert_allclose(n @ k, K_N * n, atol=1e-9)  # n^T K = k_n n^T
    # outside the 45-degree cone nothing is taken, stiffest or not
    assert contact_normal(_theta(k), np.array([1.0, 0.0, 0.0]), stiffest=True) is None


def test_along_the_stiffest_normals_the_frame_sees_the_same_surface_on_both_sides() -> None:
    # the rest of the stroke: the same surface, friction mu K_N along x averaged over the strokes
    a, b = _ramp_fit(), np.array([[0.0, 0.0, 0.3 * K_N], [0.0, 0.0, 0.0], [0.0, 0.0, K_N]])
    mean = np.array([0.3, 0.0, 1.0]) / math.hypot(0.3, 1.0)
    # along the mean force: v^T K v = (0.09 * 200 - 0.3 * 1600 + K_N) / 1.09 against
    # (0.3 * 0.3 K_N + K_N) / 1.09: 126.6 against 600, the coupling read as a softer surface
    assert math.isclose(mean @ a @ mean, (18.0 - 480.0 + K_N) / 1.09)
    assert math.isclose(mean @ b @ mean, (0.09 * K_N + K_N) / 1.09)
    normals = np.column_stack([contact_normal(_theta(k), mean, stiffest=True) for k in (a, b)])
    frame = contact_frame(normals)
    quad_a = np.einsum("im,ij,jm->m", frame, a, frame)
    quad_b = np.einsum("im,ij,jm->m", frame, b, frame)
    np.testing.assert_allclose(quad_a[:2], [K_N, K_N], atol=1e-9)
    np.testing.assert_allclose(quad_b[:2], [K_N, K_N], atol=1e-9)
    # along the tangents (x, y up to sign and rotation), t^T K t: 200 cos^2 of x's share against 0,
    # the ramp's tangential stiffness, which the contrast weighs with its band
    t = frame[:, 2:]
    np.testing.assert_allclose(quad_a[2:], 200.0 * t[0] ** 2, atol=1e-9)
    np.testing.assert_allclose(quad_b[2:], 0.0, atol=1e-9)
