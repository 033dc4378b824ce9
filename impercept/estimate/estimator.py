"""A thin stateful class over the compiled kernel, and the one-call ``estimate``."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from impercept.errors import EstimationError
from impercept.estimate import kernel
from impercept.estimate.kernel import IPAR, IST, NA, NR, KernelOutput, KernelState
from impercept.estimate.model import basis_scale, offset_band_weights
from impercept.estimate.result import Detections, EstimationResult
from impercept.params import Params
from impercept.records import UNIFORM_RTOL

__all__ = ["ImpedanceEstimator", "KeptRows", "check_uniform_time", "estimate"]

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

    def kernel_view(self) -> KernelOutput:
        """The same arrays as the kernel's output structure."""
        return KernelOutput(
            self.p_m, self.du, self.e, self.kappa, self.theta_I, self.band, self.valid, self.cond,
            self.det_k, self.det_kappa,
        )  # fmt: skip

    def first(self, n: int) -> ChunkOutput:
        """A ChunkOutput whose arrays are views of this one's first n rows (a reused buffer)."""
        view = ChunkOutput.__new__(ChunkOutput)
        for name in self.__slots__:
            setattr(view, name, getattr(self, name)[:n])
        return view


def _ring(cap: int) -> dict[str, NDArray[Any]]:
    """The ring fields of KernelState for ``cap`` slots, zeroed."""
    return {
        "ring_x": np.zeros((cap, NR, NA)),
        "ring_ls": np.zeros((cap, 3, 3)),
        "ring_flag": np.zeros(cap, dtype=np.int8),
        "ring_du": np.zeros(cap),
        "ring_z": np.zeros((cap, NA)),
    }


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
        par = np.zeros(IPAR.N)
        par[IPAR.T] = self.period_s
        par[IPAR.KV] = params.Kv
        par[IPAR.BV] = params.Bv
        par[IPAR.TH] = params.TH
        par[IPAR.XH] = params.XH
        par[IPAR.A] = params.A
        par[IPAR.U] = params.U
        par[IPAR.S0] = params.S0
        par[IPAR.RESEED] = 1.0 if params.reseed else 0.0
        self._p0: NDArray[np.float64] | None = None
        ist = np.zeros(IST.N, dtype=np.int64)
        ist[IST.LAST_NOT] = 1
        self._state = KernelState(
            par=par,
            dscale=basis_scale(self.period_s),
            wc=np.zeros(NR),
            p0=np.zeros(3),
            ist=ist,
            wsum=np.zeros(2),
            hist=np.zeros((6, 3)),
            rf=np.zeros((NA, NA)),
            adiag=np.zeros(NA),
            **_ring(max(16, ring_capacity)),
        )
        self._det_k: list[int] = []
        self._det_kappa: list[int] = []

    def _grow_ring(self) -> None:
        """Twice the ring's capacity, samples k - cap .. k - 1 moved to their new slots."""
        st = self._state
        old_cap = st.ring_du.shape[0]
        k = int(st.ist[IST.K])
        idx = np.arange(max(0, k - old_cap), k)
        ring = _ring(2 * old_cap)
        for name, dst in ring.items():
            dst[idx % (2 * old_cap)] = getattr(st, name)[idx % old_cap]
        self._state = st._replace(**ring)

    @property
    def n_seen(self) -> int:
        """Samples fed so far."""
        return int(self._state.ist[IST.K])

    @property
    def ring_capacity(self) -> int:
        return int(self._state.ring_du.shape[0])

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
            self._state.p0[:] = self._p0
            self._state.wc[:] = offset_band_weights(self.period_s, self._p0)
        ist = self._state.ist
        ist[IST.NDET] = 0
        view = out.kernel_view()
        done = 0
        while done < n:
            done = int(kernel.run_chunk(p_r, f, self._state, view, done))
            if done < n:
                self._grow_ring()
        nd = int(ist[IST.NDET])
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
    sink: Callable[[KeptRows], None] | None = None,
) -> EstimationResult:
    """Run the estimator over a whole log sampled uniformly.

    time_s: sample times [s] (N,), uniform; p_r_m: real end-effector positions [m] (N, 3) in
    the base frame; f_N: force applied by the end-effector to the environment [N] (N, 3).
    every: keep Theta_I and its bands at every ``every``-th sample only (``rows`` of the
    result), for long logs; everything else, detections included, is computed at full rate and
    is identical whatever ``every`` is. progress(done, total), if given, is called after each
    chunk of samples; sink(kept), if given, receives the kept rows of each chunk as soon as they
    are final (to write them out while the estimation goes on).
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
    if progress is None and sink is None and every == 1:
        out = est.update(p_r, f)
    else:
        reduced = _Reduced(n, every)
        buffer = ChunkOutput(min(n, PROGRESS_CHUNK))
        for lo in range(0, n, PROGRESS_CHUNK):
            hi = min(lo + PROGRESS_CHUNK, n)
            est.update(p_r[lo:hi], f[lo:hi], buffer=reduced.chunk(lo, hi, buffer))
            kept = reduced.keep(lo, hi, buffer)
            if sink is not None:
                sink(kept)
            if progress is not None:
                progress(hi, n)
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


class KeptRows(NamedTuple):
    """The kept rows of one chunk of samples, final (views into the result being built)."""

    rows: NDArray[np.int64]
    """(R,) their sample indices."""
    p_m: NDArray[np.float64]
    """(R, 3) virtual positions [m] at those samples."""
    e: NDArray[np.float64]
    """(R,) the detection statistic e."""
    theta_I: NDArray[np.float64]
    """(R, 10, 3) Theta_I, NaN where not valid."""
    band: NDArray[np.float64]
    """(R, 10, 3) its bands."""


class _Reduced:
    """Full-rate scalars of a whole log and Theta_I, bands at every ``every``-th sample. The
    kernel writes the scalars straight into them (``chunk``); Theta_I and its bands go through a
    reused buffer unless every row is kept."""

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

    def chunk(self, lo: int, hi: int, buffer: ChunkOutput) -> ChunkOutput:
        """Where the kernel writes samples lo .. hi-1: views of these arrays, the rest in buffer."""
        view = buffer.first(hi - lo)
        names = ["p_m", "du", "e", "kappa", "valid", "cond"]
        if self.every == 1:
            names += ["theta_I", "band"]
        for name in names:
            setattr(view, name, getattr(self, name)[lo:hi])
        return view

    def keep(self, lo: int, hi: int, buffer: ChunkOutput) -> KeptRows:
        """Copy the kept rows of Theta_I and bands of samples lo .. hi-1 out of buffer."""
        first = -(-lo // self.every)  # first kept row at or after lo
        last = -(-hi // self.every)
        if self.every > 1:
            start = first * self.every - lo
            self.theta_I[first:last] = buffer.theta_I[start : hi - lo : self.every]
            self.band[first:last] = buffer.band[start : hi - lo : self.every]
        rows = self.rows[first:last]
        return KeptRows(rows, self.p_m[rows], self.e[rows], self.theta_I[first:last], self.band[first:last])
