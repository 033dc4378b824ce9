"""Outputs for long logs: estimates at every N-th sample, estimates.parquet with every sample."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
from click.testing import CliRunner
from conftest import SAMPLE_LOG

from impercept.cli.main import cli
from impercept.estimate.model import ELEMENT_NAMES
from impercept.pipeline import analyze_log


def _rows(path: Path) -> list[dict[str, str]]:
    with path.open(newline="") as fh:
        return list(csv.DictReader(fh))


def test_every_and_parquet(tmp_path: Path) -> None:
    out = CliRunner().invoke(
        cli, ["analyze", str(SAMPLE_LOG), "-o", str(tmp_path / "thin"), "--every", "10", "--parquet", "-q"]
    )
    assert out.exit_code == 0, out.output
    full = analyze_log(SAMPLE_LOG).result
    folder = tmp_path / "thin" / "weighing-machine"
    est = np.genfromtxt(folder / "estimates.csv", delimiter=",", names=True)
    assert est.shape == (721,)
    np.testing.assert_array_equal(est["time_s"], full.time_s[::10])
    np.testing.assert_array_equal(est["K_zz"], full.element("K_zz")[0][::10])
    table = pq.read_table(folder / "estimates.parquet")
    assert table.num_rows == full.n_samples
    for name in ("time_s", "e", *ELEMENT_NAMES[::7]):
        got = table.column(name).to_numpy(zero_copy_only=False).astype(np.float64)
        want = full.element(name)[0] if name in ELEMENT_NAMES else getattr(full, name)
        np.testing.assert_array_equal(got, want)  # nulls read back as NaN where not valid
    assert table.column("K_zz").null_count == int(np.count_nonzero(~full.valid))
    assert json.loads((folder / "report.json").read_text())["counts"]["samples"] == 7201
    # segments are found at full rate whatever --every is
    thin_segments = _rows(folder / "segments.csv")
    assert (
        CliRunner().invoke(cli, ["analyze", str(SAMPLE_LOG), "-o", str(tmp_path / "full"), "-q"]).exit_code
        == 0
    )
    full_segments = _rows(tmp_path / "full" / "weighing-machine" / "segments.csv")
    assert [r["t_start_s"] for r in thin_segments] == [r["t_start_s"] for r in full_segments]
    assert [r["K_zz"] for r in thin_segments] == [r["K_zz"] for r in full_segments]


def test_figure_of_a_long_log_is_thinned() -> None:
    analysis = analyze_log(SAMPLE_LOG)
    data = analysis.figure_data(max_points=1000)
    assert 900 <= data.time_s.shape[0] <= 1000
    value, band = data.elements["K_zz"]
    assert value.shape == band.shape == data.time_s.shape
    np.testing.assert_array_equal(data.time_s, analysis.result.time_s[:: -(-7201 // 1000)])


def test_every_in_the_config_file(tmp_path: Path) -> None:
    cfg = tmp_path / "c.toml"
    cfg.write_text("[output]\nevery = 100\n")
    out = CliRunner().invoke(
        cli, ["analyze", str(SAMPLE_LOG), "-o", str(tmp_path), "--config", str(cfg), "-q"]
    )
    assert out.exit_code == 0, out.output
    assert len(_rows(tmp_path / "weighing-machine" / "estimates.csv")) == 73
    cfg.write_text("[output]\nevery = 0\n")
    bad = CliRunner().invoke(
        cli, ["analyze", str(SAMPLE_LOG), "-o", str(tmp_path / "b"), "--config", str(cfg)]
    )
    assert bad.exit_code != 0 and "every = 0" in bad.output
