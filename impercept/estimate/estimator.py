"""A thin stateful class over the compiled kernel, and the one-call ``estimate``."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from impercept.errors import EstimationError
from impercept.estimate import kernel
from impercept.estimate.kernel import IPAR, IST, NA, NR
from impercept.estimate.model import basis_scale, offset_band_weights
from impercept.estimate.result import Detections, EstimationResult
from impercept.params import Params
from impercept.records import UNIFORM_RTOL

__all__ = ["ImpedanceEstimator", "check_uniform_time", "estimate"]

PROGRESS_CHUNK = 1 << 17
"""Samples per update when progress is reported (about 0.1 s of work)."""


class ChunkOutput:
    """Per-sample outputs of one chunk (arrays as in EstimationResult)."""

    __slots__ = ("band", "cond", "det_k", "det_kappa", "du", "e", "kappa", "p_m", "theta_I", "valid")

    def __init__(self, n: int) -> None:
        self.p_m = np.empty((n, 3))
        self.du = np.empty(n)
        self.e = np.empty(n)
        self.kappa = np.empty(n, dtype=np.int64)
        self.theta_I = np.empty((n, NR, 3))
        self.band = np.empty((n, NR, 3))
        self.valid = np.empty(n, dtype=np.bool_)
        self.cond = np.empty(n)
        self.det_k = np.empty(n, dtype=np.int64)
        self.det_kappa = np.empty(n, dtype=np.int64)

    @property
    def capacity(self) -> int:
        return int(self.du.shape[0])

    def first(self, n: int) -> ChunkOutput:
        """A ChunkOutput whose arrays are views of this one's first n rows (a reused buffer)."""
        view = ChunkOutput.__new__(ChunkOutput)
        for name in self.__slots__:
            setattr(view, name, getattr(self, name)[:n])
        return view


class ImpedanceEstimator:
    """On-line estimator of one log: feed samples in chunks of any size with ``update``.

    State is the square-root factor of eq. (26)-(28), the last two samples, and a ring buffer
    over one U-window for the detection test, so memory does not grow with the log.
    """

    def __init__(self, params: Params, period_s: float, *, ring_capacity: int = 64) -> None:
        if not (period_s > 0 and math.isfinite(period_s)):
            raise EstimationError(f"sample period {period_s!r} s is not a positive number")
        self.params = params
        self.period_s = float(period_s)
        self._par = np.zeros(IPAR.N)
        self._par[IPAR.T] = self.period_s
        self._par[IPAR.KV] = params.Kv
        self._par[IPAR.BV] = params.Bv
        self._par[IPAR.TH] = params.TH
        self._par[IPAR.XH] = params.XH
        self._par[IPAR.A] = params.A
        self._par[IPAR.U] = params.U
        self._par[IPAR.S0] = params.S0
        self._par[IPAR.RESEED] = 1.0 if params.reseed else 0.0
        self._dscale = basis_scale(self.period_s)
        self._p0: NDArray[np.float64] | None = None
        self._wc = np.zeros(NR)
        self._ist = np.zeros(IST.N, dtype=np.int64)
        self._ist[IST.LAST_NOT] = 1
        self._wsum = np.zeros(2)
        self._hist = np.zeros((6, 3))
        self._rf = np.zeros((NA, NA))
        self._adiag = np.zeros(NA)
        self._alloc_ring(max(16, ring_capacity))
        self._det_k: list[int] = []
        self._det_kappa: list[int] = []

    def _alloc_ring(self, cap: int) -> None:
        self._ring_x = np.zeros((cap, NR, NA))
        self._ring_ls = np.zeros((cap, 3, 3))
        self._ring_flag = np.zeros(cap, dtype=np.int8)
        self._ring_du = np.zeros(cap)
        self._ring_z = np.zeros((cap, NA))

    def _grow_ring(self) -> None:
        old = (self._ring_x, self._ring_ls, self._ring_flag, self._ring_du, self._ring_z)
        old_cap = self._ring_du.shape[0]
        k = int(self._ist[IST.K])
        first = max(0, k - old_cap)
        self._alloc_ring(2 * old_cap)
        new = (self._ring_x, self._ring_ls, self._ring_flag, self._ring_du, self._ring_z)
        idx = np.arange(first, k)
        for dst, src in zip(new, old, strict=True):
            dst[idx % (2 * old_cap)] = src[idx % old_cap]  # type: ignore[index]

    @property
    def n_seen(self) -> int:
        """Samples fed so far."""
        return int(self._ist[IST.K])

    @property
    def ring_capacity(self) -> int:
        return int(self._ring_du.shape[0])

    def update(self, p_r_m: ArrayLike, f_N: ArrayLike, *, buffer: ChunkOutput | None = None) -> ChunkOutput:
        """Feed the next samples: real positions [m] (n, 3) and forces [N] (n, 3).

        buffer: a ChunkOutput of at least n rows to write into (its first n rows are returned,
        overwritten by the next call): saves allocating the outputs of every chunk.
        """
        p_r = np.ascontiguousarray(p_r_m, dtype=np.float64)
        f = np.ascontiguousarray(f_N, dtype=np.float64)
        if p_r.ndim != 2 or p_r.shape[1] != 3 or f.shape != p_r.shape:
            raise EstimationError(f"positions {p_r.shape} and forces {f.shape} must both be (n, 3)")
        n = p_r.shape[0]
        out = buffer.first(n) if buffer is not None and buffer.capacity >= n else ChunkOutput(n)
        if n == 0:
            return out
        if self._p0 is None:
            self._p0 = p_r[0].copy()
            self._wc = offset_band_weights(self.period_s, self._p0)
        self._ist[IST.NDET] = 0
        done = 0
        while done < n:
            done = int(kernel.run_chunk(
                p_r, f, self._par, self._dscale, self._wc, self._p0, self._ist, self._wsum,
                self._hist, self._rf, self._adiag, self._ring_x, self._ring_ls,
                self._ring_flag, self._ring_du, self._ring_z, out.p_m, out.du, out.e, out.kappa,
                out.theta_I, out.band, out.valid, out.cond, out.det_k, out.det_kappa, done,
            ))  # fmt: skip
            if done < n:
                self._grow_ring()
        nd = int(self._ist[IST.NDET])
        out.det_k = out.det_k[:nd].copy()
        out.det_kappa = out.det_kappa[:nd].copy()
        self._det_k.extend(int(v) for v in out.det_k)
        self._det_kappa.extend(int(v) for v in out.det_kappa)
        return out

    def detections(self, time_s: NDArray[np.float64]) -> Detections:
        """All detections so far, with times taken from ``time_s`` (indexed by sample)."""
        k_c = np.asarray(self._det_k, dtype=np.int64)
        kap = np.asarray(self._det_kappa, dtype=np.int64)
        return Detections(k_c=k_c, kappa=kap, t_detected_s=time_s[k_c], t_change_s=time_s[kap])


def check_uniform_time(time_s: NDArray[np.float64]) -> float:
    """The sample period of uniformly spaced times, or EstimationError saying where they are not."""
    if time_s.ndim != 1 or time_s.shape[0] < 2:
        raise EstimationError("need at least two sample times")
    dt = np.diff(time_s)
    period = float((time_s[-1] - time_s[0]) / (time_s.shape[0] - 1))
    if not period > 0:
        raise EstimationError("sample times do not increase")
    bad = np.flatnonzero(np.abs(dt - period) > UNIFORM_RTOL * period)
    if bad.size:
        i = int(bad[0])
        raise EstimationError(
            f"sample times are not uniform: interval {dt[i]:.6g} s after sample {i} "
            f"(t={time_s[i]:.6f} s) vs mean period {period:.6g} s; resample first "
            "(impercept.read.resample_uniform)"
        )
    return period


def estimate(
    time_s: ArrayLike,
    p_r_m: ArrayLike,
    f_N: ArrayLike,
    params: Params | None = None,
    *,
    every: int = 1,
    progress: Callable[[int, int], None] | None = None,
) -> EstimationResult:
    """Run the estimator over a whole log sampled uniformly.

    time_s: sample times [s] (N,), uniform; p_r_m: real end-effector positions [m] (N, 3) in
    the base frame; f_N: force applied by the end-effector to the environment [N] (N, 3).
    every: keep Theta_I and its bands at every ``every``-th sample only (``rows`` of the
    result), for long logs; everything else, detections included, is computed at full rate and
    is identical whatever ``every`` is. progress(done, total), if given, is called after each
    chunk of samples.
    """
    params = params or Params()
    t = np.ascontiguousarray(time_s, dtype=np.float64)
    p_r = np.ascontiguousarray(p_r_m, dtype=np.float64)
    f = np.ascontiguousarray(f_N, dtype=np.float64)
    if p_r.shape != (t.shape[0], 3) or f.shape != p_r.shape:
        raise EstimationError(f"time {t.shape}, positions {p_r.shape} and forces {f.shape} disagree")
    if every < 1:
        raise EstimationError(f"every={every!r}: keep every N-th estimate with N >= 1")
    period = check_uniform_time(t)
    est = ImpedanceEstimator(params, period)
    n = t.shape[0]
    rows = None
    out: ChunkOutput | _Reduced
    if progress is None and every == 1:
        out = est.update(p_r, f)
    else:
        reduced = _Reduced(n, every)
        buffer = ChunkOutput(min(n, PROGRESS_CHUNK))
        for lo in range(0, n, PROGRESS_CHUNK):
            part = est.update(p_r[lo : lo + PROGRESS_CHUNK], f[lo : lo + PROGRESS_CHUNK], buffer=buffer)
            reduced.store(lo, part)
            if progress is not None:
                progress(min(lo + PROGRESS_CHUNK, n), n)
        rows = None if every == 1 else reduced.rows
        out = reduced
    return EstimationResult(
        time_s=t,
        period_s=period,
        p_r_m=p_r,
        p_m=out.p_m,
        f_N=f,
        du=out.du,
        kappa=out.kappa,
        e=out.e,
        theta_I=out.theta_I,
        band=out.band,
        valid=out.valid,
        cond=out.cond,
        detections=est.detections(t),
        params=params,
        rows=rows,
    )


class _Reduced:
    """Full-rate scalars of a whole log and Theta_I, bands at every ``every``-th sample."""

    def __init__(self, n: int, every: int) -> None:
        self.every = every
        self.rows = np.arange(0, n, every, dtype=np.int64)
        self.p_m = np.empty((n, 3))
        self.du = np.empty(n)
        self.e = np.empty(n)
        self.kappa = np.empty(n, dtype=np.int64)
        self.valid = np.empty(n, dtype=np.bool_)
        self.cond = np.empty(n)
        self.theta_I = np.empty((self.rows.shape[0], NR, 3))
        self.band = np.empty((self.rows.shape[0], NR, 3))

    def store(self, lo: int, part: ChunkOutput) -> None:
        hi = lo + part.du.shape[0]
        for name in ("p_m", "du", "e", "kappa", "valid", "cond"):
            getattr(self, name)[lo:hi] = getattr(part, name)
        first = -(-lo // self.every)  # first kept row at or after lo
        last = -(-hi // self.every)
        take = self.rows[first:last] - lo
        self.theta_I[first:last] = part.theta_I[take]
        self.band[first:last] = part.band[take]
