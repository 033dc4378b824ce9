"""Units of every column written: report.json's ``units`` table covers every column of
estimates.csv, segments.csv and summary.csv as they are written, estimates.parquet carries the
same units in its field metadata, and the units agree with what the names say (a ``_s`` suffix
is seconds, ``K_`` is N/m, ...), judged here from the names alone. Derived parameters stay
apart from the given ones."""

from __future__ import annotations

import csv
import json
import shutil
from pathlib import Path

import pyarrow.parquet as pq
import pytest
from conftest import SAMPLE_LOG

from impercept.batch import run_batch
from impercept.params import Params
from impercept.pipeline import analyze_to_folder
from impercept.report.units import PARAMETER_UNITS, unit_of
from impercept.simulate.weighing_machine import simulate_weighing_machine

LETTER = {"c": "N", "K": "N/m", "B": "N s/m", "M": "kg"}


def _expected_from_name(column: str) -> str | None:
    """What a reader of the column name alone would say its unit is (INTERFACE.md's names)."""
    if column in {"segment", "log", "source", "status", "error", "warnings"} or column.endswith("_label"):
        return None
    if column == "motion":
        return "half-lives"
    if column in {"e", "n_samples"} or (
        column.startswith(("dir", "normal_")) and column[-2:] in {"_x", "_y", "_z"}
    ):
        return "1"
    for suffix, unit in (("_N_per_m", "N/m"), ("_s", "s"), ("_m", "m"), ("_N", "N")):
        if column.endswith(suffix):
            return unit
    bare = column.removesuffix("_band").removeprefix("end_").removeprefix("best_")
    return LETTER[bare[0]]


def _header(path: Path) -> list[str]:
    with path.open(newline="") as fh:
        return next(csv.reader(fh))


@pytest.fixture(scope="module")
def batch_out(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("units")
    for name in ("a.csv", "b.csv"):
        shutil.copy(SAMPLE_LOG, root / name)
    out = root / "out"
    report = run_batch(
        [root / "a.csv", root / "b.csv"], out, write_options={"figure": False, "parquet": True}
    )
    assert report.failed == 0
    return out


def test_report_units_cover_every_column_written(batch_out: Path) -> None:
    units = json.loads((batch_out / "a" / "report.json").read_text())["units"]
    written = {
        "estimates.csv": _header(batch_out / "a" / "estimates.csv"),
        "segments.csv": _header(batch_out / "a" / "segments.csv"),
        "summary.csv": _header(batch_out / "summary.csv"),
    }
    for name, columns in written.items():
        missing = [c for c in columns if c not in units]
        assert not missing, f"{name}: no unit for {missing}"
        for column in columns:
            assert units[column] == _expected_from_name(column) == unit_of(column), column
    assert set(units) == {c for cols in written.values() for c in cols}  # nothing listed that is not written
    assert units["K_xy_band"] == "N/m" and units["B_zz"] == "N s/m" and units["M_yy_band"] == "kg"
    assert units["best_K_zz"] == "N/m" and units["dir2_k_env_N_per_m"] == "N/m" and units["motion"]


def test_parquet_fields_carry_the_same_units(batch_out: Path) -> None:
    units = json.loads((batch_out / "a" / "report.json").read_text())["units"]
    schema = pq.read_schema(batch_out / "a" / "estimates.parquet")
    assert schema.names == _header(batch_out / "a" / "estimates.csv")
    for field in schema:
        assert field.metadata is not None and field.metadata[b"unit"].decode() == units[field.name], (
            field.name
        )


def test_a_newer_column_named_by_the_convention_gets_its_unit() -> None:
    assert unit_of("k_env_zz_band_N_per_m") == unit_of("k_something_N_per_m") == "N/m"
    assert unit_of("t_contact_s") == "s" and unit_of("depth_m") == "m" and unit_of("f_mean_N") == "N"
    assert unit_of("normal_y") == "1" and unit_of("normal_label") is None and unit_of("phase_label") is None


def test_unknown_column_has_no_unit() -> None:
    for bad in ("K_xw", "Q_xx", "c_xy", "K_x", "dir4_x", "speed"):
        with pytest.raises(KeyError):
            unit_of(bad)


def test_derived_parameters_stand_apart_from_the_given(tmp_path: Path) -> None:
    """At 74 Hz a half-life of 50 samples is 0.676 s: TH = 0.3 s is raised, and says so apart."""
    log = tmp_path / "slow.csv"
    simulate_weighing_machine(0, period_s=1 / 74).write(log, "csv")
    _, folder = analyze_to_folder(log, tmp_path / "out", Params(), figure=False)
    report = json.loads((folder / "report.json").read_text())
    assert report["parameters"]["TH"] == 0.3 and report["parameters"]["TH_samples"] == 50.0
    assert report["derived"]["TH"] == 50 * report["sample_period_s"] == pytest.approx(50 / 74, rel=1e-6)
    assert "TH raised" in report["derived"]["reason"] and "derived" not in report["input"]
    # the estimator's own parameters; a table of its own (refinement.NAME) documents its units apart
    scalars = {k for k, v in report["parameters"].items() if "." not in k and not isinstance(v, dict)}
    assert set(report["parameter_units"]) == scalars == set(PARAMETER_UNITS)
    assert report["parameter_units"]["Kv"] == "N/m" and report["parameter_units"]["TH"] == "s"


def test_nothing_derived_at_1khz(batch_out: Path) -> None:
    report = json.loads((batch_out / "a" / "report.json").read_text())
    given = {k: v for k, v in Params().as_dict().items() if "." not in k and not isinstance(v, dict)}
    assert report["derived"] == {} and {k: report["parameters"][k] for k in given} == given
