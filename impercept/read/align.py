"""Two streams at their own rates onto one time axis, before the uniform resampling."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from impercept.errors import InputError
from impercept.notes import Note, with_warnings
from impercept.read.records import Streams
from impercept.read.validate import Limits, check_values, stamp_order

__all__ = ["StampedData", "align_streams", "streams_from_topics"]

StampedData = tuple[Sequence[int] | NDArray[np.int64], Sequence[Sequence[float]] | NDArray[np.float64]]
"""One topic's stamps [ns] and values (x, y, z): lists, or arrays (N,) int64 and (N, 3) float64."""


def align_streams(
    t_p: NDArray[np.float64],
    p: NDArray[np.float64],
    t_f: NDArray[np.float64],
    f: NDArray[np.float64],
    where: str,
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.int64]]:
    """(time, p, f, index) on the times of the faster stream within the span both cover; the
    slower stream is linearly interpolated there. Identical time axes pass through unchanged.
    ``index`` gives, for each sample, its message number in the faster stream."""
    lo, hi = max(t_p[0], t_f[0]), min(t_p[-1], t_f[-1])
    if not hi > lo:
        raise InputError(
            f"{where}: the position stream ({t_p[0]:.6f} to {t_p[-1]:.6f} s) and the force stream "
            f"({t_f[0]:.6f} to {t_f[-1]:.6f} s) do not overlap in time"
        )
    if t_p.shape == t_f.shape and np.array_equal(t_p, t_f):
        return t_p, p, f, np.arange(t_p.shape[0], dtype=np.int64)
    faster_is_force = t_f.shape[0] >= t_p.shape[0]
    t = t_f if faster_is_force else t_p
    keep = np.flatnonzero((t >= lo) & (t <= hi))
    grid = t[keep]
    if faster_is_force:
        p_on = np.column_stack([np.interp(grid, t_p, p[:, a]) for a in range(3)])
        return grid, p_on, f[keep], keep
    f_on = np.column_stack([np.interp(grid, t_f, f[:, a]) for a in range(3)])
    return grid, p[keep], f_on, keep


def streams_from_topics(
    path: Path,
    force_topic: str,
    force: StampedData,
    pos_topic: str,
    pos: StampedData,
    *,
    force_sign: float,
    q_unit: str,
    details: dict[str, Any],
    force_frame: str = "base",
    in_place: bool = False,
    limits: Limits | None = None,
) -> Streams:
    """Streams from two topics' (stamps ns, values) lists or arrays ((N,) int64, (N, 3)), in
    the order received: each checked (validate: values finite and within ``limits``, default
    Limits(); stamps in order, or sorted with a warning, or refused), counted in seconds from
    the first sample (the origin kept in ns), aligned onto one time axis. ``in_place``: the
    force values are an array the caller hands over, scaled by ``force_sign`` where they are
    (no copy of an hour's samples)."""
    limits = limits or Limits()
    pos_unit = q_unit or "m"
    names = {
        force_topic: ("N", ["fx", "fy", "fz"]),
        pos_topic: (pos_unit, {"counts": ["enc1", "enc2", "enc3"], "rad": ["q1", "q2", "q3"]}.get(
            pos_unit, ["x", "y", "z"])),
    }  # fmt: skip
    arrays = {}
    notes: list[Note] = []
    for topic, (stamps, values) in ((force_topic, force), (pos_topic, pos)):
        if len(values) < 2:
            raise InputError(f"{path}: topic {topic!r} has {len(values)} messages; need a stream of them")
        ns = np.asarray(stamps, dtype=np.int64)
        vals = np.asarray(values, dtype=np.float64)
        unit, components = names[topic]
        check_values(str(path), f"topic {topic!r}", vals, components, unit, limits)  # receipt order
        order, note = stamp_order(str(path), f"topic {topic!r}", ns, limits)
        if order is not None:  # in order already, as nearly always: no copies
            ns, vals = ns[order], vals[order]
        notes += [note] if note is not None else []
        arrays[topic] = (ns, vals)
    origin = int(min(arrays[force_topic][0][0], arrays[pos_topic][0][0]))
    times = {}
    for topic, (ns, _vals) in arrays.items():
        t = np.empty(ns.shape[0], dtype=np.float64)
        np.subtract(ns, origin, out=t, casting="unsafe")  # exact in int64, then rounded once
        np.divide(t, 1e9, out=t)  # as (ns - origin) / 1e9: correctly rounded, unlike * 1e-9
        dup = np.flatnonzero(t[1:] <= t[:-1])
        if dup.size:
            raise InputError(f"{path}: topic {topic!r}, message {int(dup[0]) + 2}: time stamp repeats")
        times[topic] = t
    f_values = arrays[force_topic][1]
    if in_place and f_values.flags.writeable:
        f_values *= force_sign
    else:
        f_values = force_sign * f_values
    t, p, f, idx = align_streams(
        times[pos_topic], arrays[pos_topic][1], times[force_topic], f_values, str(path)
    )
    return Streams(
        source=path,
        time_s=t,
        p_r_m=np.full_like(p, np.nan) if q_unit else p,
        f_N=f,
        rows=idx + 1,
        row_name="message",
        q=p if q_unit else None,
        q_unit=q_unit,
        force_frame=force_frame,
        details={
            **with_warnings(details, notes),
            "force_sign": force_sign,
            "time_origin_ns": origin,
            "alignment": "slower stream linearly interpolated onto the faster one's times",
        },
    )
