"""estimates.csv, segments.csv and report.json of one analysed log (INTERFACE.md)."""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from impercept.estimate.model import ELEMENT_NAMES
from impercept.estimate.result import EstimationResult
from impercept.segment.table import Segment

__all__ = ["estimates_csv", "report_json", "segments_csv"]


def _value_columns() -> list[str]:
    cols = []
    for name in ELEMENT_NAMES:
        cols += [name, f"{name}_band"]
    return cols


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


def _elements_interleaved(theta: NDArray[np.float64], band: NDArray[np.float64]) -> NDArray[np.float64]:
    """(..., 10, 3) values and bands -> (..., 60) in ELEMENT_NAMES order, each value then its band."""
    lead = theta.shape[:-2]
    # ELEMENT_NAMES: c_x..c_z (row 0, a), then per group g and (a, b): Theta_I[1+3g+b, a].
    vals = [theta[..., 0, a] for a in range(3)]
    bands = [band[..., 0, a] for a in range(3)]
    for g in range(3):
        for a in range(3):
            for b in range(3):
                vals.append(theta[..., 1 + 3 * g + b, a])
                bands.append(band[..., 1 + 3 * g + b, a])
    out = np.empty((*lead, 60))
    out[..., 0::2] = np.stack(vals, axis=-1)
    out[..., 1::2] = np.stack(bands, axis=-1)
    return out


def _csv_text(header: Sequence[str], table: NDArray[np.float64]) -> str:
    """Shortest round-trip text of every number; NaN as an empty field."""
    lines = [",".join(header)]
    lines += [",".join(map(repr, row)) for row in table.tolist()]
    return "\n".join(lines).replace("nan", "") + "\n"


def estimates_csv(result: EstimationResult) -> str:
    """One row per sample: time, real and virtual position, force, e, every element and band."""
    table = np.column_stack(
        [
            result.time_s,
            result.p_r_m,
            result.p_m,
            result.f_N,
            result.e,
            _elements_interleaved(result.theta_I, result.band),
        ]
    )
    return _csv_text(ESTIMATE_COLUMNS, table)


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
    return cols


def _field(v: object) -> str:
    if v is None:
        return ""
    if isinstance(v, float):
        return "" if math.isnan(v) else repr(v)
    return str(v)


def segments_csv(segments: Sequence[Segment]) -> str:
    """One row per segment (columns: ``segment_columns``)."""
    lines = [",".join(segment_columns())]
    for s in segments:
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
        lines.append(",".join(_field(v) for v in row))
    return "\n".join(lines) + "\n"


def _segment_doc(s: Segment) -> dict[str, Any]:
    def est(e: Any) -> dict[str, Any] | None:
        if e is None:
            return None
        return {"t_s": e.t_s, **_named(e.theta_I, e.band)}

    return {
        "segment": s.label,
        "t_start_s": s.t_start_s,
        "t_end_s": s.t_end_s,
        "t_detected_s": s.t_detected_s,
        "n_samples": s.n_samples,
        "motion": s.motion,
        "batch": None
        if s.batch is None
        else {"n_samples": s.batch.n_samples, **_named(s.batch.theta_I, s.batch.band)},
        "end": est(s.end),
        "best": est(s.best),
        "directions": [d.as_dict() for d in s.directions],
    }


def _named(theta: NDArray[np.float64], band: NDArray[np.float64]) -> dict[str, float | None]:
    vals = _elements_interleaved(theta, band).tolist()
    names = _value_columns()
    return {n: (None if math.isnan(v) else v) for n, v in zip(names, vals, strict=True)}


def report_json(
    result: EstimationResult,
    segments: Sequence[Segment],
    *,
    source: Path,
    details: dict[str, Any],
    provenance: Mapping[str, Any] | None = None,
) -> str:
    """Parameters, sample period, counts and the paper's on-line detections; ``provenance``
    (what produced the folder, for up-to-date checks) is kept as given under "provenance"."""
    det = result.detections
    doc = {
        "source": str(source),
        "impercept_version": _version(),
        "parameters": result.params.as_dict(),
        "sample_period_s": result.period_s,
        "counts": {
            "samples": result.n_samples,
            "valid_estimates": int(np.count_nonzero(result.valid)),
            "e_evaluated": int(np.count_nonzero(np.isfinite(result.e))),
            "detections": len(det),
            "segments": len(segments),
        },
        "time_span_s": [float(result.time_s[0]), float(result.time_s[-1])],
        "segments": [_segment_doc(s) for s in segments],
        "detections": [
            {"t_detected_s": float(td), "t_change_s": float(tc), "k_detected": int(kd), "k_change": int(kc)}
            for td, tc, kd, kc in zip(det.t_detected_s, det.t_change_s, det.k_c, det.kappa, strict=True)
        ],
        "input": details,
    }
    if provenance is not None:
        doc["provenance"] = dict(provenance)
    return json.dumps(doc, indent=2, allow_nan=False) + "\n"


def _version() -> str:
    from impercept import __version__  # noqa: PLC0415 - avoids an import cycle

    return __version__
