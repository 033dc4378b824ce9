"""estimates.csv, segments.csv and report.json of one analysed log (INTERFACE.md)."""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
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
    "time_s", "prx_m", "pry_m", "prz_m", "px_m", "py_m", "pz_m", "fx_N", "fy_N", "fz_N", "e",
    *_value_columns(),
]  # fmt: skip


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
        [result.time_s, result.p_r_m, result.p_m, result.f_N, result.e,
         _elements_interleaved(result.theta_I, result.band)]
    )  # fmt: skip
    return _csv_text(ESTIMATE_COLUMNS, table)


def segments_csv(segments: Sequence[Segment]) -> str:
    """One row per segment: label, times, samples, motion, every element and band at its end."""
    header = ["segment", "t_start_s", "t_end_s", "t_detected_s", "n_samples", "motion", "t_estimate_s"]
    header += _value_columns()
    lines = [",".join(header)]
    for s in segments:
        vals = _elements_interleaved(s.theta_I, s.band).tolist()
        fields = [
            s.label,
            repr(s.t_start_s),
            repr(s.t_end_s),
            "" if s.t_detected_s is None else repr(s.t_detected_s),
            str(s.n_samples),
            repr(s.motion),
            "" if s.t_estimate_s is None else repr(s.t_estimate_s),
        ]
        fields += ["" if math.isnan(v) else repr(v) for v in vals]
        lines.append(",".join(fields))
    return "\n".join(lines) + "\n"


def report_json(
    result: EstimationResult, segments: Sequence[Segment], *, source: Path, details: dict[str, Any]
) -> str:
    """Parameters, sample period, counts and the paper's on-line detections."""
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
        "detections": [
            {"t_detected_s": float(td), "t_change_s": float(tc), "k_detected": int(kd), "k_change": int(kc)}
            for td, tc, kd, kc in zip(det.t_detected_s, det.t_change_s, det.k_c, det.kappa, strict=True)
        ],
        "input": details,
    }
    return json.dumps(doc, indent=2, allow_nan=False) + "\n"


def _version() -> str:
    from impercept import __version__  # noqa: PLC0415 - avoids an import cycle

    return __version__
