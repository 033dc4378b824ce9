"""phases.csv, the phases' part of report.json (with a force strip for the overview page), and
the /impercept/phase channel of results.mcap."""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from impercept.report.files import json_safe
from impercept.segment.forcenorms import deviation_norms
from impercept.segment.phases import Phase

__all__ = [
    "PHASE_COLUMNS",
    "PHASE_SCHEMA",
    "PHASE_UNITS",
    "STRIP_BINS",
    "force_magnitude",
    "force_strip",
    "phases_csv",
    "phases_doc",
    "write_phase_messages",
]

PHASE_UNITS: dict[str, str] = {
    "phase": "",
    "kind": "",
    "t_start_s": "s",
    "t_end_s": "s",
    "duration_s": "s",
    "mean_normal_force_N": "N",
    "normal_x": "",
    "normal_y": "",
    "normal_z": "",
    "k_normal_N_per_m": "N/m",
    "k_normal_band_N_per_m": "N/m",
    "k_env_N_per_m": "N/m",
    "k_env_band_N_per_m": "N/m",
    "k_env_segment": "",
    "segments": "",
}
"""Every column of phases.csv and its unit ('' where it has none)."""
PHASE_COLUMNS = list(PHASE_UNITS)
STRIP_BINS = 100
"""The force strip keeps the min and max of |f| in this many time bins (2 x STRIP_BINS points)."""


def _num(v: float) -> str:
    if math.isnan(v):
        return ""
    if math.isinf(v):
        return "inf" if v > 0 else "-inf"
    return repr(v)


def phases_csv(phases: Sequence[Phase]) -> str:
    """One row per phase (columns PHASE_COLUMNS); segments space-separated, inf where rigid."""
    lines = [",".join(PHASE_COLUMNS)]
    for p in phases:
        row = [
            str(p.index),
            p.kind,
            _num(p.t_start_s),
            _num(p.t_end_s),
            _num(p.duration_s),
            _num(p.mean_normal_force_N),
            *(_num(v) for v in p.normal),
            _num(p.k_normal_N_per_m),
            _num(p.k_normal_band_N_per_m),
            _num(p.k_env_N_per_m),
            _num(p.k_env_band_N_per_m),
            p.k_env_segment,
            " ".join(p.segments),
        ]
        lines.append(",".join(row))
    return "\n".join(lines) + "\n"


def force_magnitude(f_N: NDArray[np.float64]) -> NDArray[np.float64]:
    """|f| of each (N, 3) row, bit for bit as ``np.linalg.norm(f_N, axis=1)`` gives it: the
    segmentation's compiled ``deviation_norms`` about 0, one pass without norm's (N, 3)
    temporaries (about 4x less time on an hour-long log)."""
    return deviation_norms(f_N, np.zeros(f_N.shape[1]))


def force_strip(
    time_s: NDArray[np.float64], f_N: NDArray[np.float64], bins: int = STRIP_BINS
) -> dict[str, list[float]]:
    """|f| over time as its min and max in each of ``bins`` equal time bins (a few hundred
    numbers for any log length): {"time_s", "force_N"}, points in time order (min, max or max,
    min within a bin, as they came)."""
    mag = force_magnitude(f_N)
    n = mag.shape[0]
    if n == 0:
        return {"time_s": [], "force_N": []}
    edges = np.linspace(0, n, min(bins, n) + 1).astype(np.int64)
    ts: list[float] = []
    fs: list[float] = []
    for a, b in zip(edges[:-1].tolist(), edges[1:].tolist(), strict=True):
        if b <= a:
            continue
        chunk = mag[a:b]
        i, j = int(np.argmin(chunk)), int(np.argmax(chunk))
        for k in sorted({i, j}):
            ts.append(round(float(time_s[a + k]), 4))
            fs.append(round(float(chunk[k]), 4))
    return {"time_s": ts, "force_N": fs}


def phases_doc(
    phases: Sequence[Phase], time_s: NDArray[np.float64], f_N: NDArray[np.float64]
) -> dict[str, Any]:
    """report.json's "phases" (as phases.csv), "phase_units" and "force_strip"."""
    return {
        "phases": [p.as_dict() for p in phases],
        "phase_units": PHASE_UNITS,
        "force_strip": force_strip(time_s, f_N),
    }


_NUM = {"type": ["number", "string", "null"]}
PHASE_SCHEMA = json.dumps(
    {
        "title": "impercept.Phase",
        "type": "object",
        "properties": {
            "phase": {"type": "integer"},
            "kind": {"type": "string"},
            "t_start_s": {"type": "number"},
            "t_end_s": {"type": "number"},
            "duration_s": {"type": "number"},
            "mean_normal_force_N": _NUM,
            "normal": {"type": "array", "items": {"type": "number"}},
            "k_normal_N_per_m": _NUM,
            "k_env_N_per_m": _NUM,
            "segments": {"type": "array", "items": {"type": "string"}},
        },
    }
).encode()


def write_phase_messages(
    writer: Any, channel_id: int, phases: Sequence[Phase], ns: Callable[[float], int]
) -> None:
    """One /impercept/phase message per phase, at its start (``ns``: seconds -> log time)."""
    for i, p in enumerate(phases):
        t0 = ns(p.t_start_s)
        data = json.dumps(json_safe(p.as_dict()), allow_nan=False).encode()
        writer.add_message(channel_id, log_time=t0, publish_time=t0, data=data, sequence=i)
