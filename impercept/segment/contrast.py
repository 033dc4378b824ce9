"""What tells two neighbouring segments apart: their stiffness, and the force at their boundary.

Pure functions on two BatchEstimates (segment/batch.py), used by the refinement's merging
(segment/refine.py). A boundary stays when either measure exceeds 1:

- ``stiffness_contrast``: along some principal direction the stiffness differs by more than
  both sides' standard errors AND the environment's own stiffness changes by more than
  ``RELATIVE_CHANGE`` (a contact gained or lost, a spring bottoming out);
- ``force_jump`` / (``FORCE_JUMP`` x the log's force scale): the two models disagree about
  the force at the boundary itself (a contact pressed at constant force changes the force
  offset c, not the stiffness).

A side's standard error grows with how far its fit is from a passive environment
(``passivity_defect``): an environment stores energy, so its stiffness is positive
semi-definite; a clearly negative principal stiffness is the signature of forces that are not
the environment's (a hand modulating its push stroke by stroke, Coulomb friction along a
curved stroke, which is collinear with position on an ellipse), and the fitted K is then
not known better than that.

The constants (RELATIVE_CHANGE, MOTION_POWER, PASSIVITY, FORCE_JUMP, FORCE_SCALE_PERCENTILE) are
fields of ``params.RefineParams``; their measurements are in docs/segmentation.md. PASSIVITY = 2
was chosen on the suite and six real demonstrations (false boundaries / edges found: 0: 78 / 14 of
24; 2: 46 / 13; 3 and 4 lose edges); FORCE_JUMP = 0.3 keeps sponge contacts whose stiffness is
barely seen (mousepad-sponge F1 0.945 without it, 0.962 with it), while a spring cut anywhere
gives two models that agree at the cut.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

from impercept.params import RefineParams
from impercept.segment.batch import BatchEstimate
from impercept.segment.forcenorms import deviation_norms
from impercept.segment.medians import median_columns, percentile_in_place
from impercept.segment.symmetric_eigh import sym_eigh

_DEFAULT = RefineParams()

__all__ = [
    "Principal",
    "boundary_contrast",
    "boundary_state",
    "determined_directions",
    "force_jump",
    "force_scale",
    "passivity_defect",
    "principal_of",
    "relative_env_change",
    "sides_contrast",
    "slip_kept",
    "stiffness_contrast",
]

def _k_env(k: float, kv: float) -> float:
    """The environment's own stiffness behind an apparent one seen through Kv (inf: rigid)."""
    if not math.isfinite(kv):
        return k
    if k >= kv:
        return math.inf
    return k * kv / (kv - k) if k > 0 else k


def _relative(k1: float, k2: float) -> float:
    """|k1 - k2| / max(|k1|, |k2|) of two environment stiffnesses (inf: rigid)."""
    if math.isinf(k1) and math.isinf(k2):
        return 0.0
    if math.isinf(k1) or math.isinf(k2):
        return 1.0
    top = max(abs(k1), abs(k2))
    return abs(k1 - k2) / top if top > 0 else 0.0


def relative_env_change(a: BatchEstimate, b: BatchEstimate, v: NDArray[np.float64], kv: float) -> float:
    """|k_env,a - k_env,b| / max(|k_env,a|, |k_env,b|) along the unit vector v (3,) (inf: rigid)."""
    ka = float(v @ a.theta_I[1:4, :].T @ v)
    kb = float(v @ b.theta_I[1:4, :].T @ v)
    return _relative(_k_env(ka, kv), _k_env(kb, kv))


def _bands(est: BatchEstimate, vecs: NDArray[np.float64], a_param: float) -> NDArray[np.float64]:
    """Half-widths sqrt(A (v^T S v)(v^T G_KK v)) of v^T K v for each column v of vecs (3, m)."""
    s = np.einsum("im,ij,jm->m", vecs, est.s_eff, vecs)
    g = np.einsum("im,ij,jm->m", vecs, est.g[1:4, 1:4], vecs)
    out: NDArray[np.float64] = np.sqrt(np.maximum(0.0, a_param * s * g))
    return out


Principal = tuple[NDArray[np.float64], NDArray[np.float64]]
"""The eigenvalues (3,) ascending and unit eigenvectors (3, 3) of a fit's sym(K)."""


def principal_of(est: BatchEstimate) -> Principal:
    """``Principal`` of est's sym(K), K = theta_I[1:4].T."""
    k = est.theta_I[1:4, :].T
    return sym_eigh(0.5 * (k + k.T))


def _degenerate_runs(lam: NDArray[np.float64], rtol: float) -> list[tuple[int, int]]:
    """(start, stop) of each run of >= 2 ascending eigenvalues lam (m,) whose neighbours differ
    by at most rtol x max |lam| (equal up to rounding)."""
    vals = lam.tolist()  # plain floats: a few comparisons, called on every contrast
    tol = rtol * max(abs(vals[0]), abs(vals[-1]))  # max |lam| of ascending values
    runs: list[tuple[int, int]] = []
    start = 0
    for j in range(1, len(vals) + 1):
        if j == len(vals) or not vals[j] - vals[j - 1] <= tol:
            if j - start >= 2:
                runs.append((start, j))
            start = j
    return runs


def _along_other(own: Principal, other: BatchEstimate, rtol: float) -> Principal:
    """own (the eigenvalues and vectors of one side's sym(K)) with the vectors of each repeated
    eigenvalue replaced by the basis of its eigenspace P that diagonalises the other side's
    sym(K) restricted to P (ascending): the directions in P where the other side's stiffness,
    and so the difference (constant on P for this side), is extreme. own unchanged (the same
    arrays) when no eigenvalue repeats."""
    lam, vec = own
    runs = _degenerate_runs(lam, rtol)
    if not runs:
        return own
    k = other.theta_I[1:4, :].T
    k_sym = 0.5 * (k + k.T)
    vec = vec.copy()
    for start, stop in runs:
        q = vec[:, start:stop]  # an orthonormal basis of the eigenspace, any rotation of it
        _, w = sym_eigh(q.T @ k_sym @ q)  # the other side's stiffness within it (np.linalg.eigh's bits)
        vec[:, start:stop] = q @ w
    return lam, vec


def determined_directions(
    a: BatchEstimate, b: BatchEstimate, principal: tuple[Principal, Principal], rtol: float = 1e-9
) -> tuple[Principal, Principal]:
    """Each side's ``Principal`` with the eigenvectors of a repeated principal stiffness (equal
    within rtol x the largest, numerical: a rigid hold's sym(K) = Kv I to 1e-13) made
    determined: any rotation of them is as much a principal direction of that side, so they
    are rounding noise; along them this side's stiffness is the same, and the other's
    extremes there are along the eigenvectors of its sym(K) restricted to the eigenspace
    (``_along_other``). The contrast taken along the result does not depend on the rotation
    (K = k I against an anisotropic side: the other side's principal directions)."""
    pa, pb = principal
    return _along_other(pa, b, rtol), _along_other(pb, a, rtol)


def _principal(est: BatchEstimate) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """K (3, 3) = theta_I[1:4].T, and the eigenvalues (3,) ascending and vectors (3, 3) of sym(K)."""
    lam, vec = principal_of(est)
    return est.theta_I[1:4, :].T, lam, vec


def passivity_defect(est: BatchEstimate, a_param: float) -> float:
    """How far the softest principal stiffness of sym(K) lies below zero beyond its band [N/m].

    0 for any fit consistent with a passive spring (K positive semi-definite within its
    uncertainty); max(0, -lambda_min - band(v_min)) otherwise.
    """
    _, lam, vec = _principal(est)
    return max(0.0, -float(lam[0]) - float(_bands(est, vec[:, :1], a_param)[0]))


def stiffness_contrast(
    a: BatchEstimate,
    b: BatchEstimate,
    a_param: float,
    kv: float,
    motion_a: float = 1.0,
    motion_b: float = 1.0,
    rp: RefineParams = _DEFAULT,
    principal: tuple[Principal, Principal] | None = None,
    directions: NDArray[np.float64] | None = None,
) -> float:
    """How clearly two estimates differ in stiffness: > 1 means a different constraint.

    Along each principal direction v of either estimate's sym(K), the apparent stiffnesses
    k_i = v^T K_i v (bands b_i, segment/directions.py) must differ by more than both standard
    errors together, se_i = max(b_i / sqrt(motion_i), PASSIVITY * defect_i), AND the
    environment's own stiffnesses k_env = k Kv / (Kv - k) by more than ``RELATIVE_CHANGE`` of
    the stiffer: a contact gained or lost, a spring bottoming out, change the environment's
    stiffness several-fold (a rigid stop is infinitely stiff), while a hand changing its grip,
    or friction changing sign with the stroke, moves K by less than its own spread. Returns
    the max over v of min(|dk| / (se_1 + se_2), relative change of k_env / RELATIVE_CHANGE).
    ``principal``: each side's ``principal_of`` if already known (the same numbers). The
    vectors of a repeated principal stiffness are made determined first
    (``determined_directions``).
    ``directions`` (3, m): judge along these unit vectors instead of the principal directions
    (CONTRAST_ALONG_NORMALS: the two sides' contact normals); the passivity defects stay each
    side's own (along its softest principal direction).
    """
    root_a, root_b = max(motion_a, 1.0) ** (rp.MOTION_POWER / 2), max(motion_b, 1.0) ** (rp.MOTION_POWER / 2)
    if principal is not None:  # the same numbers in one compiled call where no eigenvalue repeats
        (lam_a, vec_a), (lam_b, vec_b) = principal
        known, out = _contrast_known(
            a.theta_I, b.theta_I, a.s_eff, a.g, b.s_eff, b.g, lam_a, vec_a, lam_b, vec_b,
            _NO_DIRECTIONS if directions is None else directions, directions is not None, a_param, kv,
            root_a, root_b, rp.PASSIVITY, rp.RELATIVE_CHANGE, 1e-9,
        )  # fmt: skip
        if known:
            return out
    ka, kb = a.theta_I[1:4, :].T, b.theta_I[1:4, :].T
    if not (np.isfinite(ka).all() and np.isfinite(kb).all()):
        return math.inf
    principal = principal or (principal_of(a), principal_of(b))
    (lam_a, vec_a), (lam_b, vec_b) = determined_directions(a, b, principal)
    if directions is None:  # (3, 6): a's directions, then b's; softest of each in columns 0 and 3
        vecs, soft, first = np.concatenate((vec_a, vec_b), axis=1), (0, 3), 0
    else:  # the softest of each in columns 0 and 1 (for the defects only), then the given ones
        vecs, soft, first = np.concatenate((vec_a[:, :1], vec_b[:, :1], directions), axis=1), (0, 1), 2
    g_a, g_b = (np.ascontiguousarray(e.g[1:4, 1:4]) for e in (a, b))
    return _contrast_along(
        vecs, np.ascontiguousarray(ka), np.ascontiguousarray(kb), a.s_eff, g_a, b.s_eff, g_b,
        float(lam_a[0]), float(lam_b[0]), a_param, kv, root_a, root_b,
        rp.PASSIVITY, rp.RELATIVE_CHANGE, soft[0], soft[1], first,
    )  # fmt: skip


_NO_DIRECTIONS = np.zeros((3, 0))
"""``directions`` None, for _contrast_known (which takes an array)."""


@njit(cache=True, nogil=True)
def _repeats(lam: NDArray[np.float64], rtol: float) -> bool:
    """Whether ``_degenerate_runs`` of the ascending lam (3,) finds a run: two neighbours within
    rtol x max |lam|."""
    tol = rtol * max(abs(lam[0]), abs(lam[-1]))
    for j in range(1, lam.shape[0]):  # noqa: SIM110 (a loop numba compiles, not any() of a generator)
        if lam[j] - lam[j - 1] <= tol:
            return True
    return False


@njit(cache=True, nogil=True)
def _contrast_known(ta: NDArray[np.float64], tb: NDArray[np.float64], sa: NDArray[np.float64],
                    ga: NDArray[np.float64], sb: NDArray[np.float64], gb: NDArray[np.float64],
                    lam_a: NDArray[np.float64], vec_a: NDArray[np.float64], lam_b: NDArray[np.float64],
                    vec_b: NDArray[np.float64], directions: NDArray[np.float64], along: bool,
                    a_param: float, kv: float, root_a: float, root_b: float, passivity: float,
                    relative_change: float, rtol: float) -> tuple[bool, float]:  # fmt: skip
    """(True, ``stiffness_contrast``) from theta_I (10, 3), s_eff (3, 3), g (10, 10) of both
    sides and their principal directions, the same arithmetic as its Python path
    (``_contrast_along`` on the same columns); (False, 0) where that path has more to do: K not
    finite (inf), or a repeated eigenvalue (``determined_directions`` rotates its vectors).
    ``along``: judge along the columns of ``directions`` (else along the principal ones)."""
    for r in range(1, 4):
        for c in range(3):
            if not (math.isfinite(ta[r, c]) and math.isfinite(tb[r, c])):
                return False, 0.0
    if _repeats(lam_a, rtol) or _repeats(lam_b, rtol):
        return False, 0.0
    if along:
        vecs = np.empty((3, 2 + directions.shape[1]))
        for r in range(3):
            vecs[r, 0] = vec_a[r, 0]
            vecs[r, 1] = vec_b[r, 0]
            for j in range(directions.shape[1]):
                vecs[r, 2 + j] = directions[r, j]
        soft_b, first = 1, 2
    else:
        vecs = np.empty((3, 6))
        for r in range(3):
            for j in range(3):
                vecs[r, j] = vec_a[r, j]
                vecs[r, 3 + j] = vec_b[r, j]
        soft_b, first = 3, 0
    ka = np.ascontiguousarray(ta[1:4, :].T)
    kb = np.ascontiguousarray(tb[1:4, :].T)
    out = _contrast_along(vecs, ka, kb, sa, np.ascontiguousarray(ga[1:4, 1:4]), sb,
                          np.ascontiguousarray(gb[1:4, 1:4]), lam_a[0], lam_b[0], a_param, kv, root_a,
                          root_b, passivity, relative_change, 0, soft_b, first)  # fmt: skip
    return True, out


@njit(cache=True, nogil=True)
def _quad(v: NDArray[np.float64], m: NDArray[np.float64], j: int) -> float:
    """v[:, j]^T m v[:, j] for a (3, 3) m."""
    acc = 0.0
    for r in range(3):
        row = 0.0
        for c in range(3):
            row += m[r, c] * v[c, j]
        acc += v[r, j] * row
    return acc


_k_env_nb = njit(cache=True, nogil=True)(_k_env)
"""``_k_env`` compiled, for _contrast_along (one source, the same arithmetic)."""
_relative_nb = njit(cache=True, nogil=True)(_relative)
"""``_relative`` compiled, for _contrast_along."""


@njit(cache=True, nogil=True)
def _contrast_along(vecs: NDArray[np.float64], ka: NDArray[np.float64], kb: NDArray[np.float64],
                    sa: NDArray[np.float64], ga: NDArray[np.float64], sb: NDArray[np.float64],
                    gb: NDArray[np.float64], lam_a0: float, lam_b0: float, a_param: float, kv: float,
                    root_a: float, root_b: float, passivity: float, relative_change: float,
                    soft_a: int, soft_b: int, first: int) -> float:  # fmt: skip
    """``stiffness_contrast`` along the columns first .. of vecs (3, m); columns soft_a, soft_b
    hold each side's softest principal direction (its passivity defect). root_a, root_b:
    max(motion, 1)^(MOTION_POWER / 2) of each side."""
    m = vecs.shape[1]
    k1 = np.empty(m)
    k2 = np.empty(m)
    b1 = np.empty(m)
    b2 = np.empty(m)
    for j in range(m):
        k1[j] = _quad(vecs, ka, j)
        k2[j] = _quad(vecs, kb, j)
        b1[j] = math.sqrt(max(0.0, a_param * _quad(vecs, sa, j) * _quad(vecs, ga, j)))
        b2[j] = math.sqrt(max(0.0, a_param * _quad(vecs, sb, j) * _quad(vecs, gb, j)))
    defect_a = max(0.0, -lam_a0 - b1[soft_a])
    defect_b = max(0.0, -lam_b0 - b2[soft_b])
    return sides_contrast(k1, b1, k2, b2, first, root_a, root_b, passivity * defect_a, passivity * defect_b,
                          kv, relative_change)  # fmt: skip


@njit(cache=True, nogil=True)
def sides_contrast(k1: NDArray[np.float64], b1: NDArray[np.float64], k2: NDArray[np.float64],
                   b2: NDArray[np.float64], first: int, root_a: float, root_b: float, floor_a: float,
                   floor_b: float, kv: float, relative_change: float) -> float:  # fmt: skip
    """The contrast of two sides' stiffnesses k1, k2 (m,) with bands b1, b2 (m,) along directions
    first .. m-1: the largest over them of min(significance, env change / RELATIVE_CHANGE), the
    significance |k1 - k2| / (se1 + se2) with se = max(band / root, floor) (floor: PASSIVITY x the
    side's passivity defect), shared by stiffness_contrast and sliding.normal_contrast."""
    out = 0.0
    for j in range(first, k1.shape[0]):
        se1 = max(b1[j] / root_a, floor_a)
        se2 = max(b2[j] / root_b, floor_b)
        significance = abs(k1[j] - k2[j]) / max(se1 + se2, 1e-300)
        # a value within its band of Kv is rigid; within its band of 0, free
        e1 = _k_env_nb(k1[j] + b1[j] if k1[j] >= kv - b1[j] else k1[j], kv)
        e2 = _k_env_nb(k2[j] + b2[j] if k2[j] >= kv - b2[j] else k2[j], kv)
        change = _relative_nb(e1, e2) / relative_change
        out = max(out, change if change < significance else significance)
    return out


@njit(cache=True, nogil=True)
def slip_kept(vecs: NDArray[np.float64], ka: NDArray[np.float64], kb: NDArray[np.float64],
              sa: NDArray[np.float64], ga: NDArray[np.float64], sb: NDArray[np.float64],
              gb: NDArray[np.float64], lam_a2: float, lam_b2: float, va2: NDArray[np.float64],
              vb2: NDArray[np.float64], a_param: float, kv: float,
              limit: float) -> tuple[bool, NDArray[np.bool_]]:  # fmt: skip
    """refine.slip_directions' tests, compiled: (whether both sides touch something, i.e. each
    side's largest principal stiffness lam_2 lies beyond its band along its eigenvector v_2;
    (m,) whether each column v of vecs (3, m) is kept: not k >= Kv - band with band <= limit on
    the stiffer side, k = v^T K v, band = sqrt(A (v^T S v)(v^T G_KK v))). ka, kb: each side's
    K (3, 3), sa, ga, sb, gb: its S and G_KK. The quadratic forms sum in _quad's order, not
    numpy's v @ M @ v (the last bits may differ): they decide which columns are kept, and the
    columns themselves are returned unchanged."""
    m = vecs.shape[1]
    one = np.zeros((3, 1))
    for j in range(3):
        one[j, 0] = va2[j]
    if not lam_a2 > math.sqrt(max(0.0, a_param * _quad(one, sa, 0) * _quad(one, ga, 0))):
        return False, np.zeros(m, dtype=np.bool_)
    for j in range(3):
        one[j, 0] = vb2[j]
    if not lam_b2 > math.sqrt(max(0.0, a_param * _quad(one, sb, 0) * _quad(one, gb, 0))):
        return False, np.zeros(m, dtype=np.bool_)
    keep = np.ones(m, dtype=np.bool_)
    for j in range(m):
        k1 = _quad(vecs, ka, j)
        k2 = _quad(vecs, kb, j)
        b1 = math.sqrt(max(0.0, a_param * _quad(vecs, sa, j) * _quad(vecs, ga, j)))
        b2 = math.sqrt(max(0.0, a_param * _quad(vecs, sb, j) * _quad(vecs, gb, j)))
        # np.argmax((k1, k2)): the first NaN, else the larger, the first of equal ones
        second = not math.isnan(k1) and (math.isnan(k2) or k2 > k1)
        k, band = (k2, b2) if second else (k1, b1)
        if k >= kv - band and band <= limit:
            keep[j] = False
    return True, keep


def boundary_contrast(
    a: BatchEstimate,
    b: BatchEstimate,
    a_param: float,
    kv: float,
    motion: tuple[float, float],
    x: NDArray[np.float64],
    scale_N: float,
    rp: RefineParams = _DEFAULT,
    principal: tuple[Principal, Principal] | None = None,
    directions: NDArray[np.float64] | None = None,
) -> float:
    """> 1: a and b are different constraints. The larger of ``stiffness_contrast`` (motion:
    each side's forgetting distance, in half-lives) and the force jump at the boundary state
    x (10,) (``boundary_state``) over FORCE_JUMP x the log's force scale [N]."""
    out = stiffness_contrast(a, b, a_param, kv, *motion, rp=rp, principal=principal, directions=directions)
    if scale_N > 0 and rp.FORCE_JUMP > 0:
        out = max(out, force_jump(a, b, x) / (rp.FORCE_JUMP * scale_N))
    return out


def boundary_state(p_m: NDArray[np.float64], period_s: float, k: int) -> NDArray[np.float64]:
    """x (10,) = [1, p, v, a] at sample k (k >= 2) from the virtual positions p_m (N, 3) [m],
    as the regressors see it (eq. (8)-(13)): Theta_I^T x is a model's force there [N]."""
    assert 2 <= k < p_m.shape[0], "a boundary state needs samples k - 2 .. k"
    return _boundary_state(p_m, float(period_s), int(k))


@njit(cache=True, nogil=True)
def _boundary_state(p_m: NDArray[np.float64], t: float, k: int) -> NDArray[np.float64]:
    """``boundary_state``, compiled (the same operations on each float, in the same order)."""
    out = np.empty(10)
    out[0] = 1.0
    for i in range(3):
        q0, q1, q2 = p_m[k, i], p_m[k - 1, i], p_m[k - 2, i]
        out[1 + i] = 0.25 * (q0 + q2) + 0.5 * q1  # p, eq. (8)
        out[4 + i] = (q0 - q2) / (2.0 * t)  # v
        out[7 + i] = (q0 - 2.0 * q1 + q2) / t**2  # a
    return out


def force_jump(a: BatchEstimate, b: BatchEstimate, x: NDArray[np.float64]) -> float:
    """|Theta_a^T x - Theta_b^T x|: how much two models disagree about the force in state x [N]."""
    return _force_jump(x, a.theta_I, b.theta_I)


@njit(cache=True, nogil=True)
def _force_jump(x: NDArray[np.float64], ta: NDArray[np.float64], tb: NDArray[np.float64]) -> float:
    """|ta^T x - tb^T x| for x (10,), ta, tb (10, 3), compiled."""
    acc = 0.0
    for c in range(3):
        fa = 0.0
        fb = 0.0
        for r in range(x.shape[0]):
            fa += x[r] * ta[r, c]
            fb += x[r] * tb[r, c]
        acc += (fa - fb) ** 2
    return math.sqrt(acc)


def force_scale(f_N: NDArray[np.float64], percentile: float = _DEFAULT.FORCE_SCALE_PERCENTILE) -> float:
    """The log's force scale: the ``percentile`` of |f - median f| over (N, 3) forces [N]
    (at most 10^6 samples of it, evenly spaced)."""
    step = max(1, f_N.shape[0] // 1_000_000)
    f = f_N[::step]
    dev = deviation_norms(f, median_columns(f))  # norm(f - median(f, axis=0), axis=1), bit for bit
    return percentile_in_place(dev, percentile) if dev.size else 0.0  # np.percentile(dev, percentile)
