"""CSV logs with INTERFACE.md's column names: time_s, x_m..z_m, fx_N..fz_N (any order, any case)."""

from __future__ import annotations

import csv
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from impercept.errors import InputError
from impercept.read.base import register_reader
from impercept.read.records import Streams

__all__ = ["CsvReader"]

TIME_NAMES = ("time_s", "t")
POSITION_NAMES = ("x_m", "y_m", "z_m")
FORCE_NAMES = ("fx_n", "fy_n", "fz_n")
JOINT_NAMES = (("enc1", "enc2", "enc3"), ("q1_rad", "q2_rad", "q3_rad"))


class CsvReader:
    """Cartesian CSV logs (encoder and joint-angle columns need the kinematics stage)."""

    name = "csv"

    def can_read(self, path: Path) -> bool:
        return path.is_file() and path.suffix.lower() in {".csv", ".txt", ".tsv"}

    def read(self, path: Path, config: Mapping[str, Any]) -> Streams:  # noqa: ARG002
        try:
            text = path.read_text(encoding="utf-8-sig")
        except UnicodeDecodeError as exc:
            raise InputError(f"{path}: not a text CSV file (byte {exc.start} is not UTF-8)") from None
        except OSError as exc:
            raise InputError(f"{path}: cannot read: {exc.strerror}") from None
        lines = text.splitlines()
        if not lines or not lines[0].strip():
            raise InputError(
                f"{path}: empty file; expected a header line such as time_s,x_m,y_m,z_m,fx_N,fy_N,fz_N"
            )
        header = [h.strip() for h in next(csv.reader([lines[0]]))]
        cols, q_unit = self._columns(path, header)
        data, line_no = _parse_numbers(path, lines, header, cols)
        t = data[:, 0]
        back = np.flatnonzero(np.diff(t) <= 0)
        if back.size:
            i = int(back[0])
            verb = "repeats" if t[i + 1] == t[i] else "goes backwards"
            raise InputError(
                f"{path}: column {header[cols[0]]!r}, line {line_no[i + 1]}: time {verb} "
                f"({t[i + 1]!r} s after {t[i]!r} s on line {line_no[i]}); sort the log by time"
            )
        joints = data[:, 1:4] if q_unit else None
        return Streams(
            source=path,
            time_s=t,
            p_r_m=np.full_like(data[:, 1:4], np.nan) if q_unit else data[:, 1:4],
            f_N=data[:, 4:7],
            rows=line_no,
            row_name="line",
            details={"reader": self.name, "columns": [header[c] for c in cols]},
            q=joints,
            q_unit=q_unit,
        )

    @staticmethod
    def _columns(path: Path, header: Sequence[str]) -> tuple[list[int], str]:
        """Column indices of time, position (Cartesian, counts or radians) and force, and the
        joint unit ("" for Cartesian)."""
        lower = [h.lower() for h in header]

        def find(names: Sequence[str], what: str) -> list[int]:
            missing = [n for n in names if n not in lower]
            if missing:
                found = ", ".join(header) or "(none)"
                raise InputError(
                    f"{path}: missing {what} column {missing[0]!r} (expected {', '.join(names)}; "
                    f"found {found})"
                )
            return [lower.index(n) for n in names]

        time_col = next((lower.index(n) for n in TIME_NAMES if n in lower), None)
        if time_col is None:
            raise InputError(f"{path}: missing time column 'time_s' (or 't'); found {', '.join(header)}")
        force = find(FORCE_NAMES, "force")
        if all(n in lower for n in POSITION_NAMES):
            return [time_col, *find(POSITION_NAMES, "position"), *force], ""
        for names, unit in zip(JOINT_NAMES, ("counts", "rad"), strict=True):
            if all(n in lower for n in names):
                return [time_col, *find(names, "joint"), *force], unit
        found = ", ".join(header)
        raise InputError(
            f"{path}: no position columns: expected x_m,y_m,z_m (base frame), enc1,enc2,enc3 (encoder "
            f"counts) or q1_rad,q2_rad,q3_rad; found {found}"
        )


def _parse_numbers(
    path: Path, lines: Sequence[str], header: Sequence[str], cols: Sequence[int]
) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """Numbers of the chosen columns (N, 7) and the file line of each row (N,).

    numpy's parser does the work; when it objects, a plain pass finds the line and column.
    """
    body = lines[1:]
    try:
        data = np.loadtxt(body, delimiter=",", usecols=cols, ndmin=2, dtype=np.float64, comments=None)
    except ValueError:
        data = None
    if data is not None and data.shape[0] == len(body) and data.shape[0] > 0 and np.isfinite(data).all():
        return data, np.arange(2, len(body) + 2, dtype=np.int64)
    return _parse_slowly(path, lines, header, cols)


def _parse_slowly(
    path: Path, lines: Sequence[str], header: Sequence[str], cols: Sequence[int]
) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    rows: list[list[float]] = []
    line_no: list[int] = []
    width = len(header)
    need = max(cols) + 1
    for no, fields in enumerate(csv.reader(lines[1:]), start=2):
        if not fields or all(not f.strip() for f in fields):
            continue
        if len(fields) < need:
            raise InputError(
                f"{path}: line {no} has {len(fields)} fields, the header has {width}; "
                f"column {header[max(cols)]!r} is missing there"
            )
        row = []
        for c in cols:
            raw = fields[c].strip()
            try:
                value = float(raw)
            except ValueError:
                raise InputError(
                    f"{path}: column {header[c]!r}, line {no}: {raw!r} is not a number"
                ) from None
            if not math.isfinite(value):
                raise InputError(
                    f"{path}: column {header[c]!r}, line {no}: {raw!r} is not a finite number; "
                    "drop or fill such samples before analysis"
                )
            row.append(value)
        rows.append(row)
        line_no.append(no)
    if not rows:
        raise InputError(f"{path}: header only, no samples")
    return np.asarray(rows, dtype=np.float64), np.asarray(line_no, dtype=np.int64)


register_reader(CsvReader())
