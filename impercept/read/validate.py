"""Checks on every stream of every format before streams are merged: values finite and
physically possible, messages in header-stamp order.

- A value that is NaN or infinite is refused, naming the file, the topic (or column), the
  message (or line) and the component.
- A magnitude beyond what any robot this tool is for can produce (:class:`Limits`, per unit; the
  config's ``[limits]`` table changes them) is refused the same way: such a number is a decoding
  or logging fault (``1e308``, an uninitialised field), never a measurement.
- Order: a stream is taken in header-stamp order. Messages whose receipt order disagrees with
  their stamps (common in real bags: several publishers, buffering) are sorted by stamp, with a
  warning giving the count. A stamp far out of place (more than ``Limits.out_of_place_periods``
  periods from both its receipt-order neighbours, and out of order with one of them: a corrupted
  stamp) and a repeated stamp are refused, saying which ("goes back 2.9 s", "repeats").

The period used for "far" is the median interval between consecutive stamps once sorted. The
first and last samples have one neighbour; the one beyond it stands in for the missing one.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from impercept.errors import InputError, ParameterError
from impercept.notes import Note
from impercept.records import Streams

__all__ = ["Limits", "check_streams", "check_values", "stamp_order"]


@dataclasses.dataclass(frozen=True)
class Limits:
    """The largest magnitude accepted per unit, and how far a stamp may be out of place.

    Config::

        [limits]
        force_N = 1e5        # |force| [N]: 10 t-force; a 6-axis sensor of a hand-guided arm reads < 1e3
        position_m = 1e3     # |position| [m] in the base frame: a robot's workspace is metres
        angle_rad = 1e4      # |joint angle| [rad]: 1600 turns, for joints that wind up
        counts = 1e12        # |encoder counts|: 15 million turns at 64000 counts per turn
        time_s = 1e10        # |time| [s] of a CSV time column: 317 years (epoch seconds pass)
        out_of_place_periods = 3.5   # a stamp this many periods from both neighbours is corrupt

    The magnitudes are far beyond any real reading and far below where arithmetic on them
    overflows (about 1e154 once squared), so what passes is a number the estimator can use.
    """

    force_N: float = 1e5
    position_m: float = 1e3
    angle_rad: float = 1e4
    counts: float = 1e12
    time_s: float = 1e10
    out_of_place_periods: float = 3.5

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if isinstance(value, bool) or not isinstance(value, int | float) or not value > 0:
                raise ParameterError(f"config [limits] {f.name} = {value!r}: a positive number")
            if not math.isfinite(value) or value > 1e150:
                raise ParameterError(
                    f"config [limits] {f.name} = {value!r}: at most 1e150 (larger values overflow "
                    "once squared)"
                )

    @classmethod
    def from_config(cls, config: Mapping[str, Any]) -> Limits:
        """The config's ``[limits]`` table over the defaults; unknown keys refused."""
        table = config.get("limits", {})
        if not isinstance(table, Mapping):
            raise ParameterError("config [limits]: a table of NAME = number, such as force_N = 1e5")
        known = [f.name for f in dataclasses.fields(cls)]
        for key in table:
            if key not in known:
                raise ParameterError(f"config [limits]: unknown key {key!r}; keys are {', '.join(known)}")
        return cls(**{k: (float(v) if isinstance(v, int) and not isinstance(v, bool) else v)
                      for k, v in table.items()})  # fmt: skip

    def of_unit(self, unit: str) -> tuple[float, str, str]:
        """(limit, config key, what) for a unit: "N", "m", "rad", "counts" or "s"."""
        return {
            "N": (self.force_N, "force_N", "force"),
            "m": (self.position_m, "position_m", "position"),
            "rad": (self.angle_rad, "angle_rad", "joint angle"),
            "counts": (self.counts, "counts", "encoder count"),
            "s": (self.time_s, "time_s", "time"),
        }[unit]


def check_values(
    where: str,
    stream: str,
    values: NDArray[np.float64],
    names: Sequence[str],
    unit: str,
    limits: Limits,
    *,
    rows: NDArray[np.int64] | None = None,
    row_name: str = "message",
) -> None:
    """Refuse the first sample of ``values`` (N, k) that is not finite or beyond the unit's limit.

    ``where``: the file; ``stream``: the topic ("topic '/ft'"), or "" where ``names`` are the
    file's columns ("column 'fz_N'"); ``names``: a name per column; ``rows``: the message or
    line number of each sample (default 1, 2, ...).
    """
    limit, key, what = limits.of_unit(unit)
    v = values.reshape(values.shape[0], -1)
    if v.size == 0 or (float(v.max()) <= limit and float(v.min()) >= -limit):  # NaN fails both
        return
    ok = (v <= limit) & (v >= -limit)  # False for NaN too; no arithmetic, so no overflow
    bad_rows = np.flatnonzero(~ok.all(axis=1))
    i = int(bad_rows[0])
    c = int(np.flatnonzero(~ok[i])[0])
    value = float(v[i, c])
    row = int(rows[i]) if rows is not None else i + 1
    name = names[c]
    place = f"{where}: {stream}, {row_name} {row}, {name}" if stream else f"{where}: {name}, {row_name} {row}"
    count = f"{len(bad_rows)} such {row_name}{'s' if len(bad_rows) > 1 else ''}"
    if not math.isfinite(value):
        raise InputError(
            f"{place}: {value} is not a finite number ({count}); "
            "drop or fill such samples before analysis"
        )
    raise InputError(
        f"{place}: {value:.6g} {unit} is beyond any physically possible {what} "
        f"(the limit: |{what}| <= {limit:g} {unit}; {count}): a logging or decoding fault; "
        "fix or drop those samples, "
        f"or raise [limits] {key} in the config if it is real"
    )


def check_streams(streams: Streams, limits: Limits) -> None:
    """check_values on each quantity of a reader's Streams (time, position or joints, force),
    naming the file's own columns where the reader lists them (details["columns"])."""
    cols = streams.details.get("columns")
    q_names = {"counts": ["enc1", "enc2", "enc3"], "rad": ["q1_rad", "q2_rad", "q3_rad"]}
    if isinstance(cols, list | tuple) and len(cols) == 7:
        names = [f"column {str(c)!r}" for c in cols]
    else:
        names = ["time_s", *q_names.get(streams.q_unit, ["x_m", "y_m", "z_m"]), "fx_N", "fy_N", "fz_N"]
    src, rows, row_name = str(streams.source), streams.rows, streams.row_name
    pos, pos_unit = (streams.q, streams.q_unit or "rad") if streams.q is not None else (streams.p_r_m, "m")
    for values, unit, at in ((streams.time_s, "s", 0), (pos, pos_unit, 1), (streams.f_N, "N", 4)):
        width = 1 if at == 0 else 3
        check_values(src, "", values, names[at : at + width], unit, limits, rows=rows, row_name=row_name)


def stamp_order(
    where: str,
    stream: str,
    stamps: NDArray[np.int64] | NDArray[np.float64],
    limits: Limits,
    *,
    per_s: float = 1e9,
    rows: NDArray[np.int64] | None = None,
    row_name: str = "message",
) -> tuple[NDArray[np.int64] | None, Note | None]:
    """How to put one stream's samples, given in receipt order, in stamp order: (None, None)
    when they are in order already (as nearly always); else the sorting permutation and a
    warning giving the count. A stamp far out of place or a repeated stamp is refused
    (InputError naming the message or line: ``rows``, default 1-based receipt order).

    ``where``: the file; ``stream``: "topic '/ft'" or "column 'time_s'"; ``per_s``: stamp units
    per second (1e9: ns; 1: s).
    """
    n = int(stamps.shape[0])
    d = np.diff(stamps)
    if n < 2 or bool((d > 0).all()):
        return None, None
    order = np.argsort(stamps, kind="stable")
    ds = np.diff(stamps[order])
    rising = ds[ds > 0]
    period = float(np.median(rising)) if rising.size else 0.0
    gap = np.abs(d.astype(np.float64))

    def row(i: int) -> int:
        return int(rows[i]) if rows is not None else i + 1

    place = f"{where}: {stream}, {row_name}"
    beside = "received beside" if row_name == "message" else "beside"
    if period > 0:
        far = limits.out_of_place_periods * period
        # the first and last samples have one neighbour: the next one over stands in for the other
        ends = np.full(2, np.inf)
        if n > 2:
            ends = np.abs(np.array([stamps[0] - stamps[2], stamps[-1] - stamps[-3]], dtype=np.float64))
        far_prev = np.concatenate((ends[:1], gap)) > far  # sample i from sample i - 1
        far_next = np.concatenate((gap, ends[1:])) > far  # sample i from sample i + 1
        back = np.concatenate(([False], d < 0))  # stamped before the one received before it
        ahead = np.concatenate((d < 0, [False]))  # stamped after the one received after it
        corrupt = np.flatnonzero(far_prev & far_next & (back | ahead))
        if corrupt.size:
            i = int(corrupt[0])
            off = gap[i - 1] if back[i] else gap[i]
            how = (
                f"goes back {off / per_s:.3g} s from {row_name} {row(i - 1)}"
                if back[i]
                else f"is {off / per_s:.3g} s ahead of {row_name} {row(i + 1)}"
            )
            many = f"; {corrupt.size} such {row_name}s" if corrupt.size > 1 else ""
            raise InputError(
                f"{place} {row(i)}: time stamp {how} ({off / period:.0f} periods of "
                f"{period / per_s:.6g} s), far from both {row_name}s {beside} it: a corrupted "
                f"stamp{many}; fix or drop it"
            )
    same = np.flatnonzero(ds == 0)
    if same.size:
        j = int(same[0])
        first, second = sorted((int(order[j]), int(order[j + 1])))
        many = f"; {same.size} repeats in all" if same.size > 1 else ""
        raise InputError(
            f"{place} {row(second)}: time stamp repeats (the same as {row_name} {row(first)}, "
            f"{stamps[order[j]] / per_s:.9g} s{many}): two samples cannot be measured at one "
            "instant; drop the duplicates"
        )
    late = int(np.count_nonzero(stamps[1:] < np.maximum.accumulate(stamps)[:-1]))
    note = Note(
        "stamps-reordered",
        f"{where}: {stream}: {late} of {n} {row_name}s arrived after a later-stamped one; "
        "taken in stamp order",
        where=stream,
    )
    return order, note
