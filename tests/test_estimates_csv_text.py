"""estimates.csv's text (report/files.py EstimatesCsvWriter): every double reads back bit for bit
through Python's own float() (an independent parser), extremes and signed zero included, NaN as
an empty field, the header ESTIMATE_COLUMNS; and the file does not depend on how the rows were
cut into chunks (the writer thread gets them chunk by chunk, write_estimates_csv all at once)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from impercept.report import files
from impercept.report.files import CSV_BATCH_ROWS, ESTIMATE_COLUMNS, EstimatesCsvWriter

SPECIAL = [1e-300, 5e-324, -5e-324, 2.2250738585072014e-308, -0.0, 0.0, 1.7976931348623157e308,
           -1.7976931348623157e308, np.inf, -np.inf, np.nan, 0.1, 1 / 3, 123456789.0, 1e16, 1e-5]  # fmt: skip


def _columns(n: int, seed: int) -> dict[str, np.ndarray]:
    """n rows per column: the special values, then doubles of random bit patterns (finite)."""
    rng = np.random.default_rng(seed)
    cols = {}
    for j, name in enumerate(ESTIMATE_COLUMNS):
        bits = rng.integers(0, 2**64, size=n, dtype=np.uint64).view(np.float64)
        bits[~np.isfinite(bits)] = 1.5
        bits[: len(SPECIAL)] = np.roll(SPECIAL, j)
        cols[name] = bits
    return cols


def _write(path: Path, cols: dict[str, np.ndarray], cuts: list[int]) -> bytes:
    out = EstimatesCsvWriter(path)
    for lo, hi in zip([0, *cuts], [*cuts, len(cols["time_s"])], strict=True):
        out.write_rows(np.column_stack([cols[k][lo:hi] for k in ESTIMATE_COLUMNS]))
    out.close()
    return path.read_bytes()


def test_every_double_reads_back_bit_for_bit_and_nan_is_empty(tmp_path: Path) -> None:
    cols = _columns(300, seed=1)
    lines = _write(tmp_path / "e.csv", cols, []).decode().splitlines()
    assert lines[0].split(",") == ESTIMATE_COLUMNS
    rows = [line.split(",") for line in lines[1:]]
    assert len(rows) == 300
    for j, name in enumerate(ESTIMATE_COLUMNS):
        want = cols[name]
        fields = [row[j] for row in rows]
        assert [f == "" for f in fields] == np.isnan(want).tolist()
        got = np.array([float(f) if f else np.nan for f in fields])
        assert got.view(np.int64)[~np.isnan(want)].tolist() == want.view(np.int64)[~np.isnan(want)].tolist()


def test_the_text_does_not_depend_on_the_chunks(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    batch = 64  # the writer's own batches of CSV_BATCH_ROWS rows, made small: writes span several
    assert batch < CSV_BATCH_ROWS
    monkeypatch.setattr(files, "CSV_BATCH_ROWS", batch)
    cols = _columns(3 * batch + 40, seed=2)
    whole = _write(tmp_path / "whole.csv", cols, [])
    assert whole.count(b"\n") == 1 + 3 * batch + 40
    assert _write(tmp_path / "cut.csv", cols, [1, 7, 100, 2 * batch - 1, 3 * batch + 39]) == whole
