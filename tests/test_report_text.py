"""segments.csv, report.json's "segments" and the force strip's |f| against literal references
built here from the documented layout (INTERFACE.md: one column per name, NaN/None as an empty
field or null, floats reading back to the same bits), on two sample logs and on segments with
missing parts."""

from __future__ import annotations

import dataclasses
import json
import math
from typing import Any

import numpy as np
import pytest
from conftest import ROOT

from impercept.estimate.model import ELEMENT_NAMES, element_index
from impercept.pipeline import Analysis, analyze_log
from impercept.report.files import (
    json_safe,
    json_text,
    report_doc,
    report_json,
    segment_columns,
    segments_csv,
)
from impercept.report.phases_out import force_magnitude
from impercept.segment import Segment
from impercept.segment.table import EnvStiffness


@pytest.fixture(scope="module", params=["weighing-machine.csv", "mousepad-sponge.csv"])
def analysis(request: pytest.FixtureRequest) -> Analysis:
    return analyze_log(ROOT / "sample_logs" / request.param)


def _with_gaps(segments: tuple[Segment, ...]) -> list[Segment]:
    """The segments plus copies without batch/end/best/env/directions and with a NaN value."""
    s = segments[0]
    theta = s.batch.theta_I.copy() if s.batch is not None else np.zeros((10, 3))
    theta[1, 2] = math.nan
    extra = [dataclasses.replace(s, label="X1", batch=None, end=None, best=None, env=None, directions=())]
    if s.batch is not None:
        extra.append(dataclasses.replace(s, label="X2", batch=dataclasses.replace(s.batch, theta_I=theta)))
    if s.end is not None:
        extra.append(dataclasses.replace(s, label="X3", end=dataclasses.replace(s.end, theta_I=theta)))
    return [*segments, *extra]


def _reference_row(s: Segment) -> list[object]:
    def value(est: Any, name: str) -> float:
        if est is None:
            return math.nan
        arr = est.band if name.endswith("_band") else est.theta_I
        return float(arr[element_index(name.removesuffix("_band"))])

    row: list[object] = []
    for col in segment_columns():
        base = col.removeprefix("end_").removeprefix("best_")
        est = s.end if col.startswith("end_") else s.best if col.startswith("best_") else s.batch
        if col in ("segment", "t_start_s", "t_end_s", "t_detected_s", "n_samples", "motion"):
            row.append(s.label if col == "segment" else getattr(s, col))
        elif base.removesuffix("_band") in ELEMENT_NAMES:
            row.append(value(est, base))
        elif col in ("t_end_estimate_s", "t_best_s"):
            e = s.end if col == "t_end_estimate_s" else s.best
            row.append(None if e is None else e.t_s)
        elif col.startswith("dir"):
            d, field = int(col[3]) - 1, col[5:]
            di = s.directions[d] if d < len(s.directions) else None
            if di is None:
                row.append(None)
            elif field in "xyz":
                row.append(float(di.axis["xyz".index(field)]))
            else:
                row.append({"k_N_per_m": di.k_N_per_m, "band_N_per_m": di.band_N_per_m, "label": di.label,
                            "k_env_N_per_m": di.k_env_N_per_m}[field])  # fmt: skip
        else:
            row.append(_env_value(s, col))
    return row


def _env_value(s: Segment, col: str) -> object:
    env = s.env
    if env is None:
        return None
    nd = env.normal_dir
    for i, ax in enumerate(("xx", "yy", "zz")):
        if col == f"k_env_{ax}_N_per_m":
            return env.k_env_axes[i]
        if col == f"k_env_{ax}_band_N_per_m":
            return env.k_env_axes_band[i]
    if col.startswith("normal_") and col != "normal_label":
        return None if env.normal is None else float(env.normal["xyz".index(col[-1])])
    by_name = {
        "k_normal_N_per_m": None if nd is None else nd.k_N_per_m,
        "k_normal_band_N_per_m": None if nd is None else nd.band_N_per_m,
        "normal_label": None if nd is None else nd.label,
        "k_env_normal_N_per_m": None if nd is None else nd.k_env_N_per_m,
        "k_env_normal_band_N_per_m": env.k_env_normal_band,
    }
    return by_name[col]


def _with_infinities(segments: tuple[Segment, ...]) -> list[Segment]:
    """_with_gaps's, plus a copy whose batch holds inf and -inf (and 1e300, -0.0, 5e-324)."""
    s = next(s for s in segments if s.batch is not None)
    assert s.batch is not None
    theta = s.batch.theta_I.copy()
    theta[1, 0], theta[2, 1], theta[3, 2], theta[4, 0], theta[5, 1] = math.inf, -math.inf, 1e300, -0.0, 5e-324
    extra = dataclasses.replace(s, label="X4", batch=dataclasses.replace(s.batch, theta_I=theta))
    return [*_with_gaps(segments), extra]


def _reads_back(field: str, want: object) -> bool:
    """A field of segments.csv against its reference value: empty for None and NaN, text and
    ints as written by str(), floats read back by float() to the same bits."""
    if want is None or (isinstance(want, float) and math.isnan(want)):
        return field == ""
    if isinstance(want, float):
        return field != "" and np.float64(float(field)).view(np.int64) == np.float64(want).view(np.int64)
    return field == str(want)


def test_segments_csv_is_the_documented_text(analysis: Analysis) -> None:
    segments = _with_infinities(analysis.segments)
    lines = segments_csv(segments).split("\n")
    assert lines[0] == ",".join(segment_columns()) and lines[-1] == "" and len(lines) == len(segments) + 2
    for line, s in zip(lines[1:-1], segments, strict=True):
        fields, want = line.split(","), _reference_row(s)
        assert len(fields) == len(want)
        named = zip(segment_columns(), fields, want, strict=True)
        bad = [(c, f, w) for c, f, w in named if not _reads_back(f, w)]
        assert not bad, (s.label, bad[:3])
    assert ",inf," in lines[-2] and ",-inf," in lines[-2]


def _reference_doc(s: Segment) -> dict[str, Any]:
    def named(est: Any) -> dict[str, float | None]:
        out: dict[str, float | None] = {}
        for name in ELEMENT_NAMES:
            for key, arr in ((name, est.theta_I), (f"{name}_band", est.band)):
                v = float(arr[element_index(name)])
                out[key] = None if math.isnan(v) else v
        return out

    env = s.env
    return {
        "segment": s.label, "t_start_s": s.t_start_s, "t_end_s": s.t_end_s, "t_detected_s": s.t_detected_s,
        "n_samples": s.n_samples, "motion": s.motion,
        "batch": None if s.batch is None else {"n_samples": s.batch.n_samples, **named(s.batch)},
        "end": None if s.end is None else {"t_s": s.end.t_s, **named(s.end)},
        "best": None if s.best is None else {"t_s": s.best.t_s, **named(s.best)},
        "directions": [d.as_dict() for d in s.directions],
        "env": None if env is None else json_safe(_reference_env(env)),
    }  # fmt: skip


def _reference_env(env: EnvStiffness) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for i, ax in enumerate(("xx", "yy", "zz")):
        out[f"k_env_{ax}_N_per_m"] = env.k_env_axes[i]
        out[f"k_env_{ax}_band_N_per_m"] = env.k_env_axes_band[i]
        out[f"label_{ax}"] = env.axis_labels[i]
    out["normal"] = None if env.normal is None else env.normal.tolist()
    out["along_normal"] = None if env.normal_dir is None else env.normal_dir.as_dict()
    out["k_env_normal_band_N_per_m"] = env.k_env_normal_band
    return out


def test_report_json_segments_are_the_documented_text(analysis: Analysis) -> None:
    segments = _with_gaps(analysis.segments)
    rec = analysis.recording
    doc = report_json(analysis.result, segments, source=rec.source, details=rec.details,
                      refinement=analysis.refinement)  # fmt: skip
    got = json.dumps(json.loads(doc)["segments"])
    assert got == json.dumps([_reference_doc(s) for s in segments], allow_nan=False)


def _same_values(got: Any, want: Any, where: str = "") -> None:
    """The same JSON values: types, keys in order, each float's bits (-0.0 is not 0.0)."""
    assert type(got) is type(want), where
    if isinstance(want, dict):
        assert list(got) == list(want), where
        for k in want:
            _same_values(got[k], want[k], f"{where}.{k}")
    elif isinstance(want, list):
        assert len(got) == len(want), where
        for i, (g, w) in enumerate(zip(got, want, strict=True)):
            _same_values(g, w, f"{where}[{i}]")
    elif isinstance(want, float):
        assert math.copysign(1.0, got) == math.copysign(1.0, want) and got == want, (where, got, want)
    else:
        assert got == want, where


def test_report_json_reads_back_as_the_standard_encoders_text(analysis: Analysis) -> None:
    """report.json (orjson's text) reads back to the very values the standard library's encoder
    writes of the same document, compact or indented; floats at the extremes too."""
    rec = analysis.recording
    doc = report_doc(analysis.result, _with_gaps(analysis.segments), source=rec.source,
                     details=rec.details, refinement=analysis.refinement)  # fmt: skip
    doc["extremes"] = [5e-324, -0.0, 1e-7, 1e16, 1.7976931348623157e308, 0.1, 1 / 3, 2**63, -(2**62), True]
    for indent in (True, False):
        text = json_text(doc, indent=indent)
        assert text.endswith("}\n") and (text.count("\n") > 1) == indent
        _same_values(json.loads(text), json.loads(json.dumps(doc, allow_nan=False)))
    rec_doc = report_doc(analysis.result, analysis.segments, source=rec.source, details=rec.details,
                         refinement=analysis.refinement)  # fmt: skip
    full = report_json(analysis.result, analysis.segments, source=rec.source, details=rec.details,
                       refinement=analysis.refinement)  # fmt: skip
    _same_values(json.loads(full), json.loads(json.dumps(rec_doc, allow_nan=False)))
    assert json_text({"x": np.float64(0.25)}, indent=False) == '{"x":0.25}\n'  # a float subclass
    with pytest.raises(TypeError, match="ndarray"):
        json_text({"x": np.zeros(2)}, indent=False)


def test_force_magnitude_is_norms_bits() -> None:
    rng = np.random.default_rng(5)
    f = rng.standard_normal((20_000, 3)) * 10.0 ** rng.integers(-150, 150, (20_000, 3))
    f = np.vstack([f, [[0.0, -0.0, 0.0], [5e-324, 0.0, 5e-324], [3.0, 4.0, 12.0], [np.inf, 1.0, 0.0]]])
    with np.errstate(over="ignore"):
        want = np.linalg.norm(f, axis=1)
        got = force_magnitude(f)
    assert np.array_equal(got.view(np.int64), want.view(np.int64))


def test_segments_csv_takes_odd_fields_as_the_plain_writer(analysis: Analysis) -> None:
    """A bool or text where a number stands (none is written today) is written by str(), the
    table then by the plain per-field writer (repr): the same values as the fast path."""
    s = analysis.segments[0]
    odd = [dataclasses.replace(s, motion=True), dataclasses.replace(s, label="Y", n_samples="many")]  # type: ignore[arg-type]
    lines = segments_csv([*odd, s]).splitlines()
    assert lines[1].split(",")[5] == "True" and lines[2].split(",")[4] == "many"
    assert all(map(_reads_back, lines[3].split(","), _reference_row(s)))
    assert lines[3] != segments_csv([s]).splitlines()[1]  # the other writer's text: 1e-05, not 0.00001
