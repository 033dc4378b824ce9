"""The compiled twins in the merging's judgement (segment/contrast.py, refine.py) against the
numpy forms they stand in for.

``symmetric_eigh.sym_eigh`` (np.linalg.eigh's LAPACK gufunc called directly), ``_contrast_known``
(stiffness_contrast's one-call path when the principal directions are given) and
``boundary_state``'s compiled body must give the same bits as the Python path; ``slip_kept``
(refine.slip_directions' tests) sums its quadratic forms in another order than
numpy's v @ M @ v, so it is held to the same decisions, on cases away from the thresholds;
refine._nearest_online to _Segments._online's numpy form.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.typing import NDArray

from impercept.params import RefineParams
from impercept.segment.batch import BatchEstimate
from impercept.segment.contrast import boundary_state, principal_of, slip_kept, stiffness_contrast
from impercept.segment.refine import _nearest_online
from impercept.segment.symmetric_eigh import sym_eigh

A = 0.5


def _random_est(
    rng: np.random.Generator, scale: float, k: NDArray[np.float64] | None = None
) -> BatchEstimate:
    """A fit with a random (or the given) K, and random symmetric positive S and G."""
    theta = rng.normal(size=(10, 3))
    theta[1:4, :] = (rng.normal(size=(3, 3)) * scale if k is None else k).T  # theta_I[1 + b, a] = K[a, b]
    s = rng.normal(size=(3, 3))
    g = rng.normal(size=(10, 10)) * 1e-3
    return BatchEstimate(theta, np.abs(rng.normal(size=(10, 3))), s @ s.T + np.eye(3), g @ g.T, 500)


@pytest.mark.parametrize("kv", [700.0, math.inf])
def test_the_one_call_contrast_is_the_python_paths_bits(kv: float) -> None:
    rng = np.random.default_rng(3)
    rp = RefineParams()
    for trial in range(60):
        fixed = 250.0 * np.eye(3) if trial % 10 == 0 else None  # a repeated eigenvalue: the Python path
        a, b = _random_est(rng, 400.0, fixed), _random_est(rng, 400.0)
        principal = (principal_of(a), principal_of(b))
        motion = (float(rng.uniform(0.5, 20.0)), float(rng.uniform(0.5, 20.0)))
        normals = rng.normal(size=(3, 4))
        normals /= np.linalg.norm(normals, axis=0)
        for directions in (None, normals):
            slow = stiffness_contrast(a, b, A, kv, *motion, rp=rp, directions=directions)  # the Python path
            fast = stiffness_contrast(a, b, A, kv, *motion, rp=rp, principal=principal, directions=directions)
            assert np.float64(fast).tobytes() == np.float64(slow).tobytes()


def test_a_fit_with_a_non_finite_stiffness_is_infinitely_far_on_either_path() -> None:
    rng = np.random.default_rng(4)
    a, b = _random_est(rng, 400.0), _random_est(rng, 400.0)
    principal = (principal_of(a), principal_of(b))
    a.theta_I[2, 1] = math.nan
    assert stiffness_contrast(a, b, A, 700.0, principal=principal) == math.inf


def test_the_compiled_boundary_state_is_the_float_formula_bit_for_bit() -> None:
    rng = np.random.default_rng(5)
    p = rng.normal(size=(50, 3)) * 0.3
    t = 1 / 1000.0
    for k in (2, 17, 49):
        q0, q1, q2 = (p[j].tolist() for j in (k, k - 1, k - 2))
        literal = np.array(
            [1.0]
            + [0.25 * (q0[i] + q2[i]) + 0.5 * q1[i] for i in range(3)]
            + [(q0[i] - q2[i]) / (2.0 * t) for i in range(3)]
            + [(q0[i] - 2.0 * q1[i] + q2[i]) / t**2 for i in range(3)]
        )
        assert boundary_state(p, t, k).tobytes() == literal.tobytes()


def _band(est: BatchEstimate, v: NDArray[np.float64]) -> float:
    return math.sqrt(max(0.0, A * float(v @ est.s_eff @ v) * float(v @ est.g[1:4, 1:4] @ v)))


def _numpy_slip(
    a: BatchEstimate, b: BatchEstimate, vecs: NDArray[np.float64], kv: float, limit: float
) -> list[bool] | None:
    """slip_directions' tests in numpy, as they were written before slip_kept."""
    for side in (a, b):
        lam, vec = principal_of(side)
        if not lam[2] > _band(side, vec[:, 2]):
            return None
    out = []
    for j in range(vecs.shape[1]):
        v = vecs[:, j]
        ks = [float(v @ side.theta_I[1:4, :].T @ v) for side in (a, b)]
        bands = [_band(side, v) for side in (a, b)]
        stiff = int(np.argmax(ks))
        out.append(not (ks[stiff] >= kv - bands[stiff] and bands[stiff] <= limit))
    return out


def test_slip_kept_makes_the_numpy_forms_decisions() -> None:
    rng = np.random.default_rng(6)
    kv, seen = 700.0, set()
    for _ in range(300):
        a = _random_est(rng, 500.0)
        b = _random_est(rng, 500.0)
        for est in (a, b):
            est.g[1:4, 1:4] *= 10 ** rng.uniform(-2, 2)  # bands from well below to beyond the limit
        vecs = np.concatenate((principal_of(a)[1], principal_of(b)[1]), axis=1)
        limit = float(rng.uniform(50.0, 800.0))
        want = _numpy_slip(a, b, vecs, kv, limit)
        (lam_a, vec_a), (lam_b, vec_b) = principal_of(a), principal_of(b)
        c = np.ascontiguousarray
        touch, keep = slip_kept(
            c(vecs), c(a.theta_I[1:4, :].T), c(b.theta_I[1:4, :].T), a.s_eff, c(a.g[1:4, 1:4]), b.s_eff,
            c(b.g[1:4, 1:4]), float(lam_a[2]), float(lam_b[2]), c(vec_a[:, 2]), c(vec_b[:, 2]), A, kv, limit,
        )  # fmt: skip
        assert touch == (want is not None)
        if want is not None:
            assert keep.tolist() == want
            seen.update(want)
    assert seen == {True, False}  # both decisions were made


def test_sym_eigh_is_numpys_eigh_bit_for_bit() -> None:
    rng = np.random.default_rng(7)
    cases = [np.zeros((3, 3)), 700.0 * np.eye(3), np.diag([0.0, 0.0, 1.0]), np.ones((3, 3))]
    cases.append(np.diag([1e200, 1.0, 0.0]))  # beyond 1e150: np.linalg.eigh itself
    for _ in range(300):
        k = rng.normal(size=(3, 3)) * 10 ** rng.uniform(-100, 100)
        cases.append(0.5 * (k + k.T))
    for m in cases:
        lam, vec = sym_eigh(m)
        want = np.linalg.eigh(m)
        assert lam.tobytes() == want[0].tobytes() and vec.tobytes() == want[1].tobytes()
    with pytest.raises(np.linalg.LinAlgError):  # np.linalg.eigh's own error where it does not converge
        sym_eigh(np.full((3, 3), math.nan))


def _numpy_online(online_cu: NDArray[np.float64], here: float, u: float, at: NDArray[np.float64]) -> bool:
    gap = np.abs(online_cu - here)
    j = int(np.argmin(gap))
    if gap[j] > u:
        return False
    return bool(np.all(np.abs(at - online_cu[j]) >= gap[j]))


def test_the_compiled_online_test_is_the_numpy_forms() -> None:
    rng = np.random.default_rng(8)
    seen = set()
    for _ in range(500):
        online = np.sort(np.round(rng.uniform(0.0, 20.0, int(rng.integers(1, 8))), 1))  # ties too
        at = np.sort(np.round(rng.uniform(0.0, 20.0, int(rng.integers(1, 8))), 1))
        here = float(at[int(rng.integers(at.size))])
        want = _numpy_online(online, here, 1.0, at)
        assert _nearest_online(online, here, 1.0, at) == want
        seen.add(want)
    assert seen == {True, False}
