"""What the commands say on stderr when it is not a terminal (a script, CI, a scheduler): one
line per log (written / replaced / skipped as up to date, its segments, its folder), a tally for
several logs, nothing but errors with -q; and a second input of the same name never replaces
the first one's folder. Every command runs in a subprocess with stderr captured (a pipe)."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

from conftest import ROOT, SAMPLE_LOG

CLI = [sys.executable, "-m", "impercept.cli"]
SAMPLES = ROOT / "sample_logs"


def run(*args: str | Path) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.run(
        [*CLI, *map(str, args)], cwd=ROOT, capture_output=True, text=True, check=False, env=env
    )


def lines(out: subprocess.CompletedProcess[str]) -> list[str]:
    return out.stderr.strip().splitlines()


def test_one_log_says_written_then_skipped_then_replaced(tmp_path: Path) -> None:
    res = tmp_path / "res"
    first = run("analyze", SAMPLE_LOG, "-o", res, "--no-figure")
    assert first.returncode == 0, first.stderr
    assert lines(first) == [
        f"{SAMPLE_LOG}: written, 5 segments (7201 samples at 1000 Hz, 4 on-line detections) "
        f"-> {res / 'weighing-machine'}"
    ]
    again = run("analyze", SAMPLE_LOG, "-o", res, "--no-figure")
    assert lines(again) == [
        f"{SAMPLE_LOG}: skipped, up to date, 5 segments -> {res / 'weighing-machine'} (--force redoes it)"
    ]
    changed = run("analyze", SAMPLE_LOG, "-o", res, "--no-figure", "--param", "A=0.6")
    (line,) = lines(changed)
    assert line.startswith(f"{SAMPLE_LOG}: replaced, ") and line.endswith(f"-> {res / 'weighing-machine'}")
    assert json.loads((res / "weighing-machine" / "report.json").read_text())["parameters"]["A"] == 0.6
    quiet = run("analyze", SAMPLE_LOG, "-o", res, "--no-figure", "--force", "-q")
    assert quiet.returncode == 0 and quiet.stderr == "" and quiet.stdout == ""


def test_same_name_from_another_input_keeps_both(tmp_path: Path) -> None:
    """weighing-machine.mcap, then weighing-machine.bag, into one OUTDIR in two calls."""
    res = tmp_path / "res"
    mcap, bag = SAMPLES / "weighing-machine.mcap", SAMPLES / "weighing-machine.bag"
    assert run("analyze", mcap, "-o", res, "--no-figure").returncode == 0
    out = run("analyze", bag, "-o", res, "--no-figure")
    assert out.returncode == 0, out.stderr
    assert lines(out)[-1].endswith(f"-> {res / 'weighing-machine-bag'}"), out.stderr
    sources = {p.name: json.loads((p / "report.json").read_text())["source"] for p in res.iterdir()}
    assert sources == {"weighing-machine": str(mcap), "weighing-machine-bag": str(bag)}
    # each input finds its own folder again: both up to date, nothing renamed further
    for log, name in ((mcap, "weighing-machine"), (bag, "weighing-machine-bag")):
        (line,) = lines(run("analyze", log, "-o", res, "--no-figure"))
        assert "skipped, up to date" in line and line.split(" -> ")[1].startswith(str(res / name))
    # a folder that is not impercept's is never replaced either
    foreign = tmp_path / "other"
    (foreign / "weighing-machine").mkdir(parents=True)
    (foreign / "weighing-machine" / "notes.txt").write_text("mine\n")
    out = run("analyze", SAMPLE_LOG, "-o", foreign, "--no-figure")
    assert out.returncode == 0 and lines(out)[-1].endswith(f"-> {foreign / 'weighing-machine-csv'}")
    assert (foreign / "weighing-machine" / "notes.txt").read_text() == "mine\n"


def test_batch_one_line_per_log_and_a_tally(tmp_path: Path) -> None:
    logs = tmp_path / "logs"
    logs.mkdir()
    for name in ("a.csv", "b.csv"):
        shutil.copy(SAMPLE_LOG, logs / name)
    (logs / "bad.csv").write_text("time_s,x_m\n0,1\n")
    res = tmp_path / "res"
    out = run("analyze", logs, "-o", res, "--no-figure", "--jobs", "2")
    assert out.returncode == 1
    got = lines(out)
    assert len(got) == 4, out.stderr
    assert sum(line.startswith("impercept: error: ") and "bad.csv" in line for line in got) == 1
    for name in ("a", "b"):
        assert sum(f"{name}.csv: written, 5 segments" in line and line.endswith(str(res / name))
                   for line in got) == 1  # fmt: skip
    assert got[-1] == f"3 logs: 2 ok, 1 failed, 0 skipped -> {res / 'summary.csv'}"
    again = lines(run("analyze", logs, "-o", res, "--no-figure"))
    assert again[-1] == f"3 logs: 0 ok, 1 failed, 2 skipped -> {res / 'summary.csv'}"
    assert sum("skipped, up to date" in line for line in again) == 2
    quiet = run("analyze", logs, "-o", res, "--no-figure", "-q")
    assert quiet.returncode == 1 and len(lines(quiet)) == 1 and "bad.csv" in quiet.stderr


def test_simulate_plot_tune_say_what_they_wrote(tmp_path: Path) -> None:
    log = tmp_path / "wm.csv"
    sim = run("simulate", "weighing-machine", "-o", log, "--seed", "3")
    assert sim.returncode == 0 and sim.stdout == ""
    assert lines(sim) == [
        f"weighing-machine (seed 3, 1000 Hz): written, 7201 samples, 4 true changes -> {log} "
        f"(truth: {tmp_path / 'wm.truth.csv'})"
    ]
    assert run("simulate", "weighing-machine", "-o", log, "-q").stderr == ""
    res = tmp_path / "res"
    assert run("analyze", log, "-o", res, "--no-figure").returncode == 0
    plot = run("plot", res / "wm", "--elements", "K_zz", "--from", "2", "--to", "5", "-o", tmp_path / "z.png")
    assert plot.returncode == 0
    assert lines(plot) == [f"{res / 'wm'}: figure of K_zz, 2 to 5 s -> {tmp_path / 'z.png'}"]
    assert (tmp_path / "z.png").stat().st_size > 0
    assert run("plot", res / "wm", "-q").stderr == ""
    tune = run("tune", log, "--sweeps", "1", "--param", "A=0.3", "-o", tmp_path / "t.toml")
    assert tune.returncode == 0, tune.stderr
    (line,) = lines(tune)  # no trial-by-trial progress when stderr is not a terminal
    assert line.startswith("tuned on 1 log: F1 ") and line.endswith(f"trials) -> {tmp_path / 't.toml'}")
    assert (tmp_path / "t.toml").is_file()
