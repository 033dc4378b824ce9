"""The command line end to end: outputs, parameters, and bad input."""

from __future__ import annotations

import csv
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import ROOT, SAMPLE_LOG

from impercept.estimate.model import ELEMENT_NAMES

CLI = [sys.executable, "-m", "impercept.cli"]


def run(*args: str | Path, cwd: Path = ROOT) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.run(
        [*CLI, *map(str, args)], cwd=cwd, capture_output=True, text=True, check=False, env=env
    )


def test_analyze_writes_interface_files(sample_results: Path, tmp_path: Path) -> None:
    folder = sample_results / "weighing-machine"  # analyze SAMPLE_LOG -o OUT, run in conftest
    assert sorted(p.name for p in folder.iterdir()) == [
        "estimates.csv",
        "impedance.png",
        "phases.csv",
        "report.json",
        "segments.csv",
    ]
    with (folder / "estimates.csv").open() as fh:
        header = next(csv.reader(fh))
        rows = sum(1 for _ in fh)
    assert header[:11] == [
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
    ]
    for name in ELEMENT_NAMES:
        assert header[header.index(name) + 1] == f"{name}_band"
    assert rows == 7201
    with (folder / "segments.csv").open() as fh:
        seg = list(csv.DictReader(fh))
    assert [s["segment"] for s in seg] == ["A", "B", "C", "D", "E"]
    assert seg[-1]["t_detected_s"] == "" and all(s["t_detected_s"] for s in seg[:-1])
    assert {"K_zz", "K_zz_band", "K_xy", "K_xy_band"} <= set(seg[0])
    report = json.loads((folder / "report.json").read_text())
    assert report["sample_period_s"] == pytest.approx(1e-3)
    assert report["parameters"]["Kv"] == 700.0
    assert len(report["detections"]) == 4
    assert set(report["detections"][0]) >= {"t_detected_s", "t_change_s"}
    # the refined segments start at the true changes (the paper's detections stay in report.json)
    starts = [float(s["t_start_s"]) for s in seg[1:]]
    truth = np.loadtxt(
        SAMPLE_LOG.with_name("weighing-machine.truth.csv"), delimiter=",", skiprows=1, usecols=0
    )
    assert np.max(np.abs(np.array(starts) - truth)) < 0.05
    assert report["segmentation"]["method"] == "refined"
    with_refinement = run("analyze", SAMPLE_LOG, "-o", tmp_path / "paper", "--param", "refine=false")
    assert with_refinement.returncode == 0, with_refinement.stderr
    with (tmp_path / "paper" / "weighing-machine" / "segments.csv").open() as fh:
        paper_starts = [float(s["t_start_s"]) for s in list(csv.DictReader(fh))[1:]]
    assert paper_starts == [d["t_change_s"] for d in report["detections"]]


def test_estimates_csv_round_trips_the_numbers(sample_results: Path) -> None:
    from impercept.pipeline import analyze_log  # noqa: PLC0415

    table = np.genfromtxt(sample_results / "weighing-machine" / "estimates.csv", delimiter=",", skip_header=1)
    res = analyze_log(SAMPLE_LOG).result
    np.testing.assert_array_equal(table[:, 11], res.element("c_x")[0])
    np.testing.assert_array_equal(table[:, 12], res.element("c_x")[1])
    k_zz = table[:, 11 + 2 * ELEMENT_NAMES.index("K_zz")]
    np.testing.assert_array_equal(k_zz, res.element("K_zz")[0])


def test_param_and_config(tmp_path: Path) -> None:
    cfg = tmp_path / "c.toml"
    cfg.write_text("[params]\nA = 0.25\nTH = 0.4\n")
    out = run("analyze", SAMPLE_LOG, "-o", tmp_path / "r", "--config", cfg, "--param", "TH=0.3")
    assert out.returncode == 0, out.stderr
    params = json.loads((tmp_path / "r" / "weighing-machine" / "report.json").read_text())["parameters"]
    assert params["A"] == 0.25 and params["TH"] == 0.3


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--param", "Kq=3"], "unknown parameter 'Kq'"),
        (["--param", "A=-1"], "A=-1.0 is out of range"),
        (["--param", "TH"], "is not NAME=VALUE"),
    ],
)
def test_bad_parameters_exit_2_with_one_line(tmp_path: Path, args: list[str], needle: str) -> None:
    out = run("analyze", SAMPLE_LOG, "-o", tmp_path, *args)
    assert out.returncode == 2
    assert needle in out.stderr and len(out.stderr.strip().splitlines()) == 1
    assert not any(tmp_path.iterdir())


GOOD_HEADER = "time_s,x_m,y_m,z_m,fx_N,fy_N,fz_N"


def _good_rows(n: int = 40) -> list[str]:
    return [f"{k * 0.001:.3f},{0.3 + 1e-4 * k},{0.1},{0.2 - 1e-4 * k},0.0,0.1,{-0.01 * k}" for k in range(n)]


def _with_row(k: int, row: str) -> str:
    """A good log with row k replaced."""
    rows = _good_rows()
    rows[k] = row
    return GOOD_HEADER + "\n" + "\n".join(rows)


def _shifted_after(k: int, dt_s: float) -> str:
    """A good log whose samples from row k on come dt_s later."""
    rows = [r.split(",", 1) for r in _good_rows()]
    shifted = [f"{float(t) + (dt_s if i >= k else 0.0):.3f},{rest}" for i, (t, rest) in enumerate(rows)]
    return GOOD_HEADER + "\n" + "\n".join(shifted)


BAD_FILES = {
    "missing-column.csv": (
        "time_s,x_m,y_m,z_m,fx_N,fy_N\n" + "\n".join(r.rsplit(",", 1)[0] for r in _good_rows()),
        ["missing-column.csv", "'fz_N'"],
    ),
    "text-in-number.csv": (_with_row(7, "0.007,0.3,abc,0.2,0,0,0"), ["column 'y_m'", "line 9", "'abc'"]),
    "nan.csv": (_with_row(20, "0.020,0.3,0.1,0.2,nan,0,0"), ["nan.csv", "column 'fx_N'", "line 22", "'nan'"]),
    "backwards.csv": (_with_row(15, "0.010,0.3,0.1,0.2,0,0,0"), ["column 'time_s'", "line 17", "backwards"]),
    "too-short.csv": (
        GOOD_HEADER + "\n" + "\n".join(_good_rows(8)) + "\n",
        ["too-short.csv", "only 8 samples", "at least 13"],
    ),
    "empty.csv": ("", ["empty.csv", "empty file"]),
    "gap.csv": (_shifted_after(20, 1.0), ["gap.csv", "gap of", "line 21", "line 22", "split the log"]),
}


@pytest.mark.parametrize("name", list(BAD_FILES))
def test_bad_csv_one_clear_line_exit_1_nothing_written(tmp_path: Path, name: str) -> None:
    text, needles = BAD_FILES[name]
    log = tmp_path / name
    log.write_text(text)
    out_dir = tmp_path / "out"
    out = run("analyze", log, "-o", out_dir)
    assert out.returncode == 1
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1, out.stderr
    assert "Traceback" not in out.stderr
    for needle in needles:
        assert needle in lines[0], f"{needle!r} not in {lines[0]!r}"
    assert not out_dir.exists() or not any(out_dir.iterdir())


def test_one_bad_log_does_not_stop_the_others(tmp_path: Path) -> None:
    bad = tmp_path / "bad.csv"
    bad.write_text("time_s,x_m\n0,1\n")
    out = run("analyze", bad, SAMPLE_LOG, "-o", tmp_path / "out")
    assert out.returncode == 1
    assert (tmp_path / "out" / "weighing-machine" / "report.json").is_file()
    assert not (tmp_path / "out" / "bad").exists()


def test_missing_file(tmp_path: Path) -> None:
    out = run("analyze", tmp_path / "nope.csv", "-o", tmp_path / "out")
    assert out.returncode == 1 and "no such file" in out.stderr


def test_simulate_writes_log_and_truth(tmp_path: Path) -> None:
    out = run("simulate", "weighing-machine", "-o", tmp_path / "wm.csv", "--seed", "3")
    assert out.returncode == 0, out.stderr
    assert out.stdout == "" and out.stderr.count("\n") == 1  # one line, piped or not (test_console.py)
    truth = (tmp_path / "wm.truth.csv").read_text().splitlines()
    assert truth[0] == "t_s,event,from,to,kind" and len(truth) == 5
    again = run("analyze", tmp_path / "wm.csv", "-o", tmp_path / "r")
    assert again.returncode == 0


def test_help_ends_with_an_example() -> None:
    for cmd in ("analyze", "simulate", "report"):
        out = run(cmd, "--help")
        assert out.returncode == 0
        assert "Example:" in out.stdout and "impercept " + cmd in out.stdout.split("Example:")[1]
