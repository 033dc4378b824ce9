"""Offline refinement of the paper's on-line segmentation, with all the data of each segment.

The on-line test (eq. (29)-(33)) decides at each instant from the past only. A recorded log
offers more, so the final segments are built in three steps, each linear in the log's length:

1. **Candidates**: the on-line change instants kappa(k_c), and, with a looser threshold, every
   instant where e > ``LOOSE_E`` held throughout one U-window (the on-line rule at a lower
   threshold, read off the same e series: ``loose_candidates``).
2. **Placement**: each boundary moves to where one model on its left and one on its right fit
   best, anywhere between its neighbours: the minimum over b of the Gaussian log-likelihood
   cost n_L log det(S_L + S0^2 I) + n_R log det(S_R + S0^2 I) (``factor.placement_costs``, one
   forward and one backward sweep of Givens updates of the segments' square-root factors).
3. **Merging**: neighbours that are the same constraint are merged, weakest first, until every
   boundary left separates two different ones. A merge needs evidence that the two sides are
   one constraint, not the absence of evidence that they differ; a boundary stays when any of
   these holds:

   a. the contrast (``boundary_contrast`` > ``MERGE_FACTOR``, segment/contrast.py, below);
   b. the stiffness likelihood ratio (segment/evidence.py: K shared against K free on each
      side, c, B, M free, 9 degrees of freedom, scaled to the effective rows) exceeds its
      chi2(9) quantile at ``LR_ALPHA`` AND the environment's stiffness along the direction
      that changed most differs by more than ``RELATIVE_CHANGE``;
   c. the boundary is one the on-line test found and the merged fit or either side is not
      determined (``evidence.determined``: a band above DETERMINED x Kv along the direction
      that changed, or along a principal direction of the merged fit): what the data cannot
      tell is no reason to drop it.

   The contrast: along some principal direction, the stiffness differs by more than
   its uncertainty (which grows with the fit's distance from a passive environment) AND the
   environment's own stiffness (the virtual effector removed) changes by more than
   ``RELATIVE_CHANGE``; or the two models disagree about the force at the boundary by more
   than ``FORCE_JUMP`` of the log's force scale. A change of the offset c alone (friction
   changing sign with the stroke, a preload), of B or of M does not keep a boundary. Then the
   boundaries left are placed once more, and merged and placed again (``ROUNDS``); after a
   merge each side's model is fitted only up to the nearest boundary of before it lying beyond
   PLACE_WINDOW_U (``FENCED_PLACEMENT``, ``fit_edges``: a merge judges two stretches one
   constraint, not one linear model).
4. **Stick and slip** (``STICK_MERGE``): last, the boundaries are judged once more without the
   directions along which the stiffer side is rigid and determined (``slip_directions``: the
   tip sticking holds it there as a rigid constraint would), the contact normals always kept,
   and merged where nothing is left to keep them.

Two physical variants are parameters, off by default (docs/segmentation.md has their scores):
``CONTRAST_ALONG_NORMALS`` judges the stiffness contrast along the two sides' contact normals
only (friction acts in the tangent plane), and ``CONTINUOUS_PLACEMENT`` places a boundary where
two models that predict the same force there fit best (segment/placement.py).

What is computed about a sample range (its factor, batch estimate and principal directions) and
the judgement across a boundary between two such ranges are kept across merge rounds
(``RangeMemo``, which segment_log keeps for merge_within too): the same numbers as computing
them again, once.

No penalty is left to the user: the thresholds are the on-line method's (A, U, Kv) and the
refinement's constants, ``params.RefineParams`` (``--param refinement.NAME=VALUE``), chosen on
simulator A's tuning split (bench/bench_segmentation.py, docs/segmentation.md). Their history:
PLACE_WINDOW_U = 2, FINAL_WINDOW_U = 1 (a final window of 1.5 or 2 U lost mousepad-sponge
changes); ROUNDS = 2 (1 round 0.979 / 0.962, 2 rounds 0.990 / 0.962 on the small suite);
SECOND_MINIMUM = 0.5: a second local minimum of a placement cost within this fraction of the
cost's range (median minus minimum) of the best one becomes a candidate too (two changes close
together, a contact let go and then the tip sticking, leave two dips).
"""

from __future__ import annotations

import dataclasses
import itertools
import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

from impercept.estimate.kernel import MIN_MOVING
from impercept.estimate.result import EstimationResult
from impercept.params import RefineParams
from impercept.segment.batch import BatchEstimate, batch_estimate
from impercept.segment.contrast import (
    Principal,
    boundary_contrast,
    boundary_state,
    determined_directions,
    force_scale,
    principal_of,
    relative_env_change,
    slip_kept,
)
from impercept.segment.directions import contact_normal
from impercept.segment.evidence import (
    changed_direction,
    determined,
    lr_statistic,
    lr_threshold,
    place_threshold,
    residual_tau,
    stiffness_lr,
)
from impercept.segment.factor import RowBlocks, merge
from impercept.segment.loose import loose_starts
from impercept.segment.medians import median
from impercept.segment.placement import continuous_costs
from impercept.segment.sliding import normals_determined, sliding_evidence, sliding_normals

__all__ = [
    "RangeMemo",
    "Refinement",
    "contact_frame",
    "loose_candidates",
    "merge_within",
    "refine_boundaries",
    "slip_directions",
]

LR_FLOOR_N = 1e-6
"""The stiffness likelihood ratio's residual floor [N] when it is scaled by the residuals'
correlation time: numerical only (S0 shrinks the ratio by the floor's share of the residual;
LR_ROWS_PER_U = 60 was calibrated with S0 = 0.1 N in the ratio, as the placement cost has it)."""


@dataclasses.dataclass(frozen=True)
class Refinement:
    """Final boundaries (sample index of each segment's first sample after the first) and why."""

    boundaries: NDArray[np.int64]
    """(B,) sorted; segment i spans boundaries[i-1] .. boundaries[i] (the first from 0)."""
    candidates: NDArray[np.int64]
    """(C,) every candidate considered, on-line and loose."""
    contrast: NDArray[np.float64]
    """(B,) ``contrast.boundary_contrast`` between the neighbours of each final boundary (> 1:
    different constraints)."""
    lr: NDArray[np.float64]
    """(B,) the stiffness likelihood-ratio statistic across each final boundary (evidence.py;
    compare with ``lr_threshold``)."""
    reason: tuple[str, ...]
    """(B,) why each final boundary stays: "contrast", "stiffness-lr", "undetermined" (an on-line
    boundary the data cannot judge), or "last-round" (left weak after the last round)."""
    t_detected_s: NDArray[np.float64]
    """(B,) when the on-line test detected the change each boundary stands for; NaN where the
    boundary comes from a loose candidate the on-line test never confirmed."""


def loose_candidates(result: EstimationResult, threshold: float) -> NDArray[np.int64]:
    """kappa(k) at the first k of every stretch where e > threshold held over kappa(k)+1 .. k.

    With threshold 1 and no reset this is the paper's detection rule; e is the series of the
    on-line run, so after a missed change it compares with an estimate that still remembers
    the old constraint, which is what a looser test wants to catch.
    """
    return loose_starts(result.e, result.kappa, threshold)  # one compiled pass (segment/loose.py)


class _Piece:
    """One segment's factor (13, 13) and row count, and its batch estimate and principal
    directions once asked for (each computed once)."""

    __slots__ = ("_est", "_known", "_normal", "_principal", "n", "u")

    def __init__(self, u: NDArray[np.float64], n: int) -> None:
        self.u, self.n = u, n
        self._est: BatchEstimate | None = None
        self._known = False
        self._principal: Principal | None = None
        self._normal: NDArray[np.float64] | None = None

    def normal(self) -> NDArray[np.float64]:
        """(3,): the unit direction of the mean force (``_Segments.normals``; computed once)."""
        if self._normal is None:
            u = self.u
            mean = u[0, 10:13] / u[0, 0] if u[0, 0] != 0 else np.zeros(3)
            norm = float(np.linalg.norm(mean))
            self._normal = mean / norm if norm > 0 else np.array((0.0, 0.0, 1.0))
        return self._normal

    def estimate(self, res: EstimationResult) -> BatchEstimate | None:
        if not self._known:
            prm = res.params
            self._est = batch_estimate(
                self.u, self.n, period_s=res.period_s, p0_m=res.p_r_m[0], a_param=prm.A, s0_N=prm.S0
            )
            self._known = True
        return self._est

    def principal(self, res: EstimationResult) -> Principal:
        if self._principal is None:
            est = self.estimate(res)
            assert est is not None
            self._principal = principal_of(est)
        return self._principal


class RangeMemo:
    """What the refinement has computed about one estimated log's sample ranges, kept across
    merge rounds (and for merge_within): the piece of each range k0 .. k1-1 built from the log's
    RowBlocks (the same numbers as building it again), the judgement across a boundary between
    two such pieces (all of it but whether the boundary stands for an on-line detection, which
    depends on every boundary; by whether the contrast is along the contact frame), and the
    log's force scale and residual correlation time (functions of the log alone)."""

    def __init__(self, result: EstimationResult, blocks: RowBlocks) -> None:
        self.result, self.blocks = result, blocks
        self.pieces: dict[tuple[int, int], _Piece] = {}
        self.judged: dict[tuple[int, int, int, int], tuple[float, float, str]] = {}
        self.determined: dict[tuple[int, int, int], bool] = {}
        prm = result.params
        rp = prm.refinement
        self.scale_N = force_scale(result.f_N, rp.FORCE_SCALE_PERCENTILE)
        self._cu0: NDArray[np.float64] | None = None
        self.tau: float | None = None
        """The residuals' correlation time, from the on-line segmentation's own fits (evidence.py)."""
        if rp.LR_ROWS_PER_U == 0:
            online = result.detections.kappa.astype(np.int64)
            cu = np.cumsum(result.du)
            self.tau = residual_tau(
                result, blocks, _thin(online, cu, rp.MIN_SEGMENT_U * prm.U, result.n_samples)
            )

    @staticmethod
    def of(result: EstimationResult, blocks: RowBlocks, memo: RangeMemo | None) -> RangeMemo:
        """``memo`` (which must be this result's and blocks'), or a new one."""
        if memo is None:
            return RangeMemo(result, blocks)
        assert memo.result is result and memo.blocks is blocks, "a RangeMemo serves its own log"
        return memo

    @property
    def cu0(self) -> NDArray[np.float64]:
        """(N + 1,): cu0[k] = du[0] + ... + du[k-1], the log's forgetting distance (made once)."""
        if self._cu0 is None:
            du = self.result.du
            self._cu0 = np.empty(du.shape[0] + 1)
            self._cu0[0] = 0.0
            np.cumsum(du, out=self._cu0[1:])  # = np.concatenate(([0.0], np.cumsum(du)))
            self._cu0.flags.writeable = False  # shared by the refinement and merge_within
        return self._cu0

    def piece(self, k0: int, k1: int) -> _Piece:
        got = self.pieces.get((k0, k1))
        if got is None:
            got = self.pieces[(k0, k1)] = _Piece(*self.blocks.factor(k0, k1))
        return got

    def factor(self, k0: int, k1: int) -> tuple[NDArray[np.float64], int]:
        p = self.piece(k0, k1)
        return p.u, p.n


class _Segments:
    """Factors of the current segments, kept as boundaries move and merge."""

    def __init__(
        self,
        result: EstimationResult,
        memo: RangeMemo,
        bounds: list[int],
        cu0: NDArray[np.float64],
        scale_N: float,
        tau: float | None = None,
    ) -> None:
        self.tau = tau
        self.rp: RefineParams = result.params.refinement
        self.lr_thr = lr_threshold(self.rp)
        self.online_cu = cu0[1:][result.detections.kappa.astype(np.int64)]
        self.res = result
        self.scale_N = scale_N
        self.p0 = result.p_r_m[0]
        self.bounds = bounds
        self.memo = memo
        edges = [0, *bounds, result.n_samples]
        self.cu0 = cu0  # (N + 1,): cu0[k] = du[0] + ... + du[k-1]
        self.motion = [float(cu0[b] - cu0[a]) for a, b in itertools.pairwise(edges)]
        self.pieces = [memo.piece(a, b) for a, b in itertools.pairwise(edges)]
        self.ranged = [True] * len(self.pieces)
        """Whether each piece is the memo's for its range (False: built by a merge)."""
        self._distances: list[tuple[float, float, str] | None] = [None] * len(bounds)
        self._at: NDArray[np.float64] | None = None
        self.guard = False
        """Whether on-line boundaries the data cannot judge are kept (from the second round)."""
        self.along_frame = False
        """Whether the contrast is judged along the contact frame (``contact_frame``) instead."""
        self.stick = False
        """Whether the contrast leaves out the directions the tip sticks along (``slip_directions``)."""
        self.slide = False
        """Whether a boundary inside one sliding contact is judged along its normals alone
        (segment/sliding.py; merge_within with SLIDE_MERGE)."""

    def set_guard(self, on: bool) -> None:
        if on != self.guard:
            self.guard = on
            self._distances = [None] * len(self.bounds)

    def estimate(self, i: int) -> BatchEstimate | None:
        return self.pieces[i].estimate(self.res)

    def principal(self, i: int) -> Principal:
        """``contrast.principal_of`` segment i's estimate (computed once per estimate)."""
        return self.pieces[i].principal(self.res)

    def merged(self, i: int) -> BatchEstimate | None:
        """The batch estimate of segments i and i+1 together."""
        p1, p2 = self.pieces[i], self.pieces[i + 1]
        prm = self.res.params
        u, n = merge(p1.u, p2.u), p1.n + p2.n
        return batch_estimate(u, n, period_s=self.res.period_s, p0_m=self.p0, a_param=prm.A, s0_N=prm.S0)

    def lr(self, i: int) -> float:
        """The stiffness likelihood-ratio statistic across boundary i (evidence.py)."""
        p1, p2 = self.pieces[i], self.pieces[i + 1]
        prm = self.res.params
        floor = LR_FLOOR_N if self.tau is not None else prm.S0  # as each scaling was calibrated
        motion = self.motion[i] + self.motion[i + 1]
        lr = stiffness_lr(p1.u, p1.n, p2.u, p2.n, floor)
        return lr_statistic(lr, p1.n + p2.n, motion, self.rp, self.tau)

    def _online(self, i: int) -> bool:
        """Whether boundary i stands for an on-line detection: it is the boundary nearest to
        some detection's change instant, within one U-window of forgetting distance (each
        detection stands behind one boundary only)."""
        if self.online_cu.size == 0 or not self.bounds:
            return False
        if self._at is None:  # every boundary's forgetting distance, until the boundaries change
            self._at = self.cu0[np.asarray(self.bounds, dtype=np.int64) + 1]
        here = float(self.cu0[self.bounds[i] + 1])
        return _nearest_online(self.online_cu, here, self.res.params.U, self._at)

    def normals(self, i: int) -> NDArray[np.float64]:
        """(3, 2): the contact normals of segments i and i+1, each the unit direction of its mean
        force. From the factor: (U^T U)[0, 10:13] = sum phi and U's first column is U[0, 0]
        alone, so mean phi = U[0, 10:13] / U[0, 0] (phi = 4 f on average; the direction is f's)."""
        out = np.empty((3, 2))
        out[:, 0], out[:, 1] = self.pieces[i].normal(), self.pieces[i + 1].normal()  # (_Piece.normal)
        return out

    def frame_normals(self, i: int) -> NDArray[np.float64]:
        """(3, 2): the normals of the contact frame across boundary i (merge_within's
        ``along_frame``): each side's left eigenvector of K with the largest eigenvalue within
        MAX_FRICTION_ANGLE_DEG of its mean force (directions.contact_normal, ``stiffest``), its
        mean force's direction (``normals``) where there is none. Along the mean force, which
        friction and the force sensor's offset tilt off the normal, v^T K v takes the coupling
        friction makes between the push and the stroke's tangent (K_tn), which differs from one
        stretch of a stroke to the next; the left eigenvector does not (n^T K = k_n n^T whatever
        friction does)."""
        out = self.normals(i)
        for j in range(2):
            est = self.estimate(i + j)
            n = None if est is None else contact_normal(est.theta_I, out[:, j], stiffest=True)
            if n is not None:
                out[:, j] = n
        return out

    def _key(self, i: int) -> tuple[int, int, int] | None:
        """(left edge, boundary, right edge) of boundary i when both its pieces are the memo's."""
        if not (self.ranged[i] and self.ranged[i + 1]):
            return None
        left = self.bounds[i - 1] if i > 0 else 0
        right = self.bounds[i + 1] if i + 1 < len(self.bounds) else self.res.n_samples
        return left, self.bounds[i], right

    def _evidence(self, i: int) -> tuple[float, float, str]:
        """(contrast, LR statistic, "contrast" / "stiffness-lr" / "") across boundary i: the
        part of ``judge`` that depends on its two sides only."""
        key = self._key(i)
        judged_key = None if key is None else (*key, int(self.along_frame) + 2 * int(self.stick))
        if judged_key is not None and judged_key in self.memo.judged:
            return self.memo.judged[judged_key]
        a, b = self.estimate(i), self.estimate(i + 1)
        prm, rp = self.res.params, self.rp
        if a is None or b is None:
            out = (0.0, 0.0, "")
        else:
            x = boundary_state(self.res.p_m, self.res.period_s, self.bounds[i])
            motion = (self.motion[i], self.motion[i + 1])
            normals = self.normals(i) if rp.CONTRAST_ALONG_NORMALS > 0 else None
            if self.along_frame:
                normals = contact_frame(self.frame_normals(i))
            elif self.stick:
                pa, pb = determined_directions(a, b, (self.principal(i), self.principal(i + 1)))
                vecs = np.concatenate((pa[1], pb[1]), axis=1)
                normals = slip_directions(self.normals(i), vecs, a, b, prm.A, prm.Kv, rp.DETERMINED * prm.Kv,
                                          (self.principal(i), self.principal(i + 1)))
            principal = (self.principal(i), self.principal(i + 1))
            contrast = boundary_contrast(a, b, prm.A, prm.Kv, motion, x, self.scale_N, rp, principal, normals)
            lr = self.lr(i) if math.isfinite(self.lr_thr) else math.nan  # off: reported at the end
            why = ""
            if contrast > rp.MERGE_FACTOR:
                why = "contrast"
            elif lr > self.lr_thr and relative_env_change(a, b, changed_direction(a, b), prm.Kv) > (
                rp.RELATIVE_CHANGE
            ):
                why = "stiffness-lr"
            out = (contrast, lr, why)
        if judged_key is not None:
            self.memo.judged[judged_key] = out
        return out

    def _determined(self, i: int) -> bool:
        """``evidence.determined`` across boundary i (the merged fit and both sides)."""
        key = self._key(i)
        if key is not None and key in self.memo.determined:
            return self.memo.determined[key]
        prm = self.res.params
        out = determined(self.merged(i), (self.estimate(i), self.estimate(i + 1)), prm.A, prm.Kv, self.rp)
        if key is not None:
            self.memo.determined[key] = out
        return out

    def judge(self, i: int) -> tuple[float, float, str]:
        """(contrast, LR statistic, why boundary i stays, or "" if its sides may merge)."""
        cached = self._distances[i]
        if cached is not None:
            return cached
        slid = self._sliding(i) if self.slide else None
        if slid is not None:
            self._distances[i] = slid
            return slid
        online = self.guard and self._online(i)
        contrast, lr, why = self._evidence(i)
        if self.estimate(i) is None or self.estimate(i + 1) is None:
            # one side cannot be estimated: nothing tells them apart, and nothing says they agree
            out = (0.0, 0.0, "undetermined" if online else "")
        else:
            if not why and online and not self._determined(i):
                why = "undetermined"
            out = (contrast, lr, why)
        self._distances[i] = out
        return out

    def _sliding(self, i: int) -> tuple[float, float, str] | None:
        """``judge`` across boundary i inside one sliding contact (segment/sliding.py): None
        unless one Coulomb law fitted over both sides explains the tangential force on each
        (``sliding.sliding_normals``); then the contrast and force jump along the contact normals
        with friction taken out, and an on-line boundary kept where a fit is not determined along
        them."""
        a, b = self.estimate(i), self.estimate(i + 1)
        if a is None or b is None:
            return None
        res, rp, prm = self.res, self.rp, self.res.params
        seen = self.normals(i)  # the mean forces' directions, friction in them
        mean = seen[:, 0] + seen[:, 1]
        norm = float(np.linalg.norm(mean))
        if not norm > 0:
            return None
        left, right = self._range(i)
        k = self.bounds[i]
        normals = sliding_normals(res.p_r_m, res.f_N, res.period_s, left, k, right, mean / norm, rp)
        if normals is None:
            return None
        x = boundary_state(res.p_m, res.period_s, k)
        motion = (self.motion[i], self.motion[i + 1])
        contrast, why = sliding_evidence((a, b), normals, x, motion, self.scale_N, prm.A, prm.Kv, rp)
        online = self.guard and self._online(i)
        if not why and online and not normals_determined((a, b), normals, prm.A, prm.Kv, rp):
            why = "undetermined"
        return contrast, math.nan, why

    def _range(self, i: int) -> tuple[int, int]:
        """(first sample of segment i, end of segment i+1): the two sides of boundary i."""
        left = self.bounds[i - 1] if i > 0 else 0
        right = self.bounds[i + 1] if i + 1 < len(self.bounds) else self.res.n_samples
        return left, right

    def distance(self, i: int) -> float:
        """``boundary_contrast`` across boundary i (between segments i and i+1)."""
        return self.judge(i)[0]

    def move(self, i: int, b: int) -> None:
        """Move boundary i to sample b (between its neighbours)."""
        left = self.bounds[i - 1] if i > 0 else 0
        right = self.bounds[i + 1] if i + 1 < len(self.bounds) else self.res.n_samples
        self.bounds[i] = b
        self._at = None
        for j, (k0, k1) in ((i, (left, b)), (i + 1, (b, right))):
            self.pieces[j] = self.memo.piece(k0, k1)
            self.ranged[j] = True
            self.motion[j] = float(self.cu0[k1] - self.cu0[k0])
        for j in (i - 1, i, i + 1):
            if 0 <= j < len(self._distances):
                self._distances[j] = None

    def remove(self, i: int) -> None:
        """Merge segments i and i+1 (drop boundary i)."""
        p1, p2 = self.pieces[i], self.pieces[i + 1]
        self.pieces[i : i + 2] = [_Piece(merge(p1.u, p2.u), p1.n + p2.n)]
        self.ranged[i : i + 2] = [False]
        self.motion[i : i + 2] = [self.motion[i] + self.motion[i + 1]]
        del self.bounds[i]
        self._at = None
        del self._distances[i]
        for j in (i - 1, i):  # the boundaries on either side of the merged segment
            if 0 <= j < len(self._distances):
                self._distances[j] = None


@njit(cache=True, nogil=True)
def _nearest_online(online_cu: NDArray[np.float64], here: float, u: float, at: NDArray[np.float64]) -> bool:
    """``_Segments._online`` compiled: whether the detection nearest ``here`` (online_cu: each
    detection's change instant, np.argmin's first of the nearest) is within u of it and no
    boundary (``at``: every boundary's) is nearer to that detection (|at - c| >= the gap)."""
    j = 0
    best = abs(online_cu[0] - here)
    for m in range(1, online_cu.shape[0]):
        g = abs(online_cu[m] - here)
        if g < best or (math.isnan(g) and not math.isnan(best)):
            j, best = m, g
    if best > u:
        return False
    c = online_cu[j]
    for m in range(at.shape[0]):  # noqa: SIM110 (a loop numba compiles)
        if not abs(at[m] - c) >= best:
            return False
    return True


def _place(
    result: EstimationResult,
    blocks: RangeMemo,
    bounds: list[int],
    cu: NDArray[np.float64],
    extra: list[int] | None = None,
    window_u: float = 0.0,
    which: set[int] | None = None,
    tau: float | None = None,
    fences: NDArray[np.int64] | None = None,
) -> list[int]:
    """Move each boundary (each of ``which`` if given) to the best two-model split near it,
    between its neighbours (one pass, in order); with ``fences`` (the boundaries before a merge,
    sorted) each side's model is fitted only up to the nearest fence beyond PLACE_WINDOW_U of
    the boundary (``fit_edges``)."""
    prm = result.params
    n = result.n_samples
    p0 = result.p_r_m[0]
    out = list(bounds)
    rp = prm.refinement
    reach = (window_u or rp.PLACE_WINDOW_U) * prm.U
    for i in range(len(out)) if which is None else sorted(which):
        left_edge = out[i - 1] if i > 0 else 0
        right_edge = out[i + 1] if i + 1 < len(out) else n
        b = out[i]
        lo = max(left_edge + 2 * MIN_MOVING + 2, int(np.searchsorted(cu, cu[b] - reach)))
        hi = min(right_edge - 2 * MIN_MOVING, int(np.searchsorted(cu, cu[b] + reach)))
        if hi <= lo:
            continue
        if fences is not None:
            left_edge, right_edge = fit_edges(cu, fences, left_edge, b, right_edge, rp.PLACE_WINDOW_U * prm.U)
        if rp.CONTINUOUS_PLACEMENT > 0:
            ul, nl = blocks.factor(left_edge, lo)
            ur, nr = blocks.factor(hi, right_edge)
            cost = continuous_costs(ul, nl, ur, nr, result.p_m, result.f_N, result.du, p0, lo, hi, prm.S0**2)
        else:  # factor.placement_costs of the two sides' factors, in two threads where threads=2
            cost, nl, nr = blocks.blocks.placement(left_edge, lo, hi, right_edge, prm.S0**2)
        if np.all(np.isfinite(cost)):
            best = int(np.argmin(cost))
            if rp.PLACE_ALPHA > 0 and lo <= b <= hi:
                # move only where the data say the new place is better: the cost is -2 log L, so
                # its drop is a likelihood ratio; scaled to the effective rows, against chi2(1)
                rows = nl + nr + (hi - lo)
                motion = float(cu[right_edge - 1] - cu[left_edge])
                gain = lr_statistic(float(cost[b - lo] - cost[best]), rows, motion, rp, tau)
                if not gain > place_threshold(rp):
                    best = b - lo
            out[i] = lo + best
            if extra is not None and rp.SECOND_MINIMUM > 0:
                extra.extend(lo + j for j in _second_minima(cost, best, 2 * MIN_MOVING, rp.SECOND_MINIMUM))
    return out


def fit_edges(
    cu: NDArray[np.float64], fences: NDArray[np.int64], left_edge: int, b: int, right_edge: int, reach: float
) -> tuple[int, int]:
    """The rows each side's model of the placement of boundary b is fitted to: from the nearest
    fence more than ``reach`` of forgetting distance before b (not before the left neighbour
    ``left_edge``), and up to the nearest fence more than ``reach`` after b (not after
    ``right_edge``). A merge judges two stretches one constraint by their stiffness contrast, not
    one linear model: within one contact a tip sticks and slides, a hysteretic sponge pushes and
    releases. A boundary is placed by the models of the rows next to it, so each side's model
    ends where the refinement last saw another change (the fences: the boundaries before the
    merge); one within a candidate's placement reach (PLACE_WINDOW_U) of b may have stood for
    b's own change, so it is no fence."""
    at = cu[np.minimum(fences, cu.shape[0] - 1)]
    before = fences[at < cu[b] - reach]
    after = fences[at > cu[b] + reach]
    left = max(left_edge, int(before.max())) if before.size else left_edge
    right = min(right_edge, int(after.min())) if after.size else right_edge
    return left, right


def _next_to_removed(before: list[int], after: list[int]) -> set[int]:
    """Indices into ``after`` of the boundaries next to one that ``before`` had and it lost."""
    removed = np.setdiff1d(np.asarray(before, np.int64), np.asarray(after, np.int64))
    at = np.searchsorted(np.asarray(after, np.int64), removed)
    return {int(j) for j in np.concatenate((at - 1, at)) if 0 <= j < len(after)}


def _second_minima(cost: NDArray[np.float64], best: int, half_width: int, fraction: float) -> list[int]:
    """Local minima (over +-half_width) other than ``best`` within ``fraction`` of the range."""
    depth = median(cost) - float(cost[best])
    if not depth > 0:
        return []
    near = np.flatnonzero(cost <= cost[best] + fraction * depth)
    near = near[np.abs(near - best) > half_width]
    if near.size == 0:
        return []
    # a point is a local minimum if it equals the minimum over +-half_width around it
    window_min = _running_min(cost, half_width)
    out: list[int] = near[cost[near] == window_min[near]].tolist()
    return out


def _running_min(x: NDArray[np.float64], half_width: int) -> NDArray[np.float64]:
    """min(x[j - half_width .. j + half_width]) for each j (the ends padded with inf), in O(len(x)):
    the window of width w = 2 half_width + 1 starting at i is min(suffix-min of i's block of w,
    prefix-min of i + w - 1's block) (van Herk / Gil-Werman; min is exact, so equal to a scan)."""
    w = 2 * half_width + 1
    m = x.shape[0]
    blocks = -(-(m + 2 * half_width) // w)
    padded = np.full(blocks * w, np.inf)
    padded[half_width : half_width + m] = x
    grid = padded.reshape(blocks, w)
    prefix = np.minimum.accumulate(grid, axis=1).ravel()
    suffix = np.minimum.accumulate(grid[:, ::-1], axis=1)[:, ::-1].ravel()
    out: NDArray[np.float64] = np.minimum(suffix[:m], prefix[w - 1 : w - 1 + m])
    return out


def _thin(bounds: NDArray[np.int64], cu: NDArray[np.float64], min_u: float, n: int) -> list[int]:
    """Drop boundaries closer than min_u of forgetting distance (or MIN_MOVING samples) to the
    previous kept one or to the log's ends."""
    kept: list[int] = []
    prev = 0
    for b in np.sort(bounds).tolist():
        if b - prev < 2 * MIN_MOVING or cu[b] - cu[prev] < min_u or b > n - 2 * MIN_MOVING:
            continue
        kept.append(int(b))
        prev = int(b)
    return kept


def _merge_weak(segs: _Segments, only: frozenset[int] | None = None) -> None:
    """Merge across boundaries with no reason to stay (``_Segments.judge``), weakest contrast
    first, until none is left; where ``only`` (sample indices) is given, across those alone."""
    while segs.bounds:
        order = _weak_in_order(segs, only)
        if not order:
            return
        # merge the local minima among the weak ones, from the weakest, one per neighbourhood
        taken = np.zeros(len(segs.bounds), dtype=bool)
        remove = []
        for i in order:
            if taken[max(i - 1, 0) : i + 2].any():
                continue
            taken[i] = True
            remove.append(i)
        for i in sorted(remove, reverse=True):
            segs.remove(i)


def _weak_in_order(segs: _Segments, only: frozenset[int] | None) -> list[int]:
    """Indices of the boundaries with no reason to stay (of those in ``only`` where given), in
    the order np.argsort of every boundary's contrast puts them. Where ``only`` is given and no
    two of the weak ones tie, their own order by contrast is that order and the boundaries
    outside ``only`` are not judged; with a tie argsort's order may depend on the others'
    contrasts, so every boundary is judged."""
    which = [i for i, b in enumerate(segs.bounds) if only is None or b in only]
    weak = [i for i in which if not segs.judge(i)[2]]
    dist = np.array([segs.judge(i)[0] for i in weak])
    if only is not None and np.unique(dist).size == dist.size:
        return [weak[j] for j in np.argsort(dist, kind="stable").tolist()]
    every = np.array([segs.judge(i)[0] for i in range(len(segs.bounds))])
    is_weak = set(weak)
    return [i for i in np.argsort(every).tolist() if i in is_weak]


def contact_frame(normals: NDArray[np.float64]) -> NDArray[np.float64]:
    """(3, 4): the two sides' contact normals (3, 2; merge_within's are
    ``_Segments.frame_normals``) and two unit tangents orthogonal to their mean. Along these,
    v^T K v sees a stiffness gained or lost along the normal or in the tangent plane (a sponge
    met sideways), but not the coupling friction makes between the normal push and a tangent
    (K_tn: the friction force grows with the push along the stroke's direction, t^T K t and
    n^T K n unchanged as the stroke turns) as long as n is the normal: along a direction
    tilted off it by e, v^T K v takes about e K_tn."""
    mean = normals[:, 0] + normals[:, 1]
    norm = float(np.linalg.norm(mean))
    n = mean / norm if norm > 0 else normals[:, 0]
    seed = np.zeros(3)
    seed[int(np.argmin(np.abs(n)))] = 1.0  # the axis least along n
    t1 = _cross(n, seed)
    t1 /= np.linalg.norm(t1)
    out = np.empty((3, 4))  # = np.column_stack((normals, t1, t2))
    out[:, :2], out[:, 2], out[:, 3] = normals, t1, _cross(n, t1)
    return out


def slip_directions(
    normals: NDArray[np.float64],
    vecs: NDArray[np.float64],
    a: BatchEstimate,
    b: BatchEstimate,
    a_param: float,
    kv: float,
    limit: float,
    principal: tuple[Principal, Principal] | None = None,
) -> NDArray[np.float64] | None:
    """(3, m): the two sides' contact normals (3, 2), then those of the directions ``vecs``
    (3, j; the two sides' principal directions) along which the stiffer side is not rigid and
    determined, i.e. not k >= Kv - band (the contrast's own "within its band of Kv is rigid")
    with band <= ``limit`` (DETERMINED x Kv): sticking friction holds the tip there as a rigid
    constraint would (LuGre's pre-sliding stiffness sigma0 F_n is thousands of N/m, rigid
    through Kv) and sliding leaves it free, so along such a direction the stiffness changes
    with stick and slip on one surface. A contact gained or lost changes the stiffness along
    its normal (always judged), a soft one met sideways (a sponge beside a pad) is not rigid.
    None (judge along the principal directions, as the rounds do) unless both sides touch
    something (their largest principal stiffness beyond its band): a tip stuck after free
    motion is a contact gained, not friction's switch."""
    pa, pb = principal or (principal_of(a), principal_of(b))
    c = np.ascontiguousarray
    ka, kb = (c(e.theta_I[1:4, :].T) for e in (a, b))
    ga, gb = (c(e.g[1:4, 1:4]) for e in (a, b))
    touch, keep = slip_kept(
        c(vecs), ka, kb, c(a.s_eff), ga, c(b.s_eff), gb, float(pa[0][2]), float(pb[0][2]),
        c(pa[1][:, 2]), c(pb[1][:, 2]), a_param, kv, limit,
    )  # fmt: skip
    if not touch:  # friction needs a contact on both sides: some stiffness beyond its band
        return None
    out: NDArray[np.float64] = np.concatenate((normals, vecs[:, keep]), axis=1)
    return out


def _cross(a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]:
    """a x b of two 3-vectors: the products and differences np.cross forms, on floats (the same
    numbers, without its per-call overhead)."""
    a0, a1, a2 = (float(x) for x in a)
    b0, b1, b2 = (float(x) for x in b)
    return np.array((a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0))


def merge_within(
    result: EstimationResult,
    bounds: NDArray[np.int64],
    only: frozenset[int],
    *,
    blocks: RowBlocks,
    along_frame: bool = False,
    memo: RangeMemo | None = None,
) -> NDArray[np.int64]:
    """``bounds`` after the refinement's own merge step (``_merge_weak``, with on-line
    boundaries the data cannot judge kept) across the boundaries in ``only`` alone, the rest
    kept whatever their evidence; ``along_frame``: the stiffness contrast judged along the two
    sides' contact frame (``contact_frame``) instead of the principal directions; ``memo``: the
    refinement's RangeMemo of this log, if kept. With SLIDE_MERGE, a boundary between two sides
    of one sliding contact (one Coulomb law explains the tangential force of each) is judged
    along their normals alone (``_Segments._sliding``, segment/sliding.py)."""
    memo = RangeMemo.of(result, blocks, memo)
    cu0 = memo.cu0
    segs = _Segments(result, memo, [int(b) for b in bounds], cu0, memo.scale_N, memo.tau)
    segs.along_frame = along_frame
    segs.slide = result.params.refinement.SLIDE_MERGE > 0  # one sliding contact: its normals judge
    segs.set_guard(True)
    _merge_weak(segs, only)
    return np.asarray(segs.bounds, dtype=np.int64)


def refine_boundaries(
    result: EstimationResult,
    extra_candidates: NDArray[np.int64] | None = None,
    *,
    blocks: RowBlocks | None = None,
    memo: RangeMemo | None = None,
) -> Refinement:
    """Final boundaries from the on-line run's detections and e series (see the module doc);
    ``extra_candidates`` (sample indices, e.g. another detector's) are considered too;
    ``blocks``: the log's RowBlocks if already built; ``memo``: a RangeMemo of this log and
    blocks to keep what is computed in (for merge_within after)."""
    prm = result.params
    rp = prm.refinement
    n = result.n_samples
    online = result.detections.kappa.astype(np.int64)
    loose = loose_candidates(result, rp.LOOSE_E) if rp.LOOSE_E < 1.0 else np.zeros(0, np.int64)
    extra_c = np.zeros(0, np.int64) if extra_candidates is None else np.asarray(extra_candidates, np.int64)
    cand = np.unique(np.concatenate([online, loose, extra_c]))
    if memo is None:
        memo = RangeMemo(result, blocks or RowBlocks(result.p_m, result.f_N, result.du, result.p_r_m[0]))
    assert memo.result is result and blocks in (None, memo.blocks), "a RangeMemo serves its own log"
    cu0 = memo.cu0
    cu = cu0[1:]  # cu[k] = du[0] + ... + du[k]
    scale, tau = memo.scale_N, memo.tau
    bounds = _thin(cand, cu, rp.MIN_SEGMENT_U * prm.U, n)
    extra: list[int] = []
    bounds = _place(result, memo, bounds, cu, extra, tau=tau)
    bounds = _thin(np.asarray(bounds + extra, dtype=np.int64), cu, rp.MIN_SEGMENT_U * prm.U, n)
    segs = _Segments(result, memo, bounds, cu0, scale, tau)
    judged: list[tuple[float, float, str]] = []
    for round_ in range(int(rp.ROUNDS)):  # merge, place again, until every boundary left is a change
        before = list(segs.bounds)
        segs.set_guard(round_ > 0 or rp.ROUNDS < 2)
        _merge_weak(segs)
        # after the first round only the neighbours of a merge have anything new to be placed by
        which = None if round_ == 0 else _next_to_removed(before, segs.bounds)
        fences = np.asarray(before, dtype=np.int64) if rp.FENCED_PLACEMENT > 0 else None
        placed = _place(result, memo, segs.bounds, cu, window_u=rp.FINAL_WINDOW_U, which=which, tau=tau,
                        fences=fences)  # fmt: skip
        final = _thin(np.asarray(placed, dtype=np.int64), cu, rp.MIN_SEGMENT_U * prm.U, n)
        if which is not None and len(final) == len(segs.bounds):
            for i in which:
                if final[i] != segs.bounds[i]:
                    segs.move(i, final[i])
        else:
            segs = _Segments(result, memo, final, cu0, scale, tau)
        segs.set_guard(True)
        judged = [segs.judge(i) for i in range(len(segs.bounds))]
        if all(j[2] for j in judged):
            break
    if rp.STICK_MERGE > 0:  # last, once: merge where only the tip sticking or slipping differs
        segs.stick = True
        segs._distances = [None] * len(segs.bounds)
        _merge_weak(segs)
    judged = [segs.judge(i) for i in range(len(segs.bounds))]
    bounds_arr = np.asarray(segs.bounds, dtype=np.int64)
    return Refinement(
        bounds_arr,
        cand.astype(np.int64),
        np.array([j[0] for j in judged]),
        np.array([segs.lr(i) for i in range(len(judged))]),
        tuple(j[2] or "last-round" for j in judged),
        _detected(result, bounds_arr, cu),
    )


def _detected(
    result: EstimationResult, bounds: NDArray[np.int64], cu: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Time of the on-line detection whose change instant lies nearest each boundary, within
    one U-window of forgetting distance; NaN if none does."""
    det = result.detections
    out = np.full(bounds.shape[0], np.nan)
    if len(det) == 0:
        return out
    at = cu[det.kappa]  # each detection's change instant, in forgetting distance
    for i, b in enumerate(bounds.tolist()):
        gap = np.abs(at - cu[b])
        j = int(np.argmin(gap))
        if gap[j] <= result.params.U:
            out[i] = det.t_detected_s[j]
    return out
