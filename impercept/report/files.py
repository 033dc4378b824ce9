"""estimates.csv, segments.csv and report.json of one analysed log (INTERFACE.md)."""

from __future__ import annotations

import math
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import orjson
from numpy.typing import NDArray

from impercept.estimate.model import ELEMENT_NAMES, element_index
from impercept.estimate.result import EstimationResult
from impercept.notes import WARNINGS_KEY, warnings_of
from impercept.read.levels import data_levels
from impercept.report.csv_text import rows_text, text_capacity
from impercept.report.units import PARAMETER_UNITS, SUMMARY_LEAD
from impercept.report.units import report_units as _units_of
from impercept.segment.refine import Refinement
from impercept.segment.table import EnvStiffness, Segment
from impercept.version import __version__

__all__ = [
    "ESTIMATE_COLUMNS",
    "EstimatesCsvWriter",
    "chunk_columns",
    "chunk_rows",
    "estimate_rows",
    "json_safe",
    "json_text",
    "report_doc",
    "report_json",
    "report_units",
    "segments_csv",
    "write_estimates_csv",
]


def _value_columns() -> list[str]:
    return list(_VALUE_COLUMNS)


def _columns_of_values() -> tuple[str, ...]:
    cols: list[str] = []
    for name in ELEMENT_NAMES:
        cols += [name, f"{name}_band"]
    return tuple(cols)


_VALUE_COLUMNS = _columns_of_values()
"""Each element of ELEMENT_NAMES, then its band."""


ESTIMATE_COLUMNS = [
    "time_s",
    "prx_m",
    "pry_m",
    "prz_m",
    "px_m",
    "py_m",
    "pz_m",
    "fx_N",
    "fy_N",
    "fz_N",
    "e",
    *_value_columns(),
]


def _element_order() -> tuple[NDArray[np.intp], NDArray[np.intp]]:
    """(row, column) of Theta_I for each name of ELEMENT_NAMES, in order."""
    rows, cols = zip(*(element_index(n) for n in ELEMENT_NAMES), strict=True)
    return np.asarray(rows, dtype=np.intp), np.asarray(cols, dtype=np.intp)


_ROWS, _COLS = _element_order()


def _elements_interleaved(theta: NDArray[np.float64], band: NDArray[np.float64]) -> NDArray[np.float64]:
    """(..., 10, 3) values and bands -> (..., 60) in ELEMENT_NAMES order, each value then its band."""
    out = np.empty((*theta.shape[:-2], 2 * _ROWS.shape[0]))
    out[..., 0::2] = theta[..., _ROWS, _COLS]
    out[..., 1::2] = band[..., _ROWS, _COLS]
    return out


def chunk_columns(
    time_s: NDArray[np.float64],
    p_r_m: NDArray[np.float64],
    p_m: NDArray[np.float64],
    f_N: NDArray[np.float64],
    e: NDArray[np.float64],
    theta_I: NDArray[np.float64],
    band: NDArray[np.float64],
) -> dict[str, NDArray[np.float64]]:
    """The columns of estimates.csv from per-row arrays: (R,), (R, 3) x3, (R,), (R, 10, 3) x2."""
    values = _elements_interleaved(theta_I, band)
    cols: dict[str, NDArray[np.float64]] = {"time_s": time_s}
    for prefix, arr in (("pr", p_r_m), ("p", p_m)):
        for j, axis in enumerate("xyz"):
            cols[f"{prefix}{axis}_m"] = arr[:, j]
    for j, axis in enumerate("xyz"):
        cols[f"f{axis}_N"] = f_N[:, j]
    cols["e"] = e
    for j, name in enumerate(_value_columns()):
        cols[name] = values[:, j]
    return cols


def estimate_rows(result: EstimationResult) -> NDArray[np.float64]:
    """estimates.csv's rows (R, len(ESTIMATE_COLUMNS)) at the result's kept rows."""
    rows = result.sample_rows
    return chunk_rows(
        result.time_s[rows], result.p_r_m[rows], result.p_m[rows], result.f_N[rows], result.e[rows],
        result.theta_I, result.band,
    )  # fmt: skip


def chunk_rows(
    time_s: NDArray[np.float64],
    p_r_m: NDArray[np.float64],
    p_m: NDArray[np.float64],
    f_N: NDArray[np.float64],
    e: NDArray[np.float64],
    theta_I: NDArray[np.float64],
    band: NDArray[np.float64],
) -> NDArray[np.float64]:
    """estimates.csv's rows (R, len(ESTIMATE_COLUMNS)), in its column order, from per-row arrays
    as chunk_columns takes them."""
    out = np.empty((time_s.shape[0], len(ESTIMATE_COLUMNS)))
    out[:, 0] = time_s
    out[:, 1:4] = p_r_m
    out[:, 4:7] = p_m
    out[:, 7:10] = f_N
    out[:, 10] = e
    out[:, 11::2] = theta_I[:, _ROWS, _COLS]  # each element of ELEMENT_NAMES, then its band
    out[:, 12::2] = band[:, _ROWS, _COLS]
    return out


CSV_BATCH_ROWS = 2048
"""Rows formatted at once by EstimatesCsvWriter (orjson holds the GIL for ~3 ms per batch)."""
COMPACT_JSON_SEGMENTS = 500
"""report.json is indented unless it lists more segments than this."""


class EstimatesCsvWriter:
    """estimates.csv written as its rows arrive: the shortest text that reads back as the same
    double, NaN as an empty field, inf as inf (report/csv_text.py: orjson and a compiled pass,
    about a third of the CPU time of Arrow's C++ CSV writer). ``write_rows``
    rows as chunk_rows gives them, in row order, then ``close``; the text does not depend on
    how the rows were cut into chunks."""

    def __init__(self, path: Path) -> None:
        self._fh = path.open("wb")
        self._fh.write((",".join(ESTIMATE_COLUMNS) + "\n").encode())
        self._buffer = np.empty(text_capacity(CSV_BATCH_ROWS, len(ESTIMATE_COLUMNS)), dtype=np.uint8)

    def write_rows(self, rows: NDArray[np.float64]) -> None:
        for lo in range(0, rows.shape[0], CSV_BATCH_ROWS):
            self._fh.write(rows_text(rows[lo : lo + CSV_BATCH_ROWS], self._buffer))

    def close(self) -> None:
        self._fh.close()


def write_estimates_csv(result: EstimationResult, path: Path) -> None:
    """estimates.csv of a whole result (EstimatesCsvWriter)."""
    out = EstimatesCsvWriter(path)
    try:
        out.write_rows(estimate_rows(result))
    finally:
        out.close()


K_NAMES = [n for n in ELEMENT_NAMES if n.startswith("K_")]


def _k_fields(theta: NDArray[np.float64] | None, band: NDArray[np.float64] | None) -> list[float]:
    if theta is None or band is None:
        return [math.nan] * 18
    vals: list[float] = _elements_interleaved(theta, band).tolist()
    return vals[6:24]  # K_xx .. K_zz with bands: after c_x..c_z (3 values and 3 bands)


def segment_columns() -> list[str]:
    """segments.csv header: the batch estimate under the bare names, then the on-line ones."""
    cols = ["segment", "t_start_s", "t_end_s", "t_detected_s", "n_samples", "motion", *_value_columns()]
    for prefix in ("end", "best"):
        cols.append("t_end_estimate_s" if prefix == "end" else "t_best_s")
        for name in K_NAMES:
            cols += [f"{prefix}_{name}", f"{prefix}_{name}_band"]
    for d in (1, 2, 3):
        cols += [
            f"dir{d}_x",
            f"dir{d}_y",
            f"dir{d}_z",
            f"dir{d}_k_N_per_m",
            f"dir{d}_band_N_per_m",
            f"dir{d}_label",
            f"dir{d}_k_env_N_per_m",
        ]
    for ax in ("xx", "yy", "zz"):  # the environment's stiffness per axis (segment/table.py)
        cols += [f"k_env_{ax}_N_per_m", f"k_env_{ax}_band_N_per_m"]
    cols += ["normal_x", "normal_y", "normal_z", "k_normal_N_per_m", "k_normal_band_N_per_m", "normal_label"]
    cols += ["k_env_normal_N_per_m", "k_env_normal_band_N_per_m"]
    return cols


_TEXT_AT = tuple(i for i, c in enumerate(segment_columns()) if c == "segment" or c.endswith("_label"))
"""segments.csv's text columns: the segment's and the directions' labels."""


def _field(v: object) -> str:
    if type(v) is float:  # most fields: checked first
        return "" if math.isnan(v) else repr(v)
    if v is None:
        return ""
    if isinstance(v, float):
        return "" if math.isnan(v) else repr(v)
    return str(v)


def segments_csv(segments: Sequence[Segment]) -> str:
    """One row per segment (columns: ``segment_columns``): numbers in their shortest round-trip
    text, NaN and missing values empty, infinities inf / -inf, the labels as they are."""
    return "\n".join([",".join(segment_columns()), *_csv_lines([_segment_row(s) for s in segments])]) + "\n"


def _segment_row(s: Segment) -> list[object]:
    """segments.csv's fields of one segment: floats, ints, labels (str) and None."""
    row: list[object] = [s.label, s.t_start_s, s.t_end_s, s.t_detected_s, s.n_samples, s.motion]
    if s.batch is None:
        row += [math.nan] * 60
    else:
        row += _elements_interleaved(s.batch.theta_I, s.batch.band).tolist()
    for est in (s.end, s.best):
        row.append(None if est is None else est.t_s)
        row += _k_fields(None if est is None else est.theta_I, None if est is None else est.band)
    for d in range(3):
        if d < len(s.directions):
            di = s.directions[d]
            row += [*di.axis.tolist(), di.k_N_per_m, di.band_N_per_m, di.label, di.k_env_N_per_m]
        else:
            row += [None] * 7
    env = s.env
    if env is None:
        row += [None] * 14
    else:
        for k, b in zip(env.k_env_axes, env.k_env_axes_band, strict=True):
            row += [k, b]
        nd = env.normal_dir
        row += [None] * 3 if env.normal is None else env.normal.tolist()
        row += [None] * 3 if nd is None else [nd.k_N_per_m, nd.band_N_per_m, nd.label]
        row += [None if nd is None else nd.k_env_N_per_m, env.k_env_normal_band]
    return row


def _csv_lines(rows: list[list[object]]) -> list[str]:
    """Each row of segments.csv as a CSV line, what ``_field`` makes of each field: the
    numbers by orjson (the same values in their shortest round-trip text, about 4x faster on
    an hour-long log's segments), the labels and infinities put in place after it; any other
    field (text where a number stands, a bool) sends the table to ``_field`` itself."""
    put: list[dict[int, str]] = []
    plain: list[list[object]] = []
    for row in rows:  # orjson writes text quoted and infinities as null: those go in afterwards
        at = {i: str(row[i]) for i in _TEXT_AT if type(row[i]) is str}
        if math.inf in row or -math.inf in row:
            at.update({i: repr(v) for i, v in enumerate(row) if type(v) is float and math.isinf(v)})
        put.append(at)
        numbers = row.copy()
        for i in at:
            numbers[i] = None
        plain.append(numbers)
    text = orjson.dumps(plain, default=_plain).decode()
    if any(c in text for c in ('"', "\\", "t", "f")):  # a string or a bool among the numbers
        return [",".join(map(_field, row)) for row in rows]
    lines = text[2:-2].replace("null", "").split("],[") if rows else []
    for k, texts in enumerate(put):
        if texts:
            fields = lines[k].split(",")
            for i, v in texts.items():
                fields[i] = v
            lines[k] = ",".join(fields)
    return lines


def _segment_docs(segments: Sequence[Segment]) -> list[dict[str, Any]]:
    """report.json's "segments": each segment's estimates under their names (NaN as None), all
    segments' values taken out of their arrays in one pass."""
    batch = _named_all([(s.batch.theta_I, s.batch.band) for s in segments if s.batch is not None])
    ends = _named_all([(s.end.theta_I, s.end.band) for s in segments if s.end is not None])
    bests = _named_all([(s.best.theta_I, s.best.band) for s in segments if s.best is not None])
    return [
        {
            "segment": s.label,
            "t_start_s": s.t_start_s,
            "t_end_s": s.t_end_s,
            "t_detected_s": s.t_detected_s,
            "n_samples": s.n_samples,
            "motion": s.motion,
            "batch": None if s.batch is None else {"n_samples": s.batch.n_samples, **next(batch)},
            "end": None if s.end is None else {"t_s": s.end.t_s, **next(ends)},
            "best": None if s.best is None else {"t_s": s.best.t_s, **next(bests)},
            "directions": [d.as_dict() for d in s.directions],
            "env": None if s.env is None else _env_doc(s.env),
        }
        for s in segments
    ]


def _named_all(
    estimates: Sequence[tuple[NDArray[np.float64], NDArray[np.float64]]],
) -> Iterator[dict[str, float | None]]:
    """Each (theta_I, band) as {name: value} in _VALUE_COLUMNS order, NaN as None, in order."""
    if not estimates:
        return iter(())
    theta, band = zip(*estimates, strict=True)
    vals = _elements_interleaved(np.stack(theta), np.stack(band))
    nan_rows: list[bool] = np.isnan(vals).any(axis=1).astype(bool).tolist()
    return (
        {n: (None if math.isnan(v) else v) for n, v in zip(_VALUE_COLUMNS, row, strict=True)}
        if has_nan
        else dict(zip(_VALUE_COLUMNS, row, strict=True))
        for row, has_nan in zip(vals.tolist(), nan_rows, strict=True)
    )


def _env_doc(env: EnvStiffness) -> dict[str, Any]:
    """The environment's stiffness per axis and along the contact normal (segment/table.py)."""
    out: dict[str, Any] = {}
    for ax, k, b, label in zip(
        ("xx", "yy", "zz"), env.k_env_axes, env.k_env_axes_band, env.axis_labels, strict=True
    ):
        out[f"k_env_{ax}_N_per_m"] = k
        out[f"k_env_{ax}_band_N_per_m"] = b
        out[f"label_{ax}"] = label
    out["normal"] = None if env.normal is None else env.normal.tolist()
    out["along_normal"] = None if env.normal_dir is None else env.normal_dir.as_dict()
    out["k_env_normal_band_N_per_m"] = env.k_env_normal_band
    safe: dict[str, Any] = json_safe(out)  # rigid: k_env "inf"
    return safe


def report_json(
    result: EstimationResult,
    segments: Sequence[Segment],
    *,
    source: Path,
    details: dict[str, Any],
    provenance: Mapping[str, Any] | None = None,
    refinement: Refinement | None = None,
    extra: Mapping[str, Any] | None = None,
) -> str:
    """report.json's text (report_doc): indented for reading, a long log's thousands of
    segments compactly; numbers in their shortest round-trip text (orjson, ~10x the standard
    library's encoder on an hour-long log's 15 MB)."""
    doc = report_doc(result, segments, source=source, details=details, provenance=provenance,
                     refinement=refinement, extra=extra)  # fmt: skip
    return json_text(doc, indent=len(segments) <= COMPACT_JSON_SEGMENTS)


def json_text(doc: Any, *, indent: bool) -> str:
    """JSON text of ``doc`` (JSON types and tuples; every float finite, as json_safe makes
    them) ending in a newline, indented by 2 if ``indent``; the same values as the standard
    library's ``json.dumps(doc, allow_nan=False)`` (tests/test_report_text.py)."""
    option = orjson.OPT_NON_STR_KEYS | orjson.OPT_APPEND_NEWLINE | (orjson.OPT_INDENT_2 if indent else 0)
    return orjson.dumps(doc, default=_plain, option=option).decode()


def _plain(obj: Any) -> Any:
    """What orjson does not take itself, as the standard library's encoder writes it: a
    float subclass as its float; anything else is an error, as there."""
    if isinstance(obj, float):
        return float(obj)
    raise TypeError(f"Object of type {type(obj).__name__} is not JSON serializable")


def report_doc(
    result: EstimationResult,
    segments: Sequence[Segment],
    *,
    source: Path,
    details: dict[str, Any],
    provenance: Mapping[str, Any] | None = None,
    refinement: Refinement | None = None,
    extra: Mapping[str, Any] | None = None,
) -> dict[str, Any]:
    """report.json's content: parameters as given (``parameters``) and what was derived from
    the log apart (``derived``, e.g. TH raised for a slow sample rate, with the reason), the units of every
    column written (``units``) and of the parameters, sample period, counts and the paper's
    on-line detections; ``warnings`` (the reading's notes, impercept.notes: code, message,
    where); ``provenance`` (what produced the folder, for up-to-date checks) is kept as given
    under "provenance"; ``extra``'s keys are added as they are (the phases, report/phases_out.py)."""
    det = result.detections
    details = dict(details)
    derived = dict(details.pop("derived", {}))
    given = {**result.params.as_dict(), **derived.pop("given", {})}
    doc = {
        "source": str(source),
        "impercept_version": __version__,
        "parameters": given,
        "derived": derived,
        "parameter_units": dict(PARAMETER_UNITS),
        "units": report_units(),
        "sample_period_s": result.period_s,
        "counts": {
            "samples": result.n_samples,
            "valid_estimates": int(np.count_nonzero(result.valid)),
            "e_evaluated": int(np.count_nonzero(np.isfinite(result.e))),
            "detections": len(det),
            "segments": len(segments),
        },
        "time_span_s": [float(result.time_s[0]), float(result.time_s[-1])],
        "segments": _segment_docs(segments),
        "detections": [
            {"t_detected_s": float(td), "t_change_s": float(tc), "k_detected": int(kd), "k_change": int(kc)}
            for td, tc, kd, kc in zip(det.t_detected_s, det.t_change_s, det.k_c, det.kappa, strict=True)
        ],
        "data": {"sample_period_s": result.period_s, **data_levels(result.p_r_m, result.f_N)},
        "segmentation": _segmentation_doc(result, refinement),
        "warnings": [n.as_dict() for n in warnings_of(details)],
        "input": {k: v for k, v in details.items() if k != WARNINGS_KEY},
    }
    if provenance is not None:
        doc["provenance"] = dict(provenance)
    doc.update(extra or {})
    # segments and detections hold finite numbers or None already: only the rest is walked
    return {k: (v if k in {"segments", "detections"} else json_safe(v)) for k, v in doc.items()}


def report_units() -> dict[str, str | None]:
    """report.json's ``units``: every column of estimates.csv, segments.csv and summary.csv
    (report/units.py; "1" dimensionless, null for text)."""
    return _units_of(dict.fromkeys([*ESTIMATE_COLUMNS, *segment_columns(), *SUMMARY_LEAD]))


def json_safe(obj: Any) -> Any:
    """``obj`` with every non-finite float made valid JSON: inf as the string "inf" (as the
    config takes it back, e.g. Kv = inf), NaN as null."""
    kind = type(obj)  # the common exact types first, then the general checks below
    if (kind is float and math.isfinite(obj)) or kind is str or kind is int or obj is None:
        return obj
    if isinstance(obj, float) and not math.isfinite(obj):
        return None if math.isnan(obj) else ("inf" if obj > 0 else "-inf")
    if kind is dict or isinstance(obj, dict):
        return {k: json_safe(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        if all(type(v) is float and math.isfinite(v) for v in obj):  # a long list of numbers: as it is
            return list(obj)
        return [json_safe(v) for v in obj]
    return obj


def _segmentation_doc(result: EstimationResult, ref: Refinement | None) -> dict[str, Any]:
    """How segments.csv was cut: the paper's on-line detections, or the offline refinement."""
    if ref is None:
        return {
            "method": "online",
            "note": "segments cut at each on-line change instant (params.refine = false)",
        }
    t = result.time_s
    return {
        "method": "refined",
        "candidates_s": [float(t[k]) for k in ref.candidates],
        "boundaries_s": [float(t[k]) for k in ref.boundaries],
        "contrast": [float(c) if math.isfinite(c) else None for c in ref.contrast],
        "stiffness_lr": [float(c) if math.isfinite(c) else None for c in ref.lr],
        "kept_by": list(ref.reason),
    }
