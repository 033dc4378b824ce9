"""Phases: the segments grouped into free motion and contact, with the contact's kind and edges.

A contact phase begins and ends where the tip's force and its stiffness both say so: the
segments are cut where the stiffness changes, and a segment is in contact when its median force
stands off the free-motion level by more than ``PhaseParams.contact_fraction`` of the log's force
scale, ``contact_sigmas`` of its noise and ``contact_spread`` of the free-motion force's own
spread. (A stiffness veto, "not free along the normal", was tried and dropped: a tool pressed at
constant force while it slides shows no normal stiffness.) Consecutive contact segments form
one contact phase, so the cuts a contact gets at friction reversals, stick/slip switches or a
soft-to-rigid transition stay inside it. Each contact's onset and release are then refined to
the samples where the normal force leaves and regains its free-motion level: the median of the
neighbouring free phase, within ``edge_sigmas`` of the log's force noise (report.json ``data``)
or ``edge_spread`` robust spreads of that free phase's own force, whichever is wider.

Stiffness along a unit direction n: k_n = n^T K n with band sqrt(A (n^T S n)(n^T G_KK n)) (as
segment/directions.py for principal directions). Through the virtual effector of stiffness Kv
the apparent k_n = k_env Kv / (k_env + Kv), so k_env = k_n Kv / (Kv - k_n), and a rigid
contact appears as k_n = Kv.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from impercept.params import PhaseParams
from impercept.segment.batch import BatchEstimate
from impercept.segment.directions import k_env_band, k_env_from_apparent
from impercept.segment.forcenorms import deviation_norms
from impercept.segment.medians import median_columns, median_mad, percentile_in_place
from impercept.segment.scans import first_above, first_within, last_above, last_within, quiet_runs
from impercept.segment.table import Segment

__all__ = [
    "CONTACT_KINDS",
    "ForceMemo",
    "Phase",
    "PhaseParams",
    "SampleRange",
    "apparent_to_env",
    "contact_pieces",
    "find_phases",
    "free_level",
    "normal_stiffness",
    "stiffness_kind",
]

CONTACT_KINDS = ("rigid", "soft", "mixed", "unknown")
"""A contact phase's kind; "unknown" where no segment's normal stiffness is determined."""


class SampleRange(Protocol):
    """Samples k_start .. k_end (inclusive): all contact_pieces reads of a segment."""

    @property
    def k_start(self) -> int: ...

    @property
    def k_end(self) -> int: ...


@dataclasses.dataclass(frozen=True)
class Phase:
    """A run of consecutive samples k_start .. k_end (inclusive) of one kind."""

    index: int
    kind: str
    """free, or a contact: rigid, soft, mixed, unknown (CONTACT_KINDS)."""
    k_start: int
    k_end: int
    t_start_s: float
    t_end_s: float
    segments: tuple[str, ...]
    """Labels of the segments it overlaps."""
    mean_normal_force_N: float
    """Mean of (f - free level) . normal over its samples [N] (force applied by the tip)."""
    normal: tuple[float, float, float]
    """Unit direction of its mean force above the free level (base frame); for free phases that
    of the whole log's contacts, or (0, 0, 0)."""
    k_normal_N_per_m: float
    """Apparent stiffness of its most certain soft segment (of its most certain segment of its
    kind where none is soft) along that segment's own contact normal, the direction of the
    segment's mean force above the free level [N/m]."""
    k_normal_band_N_per_m: float
    k_env_N_per_m: float
    """Environment stiffness along the normal, k Kv / (Kv - k) [N/m]; inf where rigid."""
    k_env_band_N_per_m: float
    k_env_segment: str
    """The segment k_normal and k_env come from ('' where none is determined)."""
    pieces: tuple[tuple[str, float, float], ...] = ()
    """For a contact: (kind, t_start_s, t_end_s) of each segment inside it (rigid, soft,
    unknown, ...), clipped to the phase: where a mixed contact is soft and where rigid."""

    @property
    def duration_s(self) -> float:
        return self.t_end_s - self.t_start_s

    @property
    def is_contact(self) -> bool:
        return self.kind != "free"

    def as_dict(self) -> dict[str, object]:
        """As written to report.json and results.mcap (non-finite floats as json_safe makes them)."""
        return {
            "phase": self.index,
            "kind": self.kind,
            "t_start_s": self.t_start_s,
            "t_end_s": self.t_end_s,
            "duration_s": self.duration_s,
            "k_start": self.k_start,
            "k_end": self.k_end,
            "mean_normal_force_N": self.mean_normal_force_N,
            "normal": list(self.normal),
            "k_normal_N_per_m": self.k_normal_N_per_m,
            "k_normal_band_N_per_m": self.k_normal_band_N_per_m,
            "k_env_N_per_m": self.k_env_N_per_m,
            "k_env_band_N_per_m": self.k_env_band_N_per_m,
            "k_env_segment": self.k_env_segment,
            "pieces": [list(p) for p in self.pieces],
            "segments": list(self.segments),
        }


def normal_stiffness(batch: BatchEstimate, n: NDArray[np.float64], a_param: float) -> tuple[float, float]:
    """(n^T K n, its band sqrt(A (n^T S n)(n^T G_KK n))) for a unit n (3,); K[a, b] = theta_I[1+b, a]."""
    k = batch.theta_I[1:4, :].T
    stiff = float(n @ k @ n)
    band = math.sqrt(max(0.0, a_param * float(n @ batch.s_eff @ n) * float(n @ batch.g[1:4, 1:4] @ n)))
    return stiff, band


def apparent_to_env(k: float, band: float, kv: float) -> tuple[float, float]:
    """(k_env, band) from the apparent k = k_env Kv / (k_env + Kv): k_env = k Kv / (Kv - k),
    dk_env/dk = Kv^2 / (Kv - k)^2; inf at or beyond Kv; k itself without a virtual effector."""
    return k_env_from_apparent(k, kv), k_env_band(k, band, kv)


def stiffness_kind(k: float, band: float, kv: float) -> str:
    """free (0 within the band), rigid (Kv within it), soft (between), non-passive (negative
    beyond it), unknown (band wider than Kv/2, or not finite)."""
    scale = kv if math.isfinite(kv) else max(abs(k), 1.0)
    if not (math.isfinite(k) and math.isfinite(band)) or band > 0.5 * scale:
        return "unknown"
    if abs(k) <= band:
        return "free"
    if k < 0:
        return "non-passive"
    if math.isfinite(kv) and k >= kv - band:
        return "rigid"
    return "soft"


def _seg_kind(seg: Segment, n: NDArray[np.float64], a_param: float, kv: float) -> tuple[str, float, float]:
    """(kind, apparent k, band) of a segment along the unit direction n; where n leaves it
    undetermined (a tip pressed on a pad and pushed sideways into a sponge: its mean force is
    oblique to both), along its softest constrained principal direction instead (soft before rigid)."""
    if seg.batch is None or not np.all(np.isfinite(seg.batch.theta_I)):
        return "unknown", math.nan, math.nan
    k, band = normal_stiffness(seg.batch, n, a_param)
    kind = stiffness_kind(k, band, kv)
    if kind in {"soft", "rigid"}:
        return kind, k, band
    for label in ("soft", "rigid"):
        for d in seg.directions:
            if d.label == label:
                return label, d.k_N_per_m, d.band_N_per_m
    return kind, k, band


def free_level(f_N: NDArray[np.float64], segments: Sequence[Segment]) -> tuple[NDArray[np.float64], int]:
    """The tip's force in free motion (3,) [N] and the segment it comes from: the median force of
    the segment whose median force is smallest (nothing touches a tip in free motion; what
    remains is the sensor's bias)."""
    return _free_level(_medians(f_N, segments))


def _medians(f_N: NDArray[np.float64], segments: Sequence[Segment]) -> list[NDArray[np.float64]]:
    """Each segment's median force (3,) [N]."""
    return [np.median(f_N[s.k_start : s.k_end + 1], axis=0) for s in segments]


class ForceMemo:
    """What ``contact_pieces`` computes from one log's force ``f_N`` over a sample range, kept by
    the range: the median force of samples a .. b, and the log's force scale and the free
    spread about the median of the free-level segment's samples a .. b (both functions of f_N
    and the range alone), and by the range and f0 (and the noise) each range's |median - f0|
    and the noise along it. Cut rounds ask again for the ranges of the segments they left
    alone: the same numbers as computing them again, once."""

    def __init__(self, f_N: NDArray[np.float64]) -> None:
        self.f_N = f_N
        self._median: dict[tuple[int, int], NDArray[np.float64]] = {}
        self._free: dict[tuple[int, int], tuple[float, float]] = {}
        self._scale: dict[bytes, float] = {}
        self._dev: NDArray[np.float64] | None = None
        self._norm: dict[tuple[int, int], float] = {}
        self._deviation: dict[tuple[int, int, bytes], float] = {}
        self._standoff: dict[tuple[int, int, bytes, bytes], tuple[float, float] | None] = {}
        self.contacts: dict[tuple[object, ...], list[tuple[int, int]]] = {}
        """``_contact_pieces`` of a contact, by all it reads besides f_N: its samples, its sides'
        samples, the free-level segment's, f0's bytes, the floor, the period, the noise's bytes
        and the parameters (contact_pieces keeps them: the same numbers as computing them again)."""

    @staticmethod
    def of(f_N: NDArray[np.float64], memo: ForceMemo | None) -> ForceMemo:
        """``memo`` (which must be f_N's), or a new one for f_N."""
        if memo is None:
            return ForceMemo(f_N)
        assert memo.f_N is f_N, "a ForceMemo serves the force it was made for"
        return memo

    def median(self, a: int, b: int) -> NDArray[np.float64]:
        """The median force (3,) [N] of samples a .. b (inclusive); read-only."""
        got = self._median.get((a, b))
        if got is None:
            got = self._median[(a, b)] = median_columns(self.f_N[a : b + 1])
            got.flags.writeable = False
        return got

    def median_norm(self, a: int, b: int) -> float:
        """|median force| [N] of samples a .. b (``_free_level``'s measure)."""
        got = self._norm.get((a, b))
        if got is None:
            got = self._norm[(a, b)] = float(np.linalg.norm(self.median(a, b)))
        return got

    def deviation(self, a: int, b: int, f0: NDArray[np.float64], f0_key: bytes) -> float:
        """|median f - f0| [N] of samples a .. b (``_free_variation``); f0_key: f0's bytes."""
        key = (a, b, f0_key)
        got = self._deviation.get(key)
        if got is None:
            got = self._deviation[key] = float(np.linalg.norm(self.median(a, b) - f0))
        return got

    def standoff(self, a: int, b: int, f0: NDArray[np.float64], f0_key: bytes, noise: NDArray[np.float64],
                 noise_key: bytes) -> tuple[float, float] | None:  # fmt: skip
        """(|median f - f0|, the noise's sigma along median f - f0) of samples a .. b, None where
        the median is f0 (``_segment_standoff``); f0_key, noise_key: f0's and the noise's bytes."""
        key = (a, b, f0_key, noise_key)
        if key in self._standoff:
            return self._standoff[key]
        m = self.median(a, b) - f0
        n = _unit(m)
        got = None if n is None else (float(np.linalg.norm(m)), float(np.sqrt(np.sum((n * noise) ** 2))))
        self._standoff[key] = got
        return got

    def free_stats(self, a: int, b: int) -> tuple[float, float]:
        """(force scale, free spread) [N] with the free level f0 the median of samples a .. b:
        the 98th percentile of |f - f0| over the log, and 1.4826 MAD of |f - f0| over a .. b."""
        got = self._free.get((a, b))
        if got is None:
            f0 = self.median(a, b)
            free_dev = deviation_norms(self.f_N[a : b + 1], f0)  # norm(f - f0, axis=1)
            spread = 1.4826 * median_mad(free_dev)[1]  # median(|free_dev - median(free_dev)|)
            key = f0.tobytes()
            scale = self._scale.get(key)
            if scale is None:  # the force scale is a function of f0 alone: free segments share it
                if self._dev is None:  # one buffer for every f0's |f - f0| (fresh memory is slow)
                    self._dev = np.empty(self.f_N.shape[0])
                scale = self._scale[key] = _force_scale(self.f_N, f0, self._dev)
            got = self._free[(a, b)] = (scale, spread)
        return got


def _free_level(medians: Sequence[NDArray[np.float64]]) -> tuple[NDArray[np.float64], int]:
    i = int(np.argmin([float(np.linalg.norm(m)) for m in medians]))
    best: NDArray[np.float64] = medians[i]
    return best, i


def _unit(v: NDArray[np.float64]) -> NDArray[np.float64] | None:
    norm = float(np.linalg.norm(v))
    return None if not math.isfinite(norm) or norm == 0.0 else v / norm


def _segment_standoff(
    memo: ForceMemo,
    segments: Sequence[SampleRange],
    f0: NDArray[np.float64],
    free_index: int,
    noise: NDArray[np.float64],
    prm: PhaseParams,
) -> tuple[list[float], list[float]]:
    """(|median f - f0|, threshold) of each segment: a segment is in contact when its median
    force stands off the free level by more than contact_fraction of the log's force scale,
    contact_sigmas of the noise along it and contact_spread of the free-motion force's own
    spread (a hand carrying a tool moves it about by several newtons). Where the stiffness
    changes the segments are already cut; the force says which side of the cut is the contact.
    (A segment whose median is the free level has threshold inf.)"""
    base = segments[free_index]
    scale, spread = memo.free_stats(base.k_start, base.k_end)
    stand, limit = [], []
    f0_key, noise_key = f0.tobytes(), noise.tobytes()
    for s in segments:  # each segment's median is memo.median(s.k_start, s.k_end), as in ``medians``
        got = memo.standoff(s.k_start, s.k_end, f0, f0_key, noise, noise_key)
        if got is None:
            stand.append(0.0)
            limit.append(math.inf)
            continue
        d, sigma_n = got
        stand.append(d)
        limit.append(
            max(prm.contact_fraction * scale, prm.contact_sigmas * sigma_n, prm.contact_spread * spread)
        )
    return stand, limit


def _free_variation(
    memo: ForceMemo,
    segments: Sequence[SampleRange],
    contact: Sequence[bool],
    f0: NDArray[np.float64],
    skip: int,
) -> float:
    """How far the free level wanders over the log [N]: the largest |median f - f0| of a free
    run of segments, without ``skip`` samples at either end (where a boundary beside a contact
    may have left part of its ramp); 0 where none is free."""
    devs = []
    f0_key = f0.tobytes()
    for i0, i1, is_c in _runs(contact):
        if is_c:
            continue
        a, b = segments[i0].k_start, segments[i1].k_end
        if b - a > 2 * skip:
            a, b = a + skip, b - skip
        devs.append(memo.deviation(a, b, f0, f0_key))
    return max(devs, default=0.0)


def _force_scale(
    f_N: NDArray[np.float64], f0: NDArray[np.float64], out: NDArray[np.float64] | None = None
) -> float:
    """The log's force scale [N]: the 98th percentile of |f - f0| (``out``: a buffer (N,) for
    |f - f0|, left partitioned)."""
    dev = deviation_norms(f_N, f0, out)  # np.linalg.norm(f_N - f0, axis=1), bit for bit
    return percentile_in_place(dev, 98) if dev.size else 0.0  # np.percentile(dev, 98, overwrite_input=True)


def _runs(flags: Sequence[bool]) -> list[tuple[int, int, bool]]:
    """(first, last, flag) of each run of equal flags."""
    runs: list[tuple[int, int, bool]] = []
    for i, f in enumerate(flags):
        if runs and runs[-1][2] == f:
            runs[-1] = (runs[-1][0], i, f)
        else:
            runs.append((i, i, f))
    return runs


def _run_range(segments: Sequence[SampleRange], run: tuple[int, int, bool] | None) -> tuple[int, int] | None:
    """(first, last) sample of a run of segments (None: no run), all ``_side`` reads of it."""
    return None if run is None else (segments[run[0]].k_start, segments[run[1]].k_end)


def _level(dev: NDArray[np.float64], sigma_n: float, floor_N: float, prm: PhaseParams) -> tuple[float, float]:
    """(median, tolerance) of a free phase's normal force: edge_sigmas sigma or edge_spread MADs,
    at least floor_N (level_spread times the free level's variation)."""
    med, mad = median_mad(dev)  # median(dev), median(|dev - med|)
    mad *= 1.4826
    return med, max(prm.edge_sigmas * sigma_n, prm.edge_spread * mad, floor_N)


def _side(
    f_N: NDArray[np.float64],
    segments: Sequence[SampleRange],
    run: tuple[int, int, bool] | None,
    free_index: int,
    prm: PhaseParams,
    period_s: float,
    is_before: bool,
) -> tuple[int, int, NDArray[np.float64], bool]:
    """(first, last) sample of the free run beside a contact and the force samples that give its
    level: the run without level_skip_s next to the contact; without a run on that side, the
    log up to (from) the contact and the free-level segment's samples."""
    if run is None:
        base = segments[free_index]
        ref = f_N[base.k_start : base.k_end + 1]
        return (0, 0, ref, False) if is_before else (f_N.shape[0] - 1, f_N.shape[0] - 1, ref, False)
    a, b = segments[run[0]].k_start, segments[run[1]].k_end
    skip = max(0, round(prm.level_skip_s / period_s))
    if b - a <= 2 * skip:
        return a, b, f_N[a : b + 1], True
    return a, b, (f_N[a : b + 1 - skip] if is_before else f_N[a + skip : b + 1]), True


def _edges(
    f_N: NDArray[np.float64],
    period_s: float,
    lo: int,
    hi: int,
    before: tuple[int, int, NDArray[np.float64], bool],
    after: tuple[int, int, NDArray[np.float64], bool],
    n: NDArray[np.float64],
    f0: NDArray[np.float64],
    sigma_n: float,
    crit_N: float,
    floor_N: float,
    prm: PhaseParams,
) -> tuple[int, int]:
    """Onset and release (first and last contact sample) of a contact spanning the segments'
    samples lo .. hi: from the first (last) sample whose normal force exceeds the free level by
    crit_N, back (on) to the last (first) sample within the level's tolerance. ``before`` and
    ``after``: (first, last) sample the search may reach, and the samples whose normal force is
    the free level there (the neighbouring free phase, or the free-level segment where the
    contact has none on that side); the search reaches at most edge_window_s past lo (hi)."""
    win = max(1, round(prm.edge_window_s / period_s))
    skip = max(0, round(prm.level_skip_s / period_s))
    local = round(prm.local_level_s / period_s)
    w0 = max(0, lo - win)  # the normal force of lo - win .. hi + win only (dev[k - w0] is sample k's)
    dev = (f_N[w0 : hi + win + 1] - f0) @ n
    a, _, ref, own = before
    med, tol = _level((ref - f0) @ n, sigma_n, floor_N, prm)
    start = max(a, lo - win)
    i = first_above(dev, start - w0, hi + 1 - w0, med, crit_N)  # flatnonzero(dev[..] - med > crit_N)[0]
    k1 = start + i if i >= 0 else lo
    if not own and local > 0 and k1 - skip - start >= 2:  # where the force comes up from, just before
        med, tol = _level(dev[max(start, k1 - skip - local) - w0 : k1 - skip - w0], sigma_n, floor_N, prm)
    i = last_within(dev, start - w0, k1 - w0, med, tol)  # flatnonzero(dev[..] - med <= tol)[-1]
    onset = start + i + 1 if i >= 0 else start
    _, b, ref, own = after
    med, tol = _level((ref - f0) @ n, sigma_n, floor_N, prm)
    stop = min(b, hi + win)
    i = last_above(dev, lo - w0, stop + 1 - w0, med, crit_N)
    k2 = lo + i if i >= 0 else hi
    if not own and local > 0 and stop - (k2 + skip) >= 2:  # where the force comes down to, just after
        after_k2 = dev[k2 + skip + 1 - w0 : min(stop, k2 + skip + local) + 1 - w0]
        med, tol = _level(after_k2, sigma_n, floor_N, prm)
    i = first_within(dev, k2 + 1 - w0, stop + 1 - w0, med, tol)
    release = k2 + i if i >= 0 else stop
    return onset, max(onset, release)


def _split_lifts(
    dev: NDArray[np.float64], on: int, off: int, tol: float, min_len: int, level: float = 0.0
) -> list[tuple[int, int]]:
    """on .. off cut where the normal force above the free level ``dev - level`` stays within
    ``tol`` for at least ``min_len`` samples (the tool lifted off between two contacts that no
    segment boundary separates); the pieces, each trimmed to its first and last sample beyond tol."""
    runs = quiet_runs(dev[on : off + 1], level, tol, min_len)  # dev - level <= tol for min_len
    cuts = [(on + int(a), on + int(b)) for a, b in runs.tolist()]
    pieces, k = [], on
    for a, b in cuts:
        if a > k:
            pieces.append((k, a - 1))
        k = b + 1
    if k <= off:
        pieces.append((k, off))
    return pieces or [(on, off)]


def _contact_pieces(
    f_N: NDArray[np.float64],
    period_s: float,
    segments: Sequence[SampleRange],
    i0: int,
    i1: int,
    sides: tuple[tuple[int, int, NDArray[np.float64], bool], tuple[int, int, NDArray[np.float64], bool]],
    f0: NDArray[np.float64],
    free_index: int,
    noise: NDArray[np.float64],
    floor_N: float,
    prm: PhaseParams,
) -> list[tuple[int, int]]:
    """(onset, release) of the contact(s) of the run of contact segments i0 .. i1: its edges
    refined (``_edges``), then cut where the normal force rests at the free level (within its
    tolerance, or lift_share of the contact's mean normal force) for min_lift_s."""
    lo, hi = segments[i0].k_start, segments[i1].k_end
    seg_f = f_N[lo : hi + 1] - f0
    n = _unit(np.mean(seg_f, axis=0))
    if n is None:
        return []
    sigma_n = float(np.sqrt(np.sum((n * noise) ** 2)))
    mean_n = float(np.mean(seg_f @ n))
    crit = max(prm.edge_sigmas * sigma_n, 0.5 * mean_n)
    on, off = _edges(f_N, period_s, lo, hi, sides[0], sides[1], n, f0, sigma_n, crit, floor_N, prm)
    base = segments[free_index]
    med, tol = _level((f_N[base.k_start : base.k_end + 1] - f0) @ n, sigma_n, floor_N, prm)
    min_len = max(1, round(prm.min_lift_s / period_s))
    dev = (f_N[on : off + 1] - f0) @ n  # on .. off only; less med in _split_lifts
    lifts = _split_lifts(dev, 0, off - on, max(tol, prm.lift_share * mean_n), min_len, level=med)
    return [(on + a, on + b) for a, b in lifts]


def _kept_contact_pieces(
    memo: ForceMemo,
    period_s: float,
    segments: Sequence[SampleRange],
    run: tuple[int, int],
    beside: tuple[tuple[int, int, bool] | None, tuple[int, int, bool] | None],
    f0: NDArray[np.float64],
    free_index: int,
    noise: NDArray[np.float64],
    floor: float,
    prm: PhaseParams,
) -> list[tuple[int, int]]:
    """``_contact_pieces`` of the run of contact segments run[0] .. run[1] with the runs beside it,
    kept in the memo by all it reads (``ForceMemo.contacts``)."""
    i0, i1 = run
    base = segments[free_index]
    key = (segments[i0].k_start, segments[i1].k_end, _run_range(segments, beside[0]),
           _run_range(segments, beside[1]), base.k_start, base.k_end, f0.tobytes(), floor,
           period_s, noise.tobytes(), prm)  # fmt: skip
    found = memo.contacts.get(key)
    if found is None:
        f_N = memo.f_N
        sides = (_side(f_N, segments, beside[0], free_index, prm, period_s, True),
                 _side(f_N, segments, beside[1], free_index, prm, period_s, False))  # fmt: skip
        found = _contact_pieces(f_N, period_s, segments, i0, i1, sides, f0, free_index, noise, floor, prm)
        memo.contacts[key] = found
    return found


def contact_pieces(
    time_s: NDArray[np.float64],
    f_N: NDArray[np.float64],
    segments: Sequence[SampleRange],
    force_noise_N: NDArray[np.float64],
    params: PhaseParams | None = None,
    *,
    memo: ForceMemo | None = None,
) -> tuple[list[tuple[int, int, bool]], NDArray[np.float64]]:
    """The phases' sample ranges (first, last, is contact), tiling 0 .. N-1, and the free level
    f0 (3,): what find_phases describes, without the description (segment/phase_cuts.py needs
    only the edges). Arguments as find_phases'; ``memo``: a ForceMemo of this f_N to keep the
    medians in (of the segments' sample ranges, the only thing read from them)."""
    prm = params or PhaseParams()
    memo = ForceMemo.of(f_N, memo)
    n_samples = f_N.shape[0]
    if n_samples == 0 or not segments:
        return [], np.zeros(3)
    period_s = float((time_s[-1] - time_s[0]) / max(1, n_samples - 1)) or 1.0
    noise = np.nan_to_num(np.asarray(force_noise_N, dtype=np.float64))
    free_index = int(np.argmin([memo.median_norm(s.k_start, s.k_end) for s in segments]))  # _free_level
    f0 = memo.median(segments[free_index].k_start, segments[free_index].k_end)
    stand, limit = _segment_standoff(memo, segments, f0, free_index, noise, prm)
    contact = [d > t for d, t in zip(stand, limit, strict=True)]
    skip = max(0, round(prm.level_skip_s / period_s))
    floor = prm.level_spread * _free_variation(memo, segments, contact, f0, skip)
    if floor > 0.0:  # the free level known no better than it varies: classify again against it
        contact = [d > max(t, floor) for d, t in zip(stand, limit, strict=True)]
    runs = _runs(contact)
    # contact spans (sample ranges) with their refined edges
    spans: list[tuple[int, int, int, int]] = []  # (onset, release, first seg, last seg)
    for r, (i0, i1, is_c) in enumerate(runs):
        if not is_c:
            continue
        before = runs[r - 1] if r > 0 else None
        after = runs[r + 1] if r + 1 < len(runs) else None
        found = _kept_contact_pieces(memo, period_s, segments, (i0, i1), (before, after), f0, free_index,
                                     noise, floor, prm)  # fmt: skip
        for a, b in found:
            if spans and a <= spans[-1][1] + 1:  # refined edges met: one contact
                spans[-1] = (spans[-1][0], max(b, spans[-1][1]), spans[-1][2], i1)
            else:
                spans.append((a, b, i0, i1))
    # tile: free gaps between contacts
    pieces: list[tuple[int, int, bool]] = []
    k = 0
    for on, off, _, _ in spans:
        if on > k:
            pieces.append((k, on - 1, False))
        pieces.append((on, off, True))
        k = off + 1
    if k <= n_samples - 1:
        pieces.append((k, n_samples - 1, False))
    return pieces, f0.copy()  # the memo's median is read-only


def find_phases(
    time_s: NDArray[np.float64],
    f_N: NDArray[np.float64],
    segments: Sequence[Segment],
    force_noise_N: NDArray[np.float64],
    *,
    kv: float,
    a_param: float,
    params: PhaseParams | None = None,
) -> tuple[Phase, ...]:
    """The log's phases in time order, tiling samples 0 .. N-1: free, then contact, ... .

    time_s (N,), f_N (N, 3) the force applied by the tip, segments the final segment table,
    force_noise_N (3,) the log's per-axis noise (NaN taken as 0).
    """
    prm = params or PhaseParams()
    pieces, f0 = contact_pieces(time_s, f_N, segments, force_noise_N, prm)
    if not pieces:
        return ()
    contact_f = [f_N[a : b + 1] - f0 for a, b, c in pieces if c]
    overall = _unit(np.mean(np.concatenate(contact_f), axis=0)) if contact_f else None
    near = _Near(segments)
    return tuple(
        _phase(i, a, b, c, time_s, f_N, f0, near.around(a, b), overall, kv, a_param, prm)
        for i, (a, b, c) in enumerate(pieces)
    )


class _Near:
    """The segments that may share samples with a .. b, in order: those overlapping it and any of
    no samples (which _phase's 25% rule keeps too); found at once for a long log's thousands."""

    def __init__(self, segments: Sequence[Segment]) -> None:
        self._segments = segments
        self._start = np.array([s.k_start for s in segments], dtype=np.int64)
        self._end = np.array([s.k_end for s in segments], dtype=np.int64)
        self._empty = np.array([s.n_samples <= 0 for s in segments], dtype=np.bool_)

    def around(self, a: int, b: int) -> list[Segment]:
        keep = ((self._end >= a) & (self._start <= b)) | self._empty
        return [self._segments[int(i)] for i in np.flatnonzero(keep)]


def _overlap(s: Segment, a: int, b: int) -> int:
    """Samples segment ``s`` shares with a .. b."""
    return max(0, min(s.k_end, b) - max(s.k_start, a) + 1)


def _phase(
    index: int,
    a: int,
    b: int,
    is_contact: bool,
    time_s: NDArray[np.float64],
    f_N: NDArray[np.float64],
    f0: NDArray[np.float64],
    segments: Sequence[Segment],
    overall: NDArray[np.float64] | None,
    kv: float,
    a_param: float,
    prm: PhaseParams,
) -> Phase:
    inside = [s for s in segments if _overlap(s, a, b) >= 0.25 * min(s.n_samples, b - a + 1)]
    rel = f_N[a : b + 1] - f0
    n = _unit(np.mean(rel, axis=0)) if is_contact else overall
    if n is None:
        n = overall if overall is not None else np.zeros(3)
    mean_n = float(np.mean(rel @ n))
    kind = "free"
    k_n = band_n = k_env = band_env = math.nan
    source = ""
    pieces: list[tuple[str, float, float]] = []
    if is_contact and np.any(n):
        share: dict[str, int] = {}
        best: dict[str, tuple[float, float, float, str]] = {}  # kind -> (relative band, k, band, label)
        for s in inside:  # each along its own contact normal: the direction of its mean force
            n_s = _unit(np.mean(f_N[s.k_start : s.k_end + 1] - f0, axis=0))
            sk, k, band = _seg_kind(s, n if n_s is None else n_s, a_param, kv)
            lo, hi = max(s.k_start, a), min(s.k_end, b)
            if pieces and pieces[-1][0] == sk:
                pieces[-1] = (sk, pieces[-1][1], float(time_s[hi]))
            else:
                pieces.append((sk, float(time_s[lo]), float(time_s[hi])))
            if sk in {"soft", "rigid"}:
                share[sk] = share.get(sk, 0) + _overlap(s, a, b)
                if band / abs(k) < best.get(sk, (math.inf,))[0]:
                    best[sk] = (band / abs(k), k, band, s.label)
        if pieces:  # tile the phase: its edges were refined past its segments' boundaries
            pieces[0] = (pieces[0][0], float(time_s[a]), pieces[0][2])
            pieces[-1] = (pieces[-1][0], pieces[-1][1], float(time_s[b]))
        total = sum(share.values())
        kinds = [kk for kk, v in share.items() if v >= prm.kind_share * total]
        kind = "mixed" if len(kinds) > 1 else (kinds[0] if kinds else "unknown")
        # the environment's own stiffness: of the most certain soft segment, where there is one
        pick = best.get("soft") if "soft" in kinds else best.get(kind)
        if pick is not None:
            _, k_n, band_n, source = pick
            k_env, band_env = apparent_to_env(k_n, band_n, kv)
            if stiffness_kind(k_n, band_n, kv) == "rigid":
                k_env, band_env = math.inf, math.inf
    return Phase(
        index=index,
        kind=kind,
        k_start=a,
        k_end=b,
        t_start_s=float(time_s[a]),
        t_end_s=float(time_s[b]),
        segments=tuple(s.label for s in inside),
        mean_normal_force_N=mean_n,
        normal=(float(n[0]), float(n[1]), float(n[2])),
        k_normal_N_per_m=k_n,
        k_normal_band_N_per_m=band_n,
        k_env_N_per_m=k_env,
        k_env_band_N_per_m=band_env,
        k_env_segment=source,
        pieces=tuple(pieces),
    )
