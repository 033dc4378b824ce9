"""The CSV reader's refusals say the fix: delimiter, column mapping, unit kinds; one line each,
plain numbers, no warning leaking from numpy."""

from __future__ import annotations

import warnings
from pathlib import Path

import pytest
from conftest import SAMPLE_LOG

from impercept.errors import InputError, ParameterError
from impercept.read import read_log

LINES = SAMPLE_LOG.read_text().splitlines()


def _refusal(path: Path, config: dict[str, object] | None = None) -> str:
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a numpy warning would fail here
        with pytest.raises((InputError, ParameterError)) as info:
            read_log(path, config)
    message = str(info.value)
    assert "\n" not in message
    return message


def test_semicolons_say_to_set_the_delimiter(tmp_path: Path) -> None:
    log = tmp_path / "semi.csv"
    log.write_text("\n".join(line.replace(",", ";") for line in LINES[:50]) + "\n")
    message = _refusal(log)
    assert message.endswith("the columns look separated by ';': set [csv] delimiter = \";\" in the config")
    assert read_log(log, {"csv": {"delimiter": ";"}}).n_samples == 49


def test_tabs_say_to_set_the_delimiter(tmp_path: Path) -> None:
    log = tmp_path / "tabs.tsv"
    log.write_text("\n".join(line.replace(",", "\t") for line in LINES[:50]) + "\n")
    assert _refusal(log).endswith('set [csv] delimiter = "\\t" in the config')


def test_header_only_is_one_line(tmp_path: Path) -> None:
    log = tmp_path / "header.csv"
    log.write_text(LINES[0] + "\n")
    assert _refusal(log) == f"{log}: header only, no samples"
    log.write_text(LINES[0] + "\n\n  \n")
    assert _refusal(log) == f"{log}: header only, no samples"


def test_time_errors_print_plain_numbers(tmp_path: Path) -> None:
    log = tmp_path / "back.csv"
    log.write_text("\n".join([*LINES[:21], LINES[4]]) + "\n")
    assert _refusal(log) == (
        f"{log}: column 'time_s', line 22: time stamp goes back 0.016 s from line 21 (16 periods of "
        "0.001 s), far from both lines beside it: a corrupted stamp; fix or drop it"
    )
    log.write_text("\n".join([*LINES[:21], LINES[20]]) + "\n")
    assert "line 22: time stamp repeats (the same as line 21, 0.019 s)" in _refusal(log)


def test_missing_columns_are_named_as_in_the_file_with_the_mapping_as_fix(tmp_path: Path) -> None:
    log = tmp_path / "renamed.csv"
    log.write_text("\n".join([LINES[0].replace("fx_N", "Fx"), *LINES[1:50]]) + "\n")
    assert _refusal(log) == (
        f"{log}: missing force column 'fx_N' (expected fx_N, fy_N, fz_N; found time_s, x_m, y_m, z_m, Fx, "
        'fy_N, fz_N, phase); if the file names it otherwise, map it with [csv.columns] fx_N = "its name" '
        "in the config"
    )
    assert read_log(log, {"csv": {"columns": {"fx_N": "Fx"}}}).n_samples == 49


def test_units_keys_are_kinds() -> None:
    message = _refusal(SAMPLE_LOG, {"csv": {"units": {"x_m": "mm"}}})
    assert message == (
        "config [csv.units]: unknown key 'x_m'; the keys are kinds of column "
        '(time, position, joints, force), such as position = "mm"'
    )
