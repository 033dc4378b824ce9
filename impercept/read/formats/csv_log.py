"""CSV logs with INTERFACE.md's column names: time_s, x_m..z_m, fx_N..fz_N (any order, any case)."""

from __future__ import annotations

import csv
import dataclasses
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
from numpy.typing import NDArray
from pyarrow import csv as pa_csv

from impercept.errors import InputError, ParameterError
from impercept.notes import Note, with_warnings
from impercept.read.align import align_streams
from impercept.read.base import StreamInfo
from impercept.read.conventions import force_frame
from impercept.read.validate import Limits, stamp_order
from impercept.records import Streams

__all__ = ["READER", "CsvLayout", "CsvReader"]

TIME_NAMES = ("time_s", "t")
POSITION_NAMES = ("x_m", "y_m", "z_m")
FORCE_NAMES = ("fx_N", "fy_N", "fz_N")
JOINT_NAMES = (("enc1", "enc2", "enc3"), ("q1_rad", "q2_rad", "q3_rad"))


class CsvReader:
    """Cartesian CSV logs (encoder and joint-angle columns need the kinematics stage)."""

    name = "csv"

    def can_read(self, path: Path) -> bool:
        return path.is_file() and path.suffix.lower() in {".csv", ".txt", ".tsv"}

    def check_config(self, config: Mapping[str, Any]) -> None:
        CsvLayout.from_config(config.get("csv", {}))

    def streams(self, path: Path) -> tuple[StreamInfo, ...]:
        lines = path.read_text(encoding="utf-8-sig", errors="replace").splitlines()
        return (StreamInfo("(table)", lines[0] if lines else "", "csv", max(0, len(lines) - 1), None, None),)

    def read(self, path: Path, config: Mapping[str, Any]) -> Streams:
        layout = CsvLayout.from_config(config.get("csv", {}))
        if layout.position_file is not None:
            return self._read_pair(path, layout)
        cut = _ends_cut_off(path)
        quick = _plain_header(path, layout) if not cut else None
        parsed = None
        if quick is not None:
            header_line, body_at = quick
            header = [h.strip() for h in next(csv.reader([header_line], delimiter=layout.delimiter))]
            cols, q_unit = self._columns(path, layout.rename(header), layout)
            parsed = _parse_plain(path, body_at, cols, layout)
        notes = []
        if parsed is None:  # anything unusual: the line-by-line reading, which says what is wrong
            header, cols, q_unit, parsed, dropped = self._read_lines(path, layout, drop_last=cut)
            if dropped:
                notes.append(
                    Note(
                        "cut-off",
                        f"{path}: the last line ({dropped}) has no line end: the file looks cut off "
                        "there, so that line is left out (end the file with a line break if it is whole)",
                        where=f"line {dropped}",
                    )
                )
        data, line_no = parsed
        data = layout.to_si(data, q_unit, copy=False)
        streams = self._streams(path, layout, header, cols, q_unit, data, line_no, Limits.from_config(config))
        return dataclasses.replace(streams, details=with_warnings(streams.details, notes))

    def _read_lines(
        self, path: Path, layout: CsvLayout, *, drop_last: bool = False
    ) -> tuple[list[str], list[int], str, tuple[NDArray[np.float64], NDArray[np.int64]], int]:
        """Header, columns, joint unit, (numbers, line numbers), and the line number of the last
        line when ``drop_last`` left it out (0: none)."""
        try:
            text = path.read_text(encoding="utf-8-sig")
        except UnicodeDecodeError as exc:
            raise InputError(f"{path}: not a text CSV file (byte {exc.start} is not UTF-8)") from None
        except OSError as exc:
            raise InputError(f"{path}: cannot read: {exc.strerror}") from None
        lines = text.splitlines()[layout.header_line - 1 :]
        dropped = 0
        if drop_last and len(lines) > 1:  # a line cut off: what was read up to it
            dropped = layout.header_line + len(lines) - 1
            lines = lines[:-1]
        if not lines or not lines[0].strip():
            raise InputError(
                f"{path}: empty file; expected a header line such as time_s,x_m,y_m,z_m,fx_N,fy_N,fz_N"
                + (f" on line {layout.header_line}" if layout.header_line > 1 else "")
            )
        header = [h.strip() for h in next(csv.reader([lines[0]], delimiter=layout.delimiter))]
        cols, q_unit = self._columns(path, layout.rename(header), layout)
        return header, cols, q_unit, _parse_numbers(path, lines, header, cols, layout), dropped

    def _streams(
        self,
        path: Path,
        layout: CsvLayout,
        header: Sequence[str],
        cols: Sequence[int],
        q_unit: str,
        data: NDArray[np.float64],
        line_no: NDArray[np.int64],
        limits: Limits,
    ) -> Streams:
        # lines in time order, as every format's messages (read.validate): a few out of order
        # sorted with a warning, a time far out of place or repeated refused
        column = f"column {header[cols[0]]!r}"
        order, note = stamp_order(
            str(path), column, data[:, 0], limits, per_s=1.0, rows=line_no, row_name="line"
        )
        if order is not None:
            data, line_no = data[order], line_no[order]
        t = data[:, 0]
        joints = data[:, 1:4] if q_unit else None
        return Streams(
            source=path,
            time_s=t,
            p_r_m=np.full_like(data[:, 1:4], np.nan) if q_unit else data[:, 1:4],
            f_N=data[:, 4:7],
            rows=line_no,
            row_name="line",
            details=with_warnings(
                {"reader": self.name, "columns": [header[c] for c in cols], **layout.describe()},
                [note] if note is not None else [],
            ),
            q=joints,
            q_unit=q_unit,
            force_frame=force_frame(layout.force_frame, joints=bool(q_unit), path=path, table="csv"),
        )

    def _read_pair(self, force_path: Path, layout: CsvLayout) -> Streams:
        """A force file and a position file (``[csv] position_file``), each with its own times,
        on one time axis: the faster one's times within the span both cover, the slower one
        interpolated linearly there (align_streams, as for two topics of a bag)."""
        assert layout.position_file is not None
        pose_path = Path(layout.position_file).expanduser()
        if not pose_path.is_absolute():
            pose_path = force_path.parent / pose_path
        if not pose_path.is_file():
            raise InputError(
                f"{force_path}: config [csv] position_file = {layout.position_file!r}: no file {pose_path}"
            )
        t_f, f, rows_f, cols_f = self._part(force_path, layout, FORCE_NAMES, "force", slice(4, 7))
        t_p, p, rows_p, cols_p = self._part(pose_path, layout, POSITION_NAMES, "position", slice(1, 4))
        t, p_on, f_on, idx = align_streams(t_p, p, t_f, f, f"{force_path} and {pose_path}")
        force_is_faster = t_f.shape[0] >= t_p.shape[0]  # align_streams' rule: idx is into that file
        rows = (rows_f if force_is_faster else rows_p)[idx]
        return Streams(
            source=force_path,
            time_s=t,
            p_r_m=p_on,
            f_N=f_on,
            rows=rows,
            row_name=f"line (of {(force_path if force_is_faster else pose_path).name})",
            details={
                "reader": self.name,
                "files": {"force": str(force_path), "position": str(pose_path)},
                "columns": {"force": cols_f, "position": cols_p},
                "alignment": "slower file linearly interpolated onto the faster one's times",
                **layout.describe(),
            },
            force_frame=force_frame(layout.force_frame, joints=False, path=force_path, table="csv"),
        )

    def _part(
        self, path: Path, layout: CsvLayout, names: Sequence[str], what: str, where: slice
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.int64], list[str]]:
        """Times (N,) [s], three columns (N, 3) in SI units, the line numbers and the header
        names used, of one file of a pair."""
        try:
            text = path.read_text(encoding="utf-8-sig")
        except UnicodeDecodeError as exc:
            raise InputError(f"{path}: not a text CSV file (byte {exc.start} is not UTF-8)") from None
        lines = text.splitlines()[layout.header_line - 1 :]
        if not lines or not lines[0].strip():
            raise InputError(f"{path}: empty file; expected a header line such as time_s,{','.join(names)}")
        header = [h.strip() for h in next(csv.reader([lines[0]], delimiter=layout.delimiter))]
        lower = [h.lower() for h in layout.rename(header)]
        found = ", ".join(header) or "(none)"
        hint = _delimiter_hint(header, layout)
        time_col = next((lower.index(n) for n in TIME_NAMES if n in lower), None)
        if time_col is None:
            fix = hint or _rename_hint("time_s")
            raise InputError(f"{path}: missing time column 'time_s' (or 't'); found {found}{fix}")
        missing = [n for n in names if n.lower() not in lower]
        if missing:
            raise InputError(
                f"{path}: missing {what} column {missing[0]!r} (expected {', '.join(names)}; found {found})"
                f"{hint or _rename_hint(missing[0])}"
            )
        three = [lower.index(n.lower()) for n in names]
        cols = [time_col, *three, *three]  # to_si's (time, position, force) layout; one half is used
        data, line_no = _parse_numbers(path, lines, header, cols, layout)
        data = layout.to_si(data, "", copy=False)
        t = data[:, 0]
        back = np.flatnonzero(t[1:] <= t[:-1])
        if back.size:
            i = int(back[0])
            raise InputError(
                f"{path}: column {header[time_col]!r}, line {line_no[i + 1]}: time "
                f"{'repeats' if t[i + 1] == t[i] else 'goes backwards'} ({float(t[i + 1])!r} s after "
                f"{float(t[i])!r} s on line {line_no[i]}); sort the log by time"
            )
        return t, np.ascontiguousarray(data[:, where]), line_no, [header[c] for c in (time_col, *three)]

    @staticmethod
    def _columns(path: Path, header: Sequence[str], layout: CsvLayout) -> tuple[list[int], str]:
        """Column indices of time, position (Cartesian, counts or radians) and force, and the
        joint unit ("" for Cartesian)."""
        lower = [h.lower() for h in header]
        found = ", ".join(header) or "(none)"
        hint = _delimiter_hint(header, layout)

        def find(names: Sequence[str], what: str) -> list[int]:
            missing = [n for n in names if n.lower() not in lower]
            if missing:
                raise InputError(
                    f"{path}: missing {what} column {missing[0]!r} (expected {', '.join(names)}; "
                    f"found {found}){hint or _rename_hint(missing[0])}"
                )
            return [lower.index(n.lower()) for n in names]

        time_col = next((lower.index(n) for n in TIME_NAMES if n in lower), None)
        if time_col is None:
            fix = hint or _rename_hint("time_s")
            raise InputError(f"{path}: missing time column 'time_s' (or 't'); found {found}{fix}")
        force = find(FORCE_NAMES, "force")
        if all(n.lower() in lower for n in POSITION_NAMES):
            return [time_col, *find(POSITION_NAMES, "position"), *force], ""
        for names, unit in zip(JOINT_NAMES, ("counts", "rad"), strict=True):
            if all(n in lower for n in names):
                return [time_col, *find(names, "joint"), *force], unit
        raise InputError(
            f"{path}: no position columns: expected x_m,y_m,z_m (base frame), enc1,enc2,enc3 (encoder "
            f"counts) or q1_rad,q2_rad,q3_rad; found {found}{hint or _rename_hint('x_m')}"
        )


def _delimiter_hint(header: Sequence[str], layout: CsvLayout) -> str:
    """Where the header is one field holding another usual delimiter: the fix, else ""."""
    if len(header) != 1:
        return ""
    for delim, shown in ((";", ";"), ("\t", "\\t"), ("|", "|"), (",", ",")):
        if delim != layout.delimiter and header[0].count(delim) >= 2:
            return f'; the columns look separated by {delim!r}: set [csv] delimiter = "{shown}" in the config'
    return ""


def _rename_hint(ours: str) -> str:
    return f'; if the file names it otherwise, map it with [csv.columns] {ours} = "its name" in the config'


_BLOCK = 1 << 24
"""Bytes pyarrow's CSV reader parses at a time (a block per thread)."""


def _ends_cut_off(path: Path) -> bool:
    """The file's last line holds something but no line end, where earlier lines have one: the
    file was cut off mid-line (its last number may have lost digits)."""
    try:
        with path.open("rb") as fh:
            size = fh.seek(0, 2)
            fh.seek(max(0, size - (1 << 16)))
            tail = fh.read()
    except OSError:
        return False
    if not tail or tail.endswith((b"\n", b"\r")):
        return False
    at = max(tail.rfind(b"\n"), tail.rfind(b"\r"))
    return at >= 0 and bool(tail[at + 1 :].strip())


def _plain_header(path: Path, layout: CsvLayout) -> tuple[str, int] | None:
    """The header line and the byte offset of the first data line, where the lines up to the
    header are plain UTF-8 text ending in newlines; None otherwise (or when unreadable)."""
    try:
        with path.open("rb") as fh:
            lines = [fh.readline() for _ in range(layout.header_line)]
            at = fh.tell()
    except OSError:
        return None
    try:
        texts = [line.decode("utf-8-sig" if i == 0 else "utf-8") for i, line in enumerate(lines)]
    except UnicodeDecodeError:
        return None
    if any(_unusual(line.encode()) for line in texts) or not texts[-1].strip():
        return None
    return texts[-1].rstrip("\r\n"), at


def _unusual(raw: bytes) -> bool:
    """Bytes that str.splitlines breaks lines at (besides \\n and \\r\\n) or that numpy and the
    csv module read differently: then the line-by-line path decides."""
    stripped = raw[:-2] if raw.endswith(b"\r\n") else raw[:-1] if raw.endswith(b"\n") else raw
    return any(
        b in stripped
        for b in (
            b"\r",
            b"\n",
            b"\x0b",
            b"\x0c",
            b"\x1c",
            b"\x1d",
            b"\x1e",
            b"\xc2\x85",
            b"\xe2\x80\xa8",
            b"\xe2\x80\xa9",
        )
    )


def _parse_plain(
    path: Path, body_at: int, cols: Sequence[int], layout: CsvLayout
) -> tuple[NDArray[np.float64], NDArray[np.int64]] | None:
    """(N, 7) numbers of the chosen columns and the line numbers (N,), parsed by pyarrow's CSV
    reader from the file's bytes after the header (``body_at``), in blocks on several threads
    (correctly rounded, as float() and numpy); None where anything needs the careful path (a row
    of another width, an empty line, a field that is not a number, a non-finite number)."""
    names = [f"f{c}" for c in cols]
    try:
        with pa.memory_map(str(path)) as source:
            source.seek(body_at)
            table = pa_csv.read_csv(
                source,
                read_options=pa_csv.ReadOptions(autogenerate_column_names=True, block_size=_BLOCK),
                parse_options=pa_csv.ParseOptions(delimiter=layout.delimiter, ignore_empty_lines=False),
                convert_options=pa_csv.ConvertOptions(
                    include_columns=names,
                    column_types=dict.fromkeys(names, pa.float64()),
                    null_values=[],
                    strings_can_be_null=False,
                    quoted_strings_can_be_null=False,
                ),
            )
    except (pa.ArrowException, OSError):
        return None
    n = table.num_rows
    if n == 0:
        return None
    out = np.empty((n, len(cols)), dtype=np.float64)
    for j, name in enumerate(names):
        column, k = table.column(name), 0
        if column.null_count:
            return None
        for chunk in column.chunks:
            out[k : k + len(chunk), j] = chunk.to_numpy(zero_copy_only=True)
            k += len(chunk)
    if not np.isfinite(out).all():
        return None
    first_line = layout.header_line + 1
    return out, np.arange(first_line, first_line + n, dtype=np.int64)


def _parse_numbers(
    path: Path, lines: Sequence[str], header: Sequence[str], cols: Sequence[int], layout: CsvLayout
) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """Numbers of the chosen columns (N, 7) and the file line of each row (N,).

    numpy's parser does the work; when it objects, a plain pass finds the line and column.
    """
    body = lines[1:]
    if not any(line.strip() for line in body):
        raise InputError(f"{path}: header only, no samples")
    try:
        data = np.loadtxt(
            body, delimiter=layout.delimiter, usecols=cols, ndmin=2, dtype=np.float64, comments=None
        )
    except ValueError:
        data = None
    if data is not None and data.shape[0] == len(body) and data.shape[0] > 0 and np.isfinite(data).all():
        first = layout.header_line + 1
        return data, np.arange(first, first + len(body), dtype=np.int64)
    return _parse_slowly(path, lines, header, cols, layout)


def _parse_slowly(
    path: Path, lines: Sequence[str], header: Sequence[str], cols: Sequence[int], layout: CsvLayout
) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    rows: list[list[float]] = []
    line_no: list[int] = []
    width = len(header)
    need = max(cols) + 1
    for no, fields in enumerate(
        csv.reader(lines[1:], delimiter=layout.delimiter), start=layout.header_line + 1
    ):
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


_TIME_UNITS = {"s": 1.0, "ms": 1e-3, "us": 1e-6, "ns": 1e-9}
_POSITION_UNITS = {"m": 1.0, "mm": 1e-3}
_JOINT_UNITS = {"rad": 1.0, "deg": math.pi / 180.0, "counts": 1.0}
_FORCE_UNITS = {"N": 1.0, "mN": 1e-3}
OUR_COLUMNS = ("time_s", "x_m", "y_m", "z_m", "enc1", "enc2", "enc3", "q1_rad", "q2_rad", "q3_rad",
               "fx_N", "fy_N", "fz_N")  # fmt: skip


@dataclasses.dataclass(frozen=True)
class CsvLayout:
    """Other CSV layouts, from the config's [csv] table::

    [csv]
    delimiter = ";"          # default ","
    header_line = 3          # the line holding the column names (earlier lines are skipped)
    [csv.columns]            # impercept's name = the file's name
    time_s = "stamp"
    fz_N = "Fz"
    [csv.units]              # time: s ms us ns; position: m mm; joints: rad deg counts; force: N mN
    time = "ms"
    position = "mm"
    [csv.scale]              # a factor per column after the units, e.g. a sign
    fz_N = -1

    (and ``force_frame``, as in every reader's table)

    [csv]
    position_file = "pose.csv"  # positions in a second file, with its own time column
    """

    delimiter: str = ","
    header_line: int = 1
    columns: Mapping[str, str] = dataclasses.field(default_factory=dict)
    units: Mapping[str, str] = dataclasses.field(default_factory=dict)
    scale: Mapping[str, float] = dataclasses.field(default_factory=dict)
    force_frame: str | None = None
    """"sensor" (the default with joint columns) or "base"; None: the default."""
    position_file: str | None = None
    """A second CSV holding the positions (time_s, x_m, y_m, z_m, with its own times), beside
    the log (relative to its folder) or anywhere (an absolute path); the log then holds the force
    (time_s, fx_N, fy_N, fz_N). The two are aligned as two topics of a bag are."""

    @classmethod
    def from_config(cls, cfg: Mapping[str, Any]) -> CsvLayout:  # noqa: C901, PLR0912 - one check per key
        known = {"delimiter", "header_line", "columns", "units", "scale", "force_frame", "position_file"}
        extra = sorted(set(cfg) - known)
        if extra:
            raise ParameterError(
                f"config [csv]: unknown key {extra[0]!r}; keys are {', '.join(sorted(known))}"
            )
        delim = str(cfg.get("delimiter", ","))
        if delim == "\\t":
            delim = "\t"
        if len(delim) != 1:
            raise ParameterError(f'config [csv] delimiter = {delim!r}: one character, such as "," or ";"')
        line = cfg.get("header_line", 1)
        if not isinstance(line, int) or line < 1:
            raise ParameterError(f"config [csv] header_line = {line!r}: a line number from 1")
        cols = dict(cfg.get("columns", {}))
        for ours in cols:
            if ours not in OUR_COLUMNS:
                raise ParameterError(f"config [csv.columns]: {ours!r} is not one of {', '.join(OUR_COLUMNS)}")
        units = dict(cfg.get("units", {}))
        tables = {
            "time": _TIME_UNITS,
            "position": _POSITION_UNITS,
            "joints": _JOINT_UNITS,
            "force": _FORCE_UNITS,
        }
        for what, unit in units.items():
            if what not in tables:
                raise ParameterError(
                    f"config [csv.units]: unknown key {what!r}; the keys are kinds of column "
                    f'({", ".join(tables)}), such as position = "mm"'
                )
            if unit not in tables[what]:
                choices = "; ".join(f"{k}: {' '.join(v)}" for k, v in tables.items())
                raise ParameterError(f"config [csv.units] {what} = {unit!r}: use {choices}")
        scale = {}
        for ours, factor in dict(cfg.get("scale", {})).items():
            if ours not in OUR_COLUMNS or isinstance(factor, bool) or not isinstance(factor, int | float):
                raise ParameterError(
                    f"config [csv.scale] {ours} = {factor!r}: a number for one of {', '.join(OUR_COLUMNS)}"
                )
            scale[ours] = float(factor)
        frame = cfg.get("force_frame")
        if frame is not None and frame not in ("sensor", "base"):
            raise ParameterError(f'config [csv] force_frame = {frame!r}: use "sensor" or "base"')
        second = cfg.get("position_file")
        if second is not None and (not isinstance(second, str) or not second.strip()):
            raise ParameterError(f'config [csv] position_file = {second!r}: a file name, such as "pose.csv"')
        return cls(delim, line, cols, units, scale, frame, second)

    def rename(self, header: Sequence[str]) -> list[str]:
        """The file's header with its names for impercept's columns replaced by impercept's."""
        theirs = {v.strip().lower(): k for k, v in self.columns.items()}
        return [theirs.get(h.lower(), h) for h in header]

    def to_si(self, data: NDArray[np.float64], q_unit: str, *, copy: bool = True) -> NDArray[np.float64]:
        """(time, 3 positions, 3 forces) (N, 7) in the file's units -> s, m (or rad, counts), N,
        scaled; in place where ``copy`` is False. Factors of 1 are skipped (x * 1.0 is x)."""
        out = data.copy() if copy else data
        pos_unit = _JOINT_UNITS[self.units.get("joints", q_unit)] if q_unit else None
        factors = [
            (slice(0, 1), _TIME_UNITS[self.units.get("time", "s")]),
            (
                slice(1, 4),
                pos_unit if pos_unit is not None else _POSITION_UNITS[self.units.get("position", "m")],
            ),
            (slice(4, 7), _FORCE_UNITS[self.units.get("force", "N")]),
        ]
        for cols, factor in factors:
            if factor != 1.0:
                out[:, cols] *= factor
        names = ["time_s", "x_m", "y_m", "z_m", "fx_N", "fy_N", "fz_N"]
        joint_names = {"counts": ["enc1", "enc2", "enc3"], "rad": ["q1_rad", "q2_rad", "q3_rad"]}.get(q_unit)
        if joint_names:
            names[1:4] = joint_names
        for i, name in enumerate(names):
            if self.scale.get(name, 1.0) != 1.0:
                out[:, i] *= self.scale[name]
        return out

    def describe(self) -> dict[str, Any]:
        if dataclasses.replace(self, force_frame=None) == CsvLayout():
            return {}
        return {
            "csv_layout": {
                "delimiter": self.delimiter,
                "header_line": self.header_line,
                "columns": dict(self.columns),
                "units": dict(self.units),
                "scale": dict(self.scale),
            }
        }


READER = CsvReader()
