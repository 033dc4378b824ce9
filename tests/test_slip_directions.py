"""The stick/slip merge (RefineParams.STICK_MERGE, segment/refine.slip_directions).

Analytic cases on hand-made batch estimates (the directions and contrasts derived by hand from
K and the bands), and one simulator-B take whose stick/slip boundary the merge removes while
every true change stays matched.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from numpy.typing import NDArray

from impercept import Params, estimate
from impercept.segment.batch import BatchEstimate
from impercept.segment.contrast import principal_of, stiffness_contrast
from impercept.segment.refine import refine_boundaries, slip_directions
from impercept.segment.score import score_boundaries
from impercept.simulate.family_b.experiments import suite_b

KV = 700.0
A = 0.5
LIMIT = 0.5 * KV  # DETERMINED x Kv at the default DETERMINED


def _est(k_diag: tuple[float, float, float], band: float) -> BatchEstimate:
    """A fit with K = diag(k_diag) and the band sqrt(A s g) = band along every direction."""
    theta = np.zeros((10, 3))
    theta[1:4, :] = np.diag(k_diag)  # theta_I[1 + b, a] = K[a, b]
    s = 1.0
    g = np.eye(10) * band**2 / (A * s)
    return BatchEstimate(theta, np.full((10, 3), band), np.eye(3) * s, g, 1000)


def _dirs(a: BatchEstimate, b: BatchEstimate) -> NDArray[np.float64]:
    normals = np.array([[0.0, 0.0], [0.0, 0.0], [1.0, 1.0]])  # both sides push along z
    vecs = np.concatenate((principal_of(a)[1], principal_of(b)[1]), axis=1)
    out = slip_directions(normals, vecs, a, b, A, KV, LIMIT)
    assert out is not None
    return out


def _has(dirs: NDArray[np.float64], axis: int) -> bool:
    return bool(np.any(np.abs(dirs[axis]) > 1 - 1e-9))


def test_sticking_is_left_out_and_keeps_no_boundary() -> None:
    # sliding (x free) against sticking (x at 650 +- 60: within its band of Kv, band <= Kv / 2);
    # the pad rigid along z on both sides
    slide, stick = _est((0.0, 0.0, 690.0), 60.0), _est((650.0, 0.0, 690.0), 60.0)
    dirs = _dirs(slide, stick)
    assert not _has(dirs, 0)  # x left out
    assert _has(dirs, 2)  # the normals stay
    # along x: |0 - 650| / (60 + 60) = 5.4, k_env 0 against rigid: the principal contrast is 2
    assert math.isclose(stiffness_contrast(slide, stick, A, KV), 2.0)
    # along what is left (z: 690 both, y: 0 both) nothing differs
    assert stiffness_contrast(slide, stick, A, KV, directions=dirs) < 1.0


def test_soft_or_undetermined_tangent_and_a_contact_gained_stay() -> None:
    slide = _est((0.0, 0.0, 690.0), 60.0)
    sponge = _est((300.0, 0.0, 690.0), 60.0)  # a soft contact met sideways: 300 < Kv - 60
    dirs = _dirs(slide, sponge)
    assert _has(dirs, 0)
    # along x: 300 / 120 = 2.5 bands, k_env 0 against 525: relative change 1, over 0.5
    assert math.isclose(stiffness_contrast(slide, sponge, A, KV, directions=dirs), 2.0)
    vague = _est((650.0, 0.0, 690.0), 400.0)  # rigid within a band wider than Kv / 2
    assert _has(_dirs(slide, vague), 0)
    stuck = _est((650.0, 650.0, 690.0), 60.0)  # sliding against stuck in x and y, the pad in z
    dirs = _dirs(slide, stuck)
    assert dirs.shape[1] == 2  # x, y stuck and z on the pad: rigid on the stiffer side, the normals left
    assert stiffness_contrast(slide, stuck, A, KV, directions=dirs) < 1.0
    # free motion (no stiffness beyond its band: 0 +- 60) against a stuck tip is a contact gained:
    # no direction is left out (None: the principal directions, as the rounds judge)
    free = _est((0.0, 0.0, 50.0), 60.0)
    normals = np.array([[0.0, 0.0], [0.0, 0.0], [1.0, 1.0]])
    vecs = np.concatenate((principal_of(free)[1], principal_of(stuck)[1]), axis=1)
    assert slip_directions(normals, vecs, free, stuck, A, KV, LIMIT) is None
    assert slip_directions(normals, vecs, stuck, free, A, KV, LIMIT) is None


def test_b_take_loses_its_stick_slip_boundary_only() -> None:
    # simulator B's weighing machine, seed 7001: a boundary at 2.18 s on the spring, 0.3 s from
    # the nearest stick/slip switch, kept by the stiffness along x alone (234 against 561 N/m)
    sc = next(s for s in suite_b("weighing-machine", 12) if s.seed == 7001)
    sim = sc.simulate()
    params, _ = Params().for_period(float(sim.time_s[1] - sim.time_s[0]))
    res = estimate(sim.time_s, sim.p_r_m, sim.f_N, params)
    changes = [c.t_s for c in sim.constraint_changes]
    neutral = [c.t_s for c in sim.changes if c.kind != "constraint"]
    scores = {}
    for on in (0.0, 1.0):
        rp = dataclasses.replace(params.refinement, STICK_MERGE=on)
        ref = refine_boundaries(dataclasses.replace(res, params=dataclasses.replace(params, refinement=rp)))
        scores[on] = score_boundaries(sim.time_s[ref.boundaries], changes, neutral)
    assert scores[0.0].false_positives == 1 and scores[0.0].misses == 0
    assert scores[1.0].false_positives == 0 and scores[1.0].misses == 0
    assert scores[1.0].true_positives == len(changes)
