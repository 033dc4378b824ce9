"""The boundaries inside a contact judged again after the phase cuts (segment/phase_cuts.py,
``RefineParams.PHASE_MERGE``): on one hand-guided wiping stroke over one stiff surface
(simulate/hand_wiping.py) no sliver beside an edge and no stroke boundary survives, and where
the surface under the tool turns soft 0.8 s after the onset, that change keeps its boundary.
The edges are the project's force ruler (bench/real_edges.py) on the noiseless force; the change
instant is the one the test builds in."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.typing import NDArray

from bench.real_edges import contacts_of
from impercept import Params, estimate
from impercept.segment import segment_log
from impercept.segment.phase_cuts import inside_contacts
from impercept.segment.refine import contact_frame
from impercept.simulate.hand_wiping import HandWiping, Stroke, hand_wiping

STROKE = Stroke(3.0, 11.0, 20.0, 0.8, 0.8, 0.7)
K_RIGID = 20_000.0
"""hand_wiping's default surface stiffness [N/m]."""
K_SOFT = 500.0
"""The soft surface's stiffness [N/m]: its apparent stiffness with the virtual effector (Kv 700
N/m), 500 x 700 / 1200 = 292 N/m, is well apart from the rigid one's 676 N/m."""


def _bounds(sim: HandWiping, p_m: NDArray[np.float64], phase_merge: float) -> NDArray[np.float64]:
    used, _ = Params().replace(**{"refinement.PHASE_MERGE": phase_merge}).for_period(0.01)
    segments, _ = segment_log(estimate(sim.time_s, p_m, sim.f_N, used))
    return np.array([s.t_start_s for s in segments[1:]])


def _softened(sim: HandWiping, t_change_s: float) -> NDArray[np.float64]:
    """The tip's path with the surface's compliance 1/k going from 1/K_RIGID to 1/K_SOFT over
    0.05 s from t_change_s: in contact the tip sits push x compliance below the surface."""
    x = np.clip((sim.time_s - t_change_s) / 0.05, 0.0, 1.0)
    compliance = 1 / K_RIGID + (1 / K_SOFT - 1 / K_RIGID) * x * x * (3 - 2 * x)
    p = sim.p_r_m.copy()
    p[:, 2] += sim.push_N / K_RIGID - sim.push_N * compliance
    return p


def test_one_surface_leaves_one_boundary_at_each_edge_and_none_inside() -> None:
    sim = hand_wiping((STROKE,), duration_s=15.0, seed=1)
    ((on, off),) = contacts_of(sim.time_s, sim.f_clean_N[:, 2], 0.01)
    merged = _bounds(sim, sim.p_r_m, 1.0)
    for edge in (on, off):
        assert np.count_nonzero(np.abs(merged - edge) <= 0.5) == 1, (edge, merged)
    assert not np.any((merged > on + 0.5) & (merged < off - 0.5)), merged
    # the cuts alone leave a sliver beside the onset and a stroke boundary inside
    cut = _bounds(sim, sim.p_r_m, 0.0)
    assert np.count_nonzero(np.abs(cut - on) <= 0.5) == 2, cut
    assert np.any((cut > on + 0.5) & (cut < off - 0.5)), cut


def test_a_surface_turning_soft_beside_the_onset_keeps_its_boundary() -> None:
    for seed in (0, 1, 2):
        sim = hand_wiping((STROKE,), duration_s=15.0, seed=seed)
        ((on, off),) = contacts_of(sim.time_s, sim.f_clean_N[:, 2], 0.01)
        t_change = on + 0.8
        merged = _bounds(sim, _softened(sim, t_change), 1.0)
        assert np.min(np.abs(merged - t_change)) <= 0.15, (seed, t_change, merged)
        assert np.min(np.abs(merged - on)) <= 0.5 and np.min(np.abs(merged - off)) <= 0.5, (seed, merged)


def test_inside_contacts_excepts_the_edges() -> None:
    # pieces (first, last, is contact): free 0..99, contact 100..199, free 200..299; the release's
    # boundary sits at the contact's last sample (phase_cuts.phase_edges)
    pieces = [(0, 99, False), (100, 199, True), (200, 299, False)]
    bounds = np.array([50, 100, 150, 180, 199, 250], dtype=np.int64)
    assert inside_contacts(bounds, pieces) == frozenset({150, 180})
    assert inside_contacts(bounds, [(0, 299, False)]) == frozenset()


def test_the_contact_frame_sees_a_tangent_stiffness_but_not_frictions_coupling() -> None:
    normals = np.array([[0.0, 0.6], [0.0, 0.0], [1.0, 0.8]])  # two sides' normals (3, 2)
    frame = contact_frame(normals)
    assert frame.shape == (3, 4) and np.array_equal(frame[:, :2], normals)
    mean = (normals[:, 0] + normals[:, 1]) / np.linalg.norm(normals[:, 0] + normals[:, 1])
    t = frame[:, 2:]
    np.testing.assert_allclose(t.T @ t, np.eye(2), atol=1e-12)
    np.testing.assert_allclose(mean @ t, 0.0, atol=1e-12)
    # straight down on a surface (normal z): friction mu k along the stroke couples the push to a
    # tangent, K = [[0, 0, mu k], [0, 0, 0], [0, 0, k]] as the stroke runs along x, its column
    # along y as it turns; v^T K v along the tangents stays 0, along the normal k
    frame = contact_frame(np.array([[0.0, 0.0], [0.0, 0.0], [1.0, 1.0]]))
    k, mu = 20_000.0, 0.3
    for direction in (0, 1):
        K = np.zeros((3, 3))
        K[2, 2], K[direction, 2] = k, mu * k
        quad = np.einsum("im,ij,jm->m", frame, K, frame)
        np.testing.assert_allclose(quad, [k, k, 0.0, 0.0], atol=1e-9)
    # a sponge met sideways (stiffness 300 N/m along y) shows along a tangent
    K = np.diag([0.0, 300.0, k])
    quad = np.einsum("im,ij,jm->m", frame, K, frame)
    assert quad[2:].max() == pytest.approx(300.0)
