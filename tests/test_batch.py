"""Batch analysis: discovery, names, summary.csv, up-to-date skips, interruption, executors."""

from __future__ import annotations

import csv
import dataclasses
import io
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import pytest
from click.testing import CliRunner
from conftest import ROOT

from impercept.batch import DaskExecutor, assign_names, discover_logs, run_batch, safe_name
from impercept.batch.names import MAX_NAME_BYTES
from impercept.batch.run import LOCK_NAME, SUMMARY_NAME
from impercept.cli.main import cli
from impercept.errors import ParameterError
from impercept.simulate.log import SimulatedLog
from impercept.simulate.weighing_machine import simulate_weighing_machine

CLI = [sys.executable, "-m", "impercept.cli"]
ENV = {**os.environ, "PYTHONPATH": str(ROOT)}
FILES = {"estimates.csv", "segments.csv", "phases.csv", "report.json"}  # with --no-figure


@pytest.fixture(scope="module")
def sim() -> SimulatedLog:
    return simulate_weighing_machine(1)


def short(log: SimulatedLog, n: int) -> SimulatedLog:
    """The first n samples (n from 2500: free approach, spring and bottoming out)."""
    cut = log.time_s[n - 1]
    counts = None if log.counts is None else log.counts[:n]
    return dataclasses.replace(
        log,
        time_s=log.time_s[:n],
        p_r_m=log.p_r_m[:n],
        f_N=log.f_N[:n],
        phase=log.phase[:n],
        counts=counts,
        changes=tuple(c for c in log.changes if c.t_s < cut),
    )


@pytest.fixture
def make_log(sim: SimulatedLog) -> Callable[[Path, int], Path]:
    def make(path: Path, k: int = 0) -> Path:
        path.parent.mkdir(parents=True, exist_ok=True)
        short(sim, 2500 + 50 * k).write(path)
        return path

    return make


def summary_rows(out: Path) -> list[dict[str, str]]:
    with (out / SUMMARY_NAME).open(encoding="utf-8", newline="") as fh:
        return list(csv.DictReader(fh))


def folder_rows(folder: Path) -> list[dict[str, str]]:
    with (folder / "segments.csv").open(encoding="utf-8", newline="") as fh:
        return list(csv.DictReader(fh))


def result_folders(out: Path) -> list[Path]:
    return sorted(p for p in out.iterdir() if p.is_dir() and not p.name.startswith("."))


def hidden(out: Path) -> list[str]:
    return sorted(p.name for p in out.iterdir() if p.name.startswith("."))


def assert_summary_matches_folders(out: Path) -> list[dict[str, str]]:
    """Every segment row of every result folder is in summary.csv, verbatim, and nothing else."""
    rows = summary_rows(out)
    by_log: dict[str, list[dict[str, str]]] = {}
    for row in rows:
        by_log.setdefault(row["log"], []).append(row)
    for folder in result_folders(out):
        want = folder_rows(folder)
        got = by_log.pop(folder.name)
        assert len(got) == len(want) > 0
        for g, w in zip(got, want, strict=True):
            assert g["status"] in {"ok", "skipped"} and g["error"] == ""
            assert {k: g[k] for k in w} == w
    assert all(r["status"] == "failed" for rs in by_log.values() for r in rs), by_log
    return rows


def invoke(*args: str | Path) -> tuple[int, str]:
    res = CliRunner().invoke(cli, ["analyze", *map(str, args)], catch_exceptions=False)
    return res.exit_code, res.stderr


# -- names and discovery ----------------------------------------------------------------------


@pytest.mark.parametrize(
    ("text", "want"),
    [
        ("demo", "demo"),
        ("../x", "_x"),
        ("/../../etc", "_._._etc"),
        ("..", "log"),
        (".hidden", "hidden"),
        ("name with spaces", "name_with_spaces"),
        ("Kraftmessung-Würfel 測試", "Kraftmessung-Würfel_測試"),
        ('a:b*c?"d<e>f|g\\h', "a_b_c__d_e_f_g_h"),
        ("CON", "_CON"),
        ("-rf", "rf"),
        ("", "log"),
    ],
)
def test_safe_name(text: str, want: str) -> None:
    assert safe_name(text) == want


def test_safe_name_caps_bytes_and_keeps_cut_names_distinct() -> None:
    a, b = safe_name("ü" * 300 + "a"), safe_name("ü" * 300 + "b")
    assert a != b
    assert len(a.encode()) <= MAX_NAME_BYTES and len(b.encode()) <= MAX_NAME_BYTES


def test_assign_names_resolves_collisions(tmp_path: Path) -> None:
    paths = [
        tmp_path / "day1" / "demo.csv",
        tmp_path / "day2" / "demo.csv",
        tmp_path / "x.csv",
        tmp_path / "x.bag",
        tmp_path / "a b.csv",
        tmp_path / "a_b.csv",
        tmp_path / "Case.csv",
        tmp_path / "case.csv",
        tmp_path / "solo.mcap",
    ]
    names = assign_names(paths)
    assert names[:4] == ["day1__demo", "day2__demo", "x-csv", "x-bag"]
    assert names[4:6] == ["a_b-csv", "a_b-csv-2"]  # equal after sanitising: numbered by path
    assert sorted(n.casefold() for n in names[6:8]) == ["case-csv", "case-csv-2"]
    assert names[8] == "solo"
    assert len({n.casefold() for n in names}) == len(names)
    assert assign_names(paths) == names  # deterministic


def test_discover_folders_globs_and_bags(tmp_path: Path, sim: SimulatedLog) -> None:
    logs = short(sim, 2500)
    (tmp_path / "in" / "sub").mkdir(parents=True)
    logs.write(tmp_path / "in" / "a.csv")  # and a.truth.csv, skipped
    logs.write(tmp_path / "in" / "sub" / "b.bag")
    logs.write(tmp_path / "in" / "sub" / "bag2")  # ROS 2 bag folder: one log, not its .db3
    (tmp_path / "in" / "notes.txt").write_text("not a log")
    (tmp_path / "in" / ".hidden").mkdir()
    logs.write(tmp_path / "in" / ".hidden" / "c.csv")
    out = tmp_path / "in" / "results"  # results inside the searched folder are not logs
    out.mkdir()
    (out / "estimates.csv").write_text("time_s\n")
    (tmp_path / "empty").mkdir()

    found = discover_logs([tmp_path / "in"], exclude=[out])
    rel = [log.path.relative_to(tmp_path / "in").as_posix() for log in found.logs]
    assert rel == ["a.csv", "sub/b.bag", "sub/bag2"] and not found.single

    pattern = str(tmp_path / "in" / "**" / "*.db3")  # a quoted glob; the match stands for its bag
    assert [log.path.name for log in discover_logs([pattern]).logs] == ["bag2"]
    many = discover_logs([tmp_path / "in" / "*.csv", tmp_path / "in" / "a.csv", tmp_path / "nope*"])
    assert [log.path.name for log in many.logs] == ["a.csv", "nope*"]  # each log once
    assert many.logs[1].error is not None and "no file or folder matches" in many.logs[1].error
    empty = discover_logs([tmp_path / "empty"])
    assert empty.logs[0].error is not None and "no logs in this folder" in empty.logs[0].error
    assert empty.single  # fails alone, without a summary.csv
    assert discover_logs([tmp_path / "in" / "sub" / "bag2"]).single
    assert discover_logs([tmp_path / "missing.csv"]).single  # reading it says what is wrong


# -- the batch through the CLI ----------------------------------------------------------------


def test_corrupt_log_among_good_ones(tmp_path: Path, make_log: Callable[[Path, int], Path]) -> None:
    for k in range(3):
        make_log(tmp_path / "in" / f"good{k}.csv", k)
    (tmp_path / "in" / "broken.csv").write_text("time_s,x_m,y_m\n0,1,2\n0.001,1,oops\n")
    out = tmp_path / "out"
    code, err = invoke(tmp_path / "in", "-o", out, "--no-figure")
    assert code == 1
    assert err.count("impercept: error:") == 1 and "broken.csv" in err and "Traceback" not in err
    assert [p.name for p in result_folders(out)] == ["good0", "good1", "good2"]
    for folder in result_folders(out):
        assert {p.name for p in folder.iterdir()} == FILES
    rows = assert_summary_matches_folders(out)
    bad = [r for r in rows if r["log"] == "broken"]
    assert len(bad) == 1 and bad[0]["status"] == "failed"
    assert "broken.csv" in bad[0]["error"] and bad[0]["error"] in err
    assert bad[0]["segment"] == "" and bad[0]["source"] == str(tmp_path / "in" / "broken.csv")
    assert list(rows[0])[:6] == ["log", "source", "status", "error", "warnings", "segment"]
    assert {r["log"] for r in rows} == {"broken", "good0", "good1", "good2"}
    assert hidden(out) == []  # no lock, no partial, no temporary summary left


def test_rerun_skips_up_to_date_force_redoes_touch_redoes_one(
    tmp_path: Path, make_log: Callable[[Path, int], Path]
) -> None:
    logs = [make_log(tmp_path / "in" / f"log{k}.csv", k) for k in range(3)]
    out = tmp_path / "out"

    def statuses() -> dict[str, str]:
        return {r["log"]: r["status"] for r in summary_rows(out)}

    def mtimes() -> dict[str, int]:
        return {p.name: (p / "report.json").stat().st_mtime_ns for p in result_folders(out)}

    assert invoke(tmp_path / "in", "-o", out, "--no-figure")[0] == 0
    assert set(statuses().values()) == {"ok"}
    first = mtimes()
    assert invoke(tmp_path / "in", "-o", out, "--no-figure")[0] == 0
    assert set(statuses().values()) == {"skipped"} and mtimes() == first
    assert_summary_matches_folders(out)  # skipped logs keep their segments in the summary

    os.utime(logs[1])  # touched: redone, the others not
    assert invoke(tmp_path / "in", "-o", out, "--no-figure")[0] == 0
    assert statuses() == {"log0": "skipped", "log1": "ok", "log2": "skipped"}
    assert invoke(tmp_path / "in", "-o", out, "--no-figure", "--param", "A=0.4")[0] == 0
    assert set(statuses().values()) == {"ok"}  # other parameters: other results
    second = mtimes()
    assert invoke(tmp_path / "in", "-o", out, "--no-figure", "--param", "A=0.4", "--force")[0] == 0
    assert set(statuses().values()) == {"ok"}
    assert all(mtimes()[k] > second[k] for k in second)
    assert invoke(tmp_path / "in", "-o", out, "--no-figure", "--param", "A=0.4", "--mcap-out")[0] == 0
    assert set(statuses().values()) == {"ok"}  # other write options too
    assert all((p / "results.mcap").is_file() for p in result_folders(out))

    report = json.loads((out / "log0" / "report.json").read_text())
    prov = report["provenance"]
    assert prov["input"] == str(logs[0].resolve()) and prov["size"] == logs[0].stat().st_size
    assert prov["mtime_ns"] == logs[0].stat().st_mtime_ns and prov["params"]["A"] == 0.4
    assert prov["write"]["figure"] is False and prov["write"]["mcap"] is True
    assert prov["impercept_version"]

    (out / "log2" / "report.json").write_text("{not json")  # damaged: redone
    assert invoke(tmp_path / "in", "-o", out, "--no-figure", "--param", "A=0.4", "--mcap-out")[0] == 0
    assert statuses() == {"log0": "skipped", "log1": "skipped", "log2": "ok"}


def test_hostile_names_stay_inside_out_and_never_collide(
    tmp_path: Path, make_log: Callable[[Path, int], Path], monkeypatch: pytest.MonkeyPatch
) -> None:
    work = tmp_path / "work"
    sources = [
        make_log(tmp_path / "x.bag", 0),  # given as ../x.bag from work/
        make_log(tmp_path / "x.csv", 1),
        make_log(work / "name with spaces.csv", 2),
        make_log(work / "ünï cødé 測試.csv", 3),
        make_log(work / ".leading-dot.csv", 4),
        make_log(work / "a" / "demo.csv", 5),
        make_log(work / "b" / "demo.csv", 6),
    ]
    monkeypatch.chdir(work)
    args = ["../x.bag", "../x.csv", "name with spaces.csv", "ünï cødé 測試.csv", ".leading-dot.csv"]
    args += ["a/demo.csv", str(work / "b" / "demo.csv")]
    out = tmp_path / "out"
    code, err = invoke(*args, "-o", out, "--no-figure")
    assert code == 0, err
    folders = result_folders(out)
    assert len(folders) == len(sources)
    for folder in folders:
        assert folder.resolve().parent == out.resolve()
        assert {p.name for p in folder.iterdir()} == FILES
    assert sorted(p.name for p in folders) == sorted(
        ["x-bag", "x-csv", "name_with_spaces", "ünï_cødé_測試", "leading-dot", "a__demo", "b__demo"]
    )
    assert not (tmp_path / "x").exists() and not any(tmp_path.glob("*/segments.csv"))
    rows = assert_summary_matches_folders(out)
    assert {r["source"] for r in rows} == set(args)


def test_a_link_in_outdir_pointing_elsewhere_is_not_followed(
    tmp_path: Path, make_log: Callable[[Path, int], Path]
) -> None:
    logs = [make_log(tmp_path / "in" / "evil.csv", 0), make_log(tmp_path / "in" / "fine.csv", 1)]
    out, elsewhere = tmp_path / "out", tmp_path / "elsewhere"
    out.mkdir()
    elsewhere.mkdir()
    (out / "evil").symlink_to(elsewhere, target_is_directory=True)
    code, err = invoke(*logs, "-o", out, "--no-figure")
    assert code == 1 and "would land outside" in err
    assert not any(elsewhere.iterdir()) and (out / "fine" / "segments.csv").is_file()
    assert [r["status"] for r in summary_rows(out) if r["log"] == "evil"] == ["failed"]


def test_single_log_keeps_todays_behaviour(tmp_path: Path, make_log: Callable[[Path, int], Path]) -> None:
    log = make_log(tmp_path / "one.csv", 0)
    out = tmp_path / "out"
    code, err = invoke(log, "-o", out, "--no-figure")
    assert code == 0 and err.count("\n") == 1 and ": written, " in err  # one line (test_console.py)
    assert [p.name for p in out.iterdir()] == ["one"]  # no summary.csv for one log
    code, err = invoke(log, "-o", out, "--no-figure")
    assert code == 0 and err.count("\n") == 1 and "skipped, up to date" in err
    code, err = invoke(tmp_path / "nope.csv", "-o", tmp_path / "out2")
    assert code == 1 and err.strip().endswith("no such file or folder") and not (tmp_path / "out2").exists()


def test_bad_usage_exits_2(tmp_path: Path, make_log: Callable[[Path, int], Path]) -> None:
    log = make_log(tmp_path / "one.csv", 0)
    assert invoke(log, "-o", tmp_path / "out", "--jobs", "0")[0] == 2
    with pytest.raises(ParameterError, match="cannot connect to a Dask scheduler"):
        DaskExecutor("tcp://127.0.0.1:9", timeout_s=0.5)


def test_a_second_batch_on_the_same_outdir_is_refused(
    tmp_path: Path, make_log: Callable[[Path, int], Path]
) -> None:
    logs = [make_log(tmp_path / "in" / f"log{k}.csv", k) for k in range(2)]
    out = tmp_path / "out"
    out.mkdir()
    holder = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        (out / LOCK_NAME).write_text(f"{holder.pid} {os.uname().nodename}\n")
        code, err = invoke(*logs, "-o", out, "--no-figure")
        assert code == 1 and "another impercept analyze" in err and str(holder.pid) in err
    finally:
        holder.kill()
        holder.wait()
    assert invoke(*logs, "-o", out, "--no-figure")[0] == 0  # a dead owner's lock is taken over
    assert hidden(out) == []


# -- interruption -----------------------------------------------------------------------------


def _start(args: list[str | Path], cwd: Path) -> subprocess.Popen[str]:
    return subprocess.Popen(
        [*CLI, "analyze", *map(str, args)],
        cwd=cwd,
        env=ENV,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,  # its own process group, as a shell job would be
    )


def _wait_first_result(out: Path, proc: subprocess.Popen[str], timeout_s: float = 60.0) -> None:
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        if out.is_dir() and any((p / "report.json").is_file() for p in result_folders(out)):
            return
        assert proc.poll() is None, proc.communicate()
        time.sleep(0.01)
    raise AssertionError("no result folder appeared")


@pytest.fixture
def batch_in(tmp_path: Path, make_log: Callable[[Path, int], Path]) -> Path:
    for k in range(10):
        make_log(tmp_path / "in" / f"log{k}.csv", k)
    return tmp_path / "in"


def test_sigkill_leaves_only_complete_folders_and_the_next_run_sweeps(batch_in: Path, tmp_path: Path) -> None:
    out = tmp_path / "out"
    proc = _start([batch_in, "-o", out, "--jobs", "2", "--no-figure"], tmp_path)
    _wait_first_result(out, proc)
    os.killpg(proc.pid, signal.SIGKILL)  # the batch and its workers, mid-write
    proc.communicate()
    done = result_folders(out)
    assert 0 < len(done) < 10
    for folder in done:
        assert {p.name for p in folder.iterdir()} == FILES
    rerun = subprocess.run(
        [*CLI, "analyze", batch_in, "-o", out, "--jobs", "2", "--no-figure"],
        env=ENV, capture_output=True, text=True, check=False,
    )  # fmt: skip
    assert rerun.returncode == 0, rerun.stderr
    assert hidden(out) == []  # stale .partial folders and the dead run's lock are gone
    assert len(result_folders(out)) == 10
    statuses = {r["log"]: r["status"] for r in assert_summary_matches_folders(out)}
    assert {statuses[p.name] for p in done} == {"skipped"}
    assert list(statuses.values()).count("ok") == 10 - len(done)


@pytest.mark.parametrize(("sig", "code"), [(signal.SIGTERM, 143), (signal.SIGINT, 130)])
def test_sigterm_and_ctrl_c_stop_workers_and_leave_no_partial(
    batch_in: Path, tmp_path: Path, sig: signal.Signals, code: int
) -> None:
    out = tmp_path / "out"
    proc = _start([batch_in, "-o", out, "--jobs", "2", "--no-figure"], tmp_path)
    _wait_first_result(out, proc)
    if sig == signal.SIGINT:
        os.killpg(proc.pid, sig)  # Ctrl-C: the terminal signals the whole group
    else:
        proc.send_signal(sig)  # kill PID: the batch alone
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == code, err
    assert "interrupted by" in err and "Traceback" not in err, err
    assert hidden(out) == []
    done = result_folders(out)
    assert 0 < len(done) < 10
    for folder in done:
        assert {p.name for p in folder.iterdir()} == FILES
    rows = assert_summary_matches_folders(out)  # written for what finished
    assert {r["log"] for r in rows} == {p.name for p in done}


# -- executors --------------------------------------------------------------------------------


def test_dask_local_cluster_gives_the_same_summary_as_jobs_2(batch_in: Path, tmp_path: Path) -> None:
    from dask.distributed import LocalCluster  # noqa: PLC0415

    (batch_in / "broken.csv").write_text("time_s,x_m\n0,1\n")
    logs = [*sorted(batch_in.glob("log[0-4].csv")), batch_in / "broken.csv"]
    code, _ = invoke(*logs, "-o", tmp_path / "pool", "--jobs", "2", "--no-figure")
    assert code == 1
    t0 = time.perf_counter()
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        started = time.perf_counter() - t0
        code, err = invoke(
            *logs, "-o", tmp_path / "dask", "--scheduler", cluster.scheduler_address, "--no-figure"
        )
        ran = time.perf_counter() - t0 - started
        assert code == 1, err
        report = json.loads((tmp_path / "dask" / "log0" / "report.json").read_text())
        options = report["provenance"]["write"]  # the CLI's write options, as the library takes them
        again = run_batch(logs, tmp_path / "dask", scheduler=cluster, write_options=options)
        assert again.skipped == 5 and again.failed == 1
    print(f"LocalCluster(2 processes): start {started:.2f} s, batch of {len(logs)} logs {ran:.2f} s")
    pool = (tmp_path / "pool" / SUMMARY_NAME).read_text(encoding="utf-8")
    dask = (tmp_path / "dask" / SUMMARY_NAME).read_text(encoding="utf-8")
    assert dask.replace(",skipped,", ",ok,") == pool
    assert_summary_matches_folders(tmp_path / "dask")


def test_library_run_batch_with_inline_and_process_executors(batch_in: Path, tmp_path: Path) -> None:
    logs = sorted(batch_in.glob("log[0-3].csv"))
    seen: list[str] = []
    one = run_batch(
        logs,
        tmp_path / "a",
        jobs=1,
        write_options={"figure": False, "mcap": False},
        on_result=lambda r: seen.append(r.name),
    )
    two = run_batch(logs, tmp_path / "b", jobs=2, write_options={"figure": False, "mcap": False})
    assert one.ok == two.ok == 4 and sorted(seen) == [p.stem for p in logs]
    assert one.summary_path is not None and two.summary_path is not None
    text = one.summary_path.read_text(encoding="utf-8")
    assert text == two.summary_path.read_text(encoding="utf-8")
    assert len(list(csv.reader(io.StringIO(text)))) == 1 + sum(len(r.segments) for r in one.results)


def test_stale_leftovers_are_swept(tmp_path: Path, make_log: Callable[[Path, int], Path]) -> None:
    log = make_log(tmp_path / "in" / "one.csv", 0)
    out = tmp_path / "out"
    assert invoke(tmp_path / "in", "-o", out, "--no-figure")[0] == 0
    (out / ".one.abc123.partial").mkdir()
    (out / ".one.abc123.partial" / "estimates.csv").write_text("half")
    (out / ".summary.csv.xyz.tmp").write_text("half")
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    shutil.move(out / "one", out / f".one.{dead.pid}.old")  # killed between the two renames
    code, _ = invoke(log, "-o", out, "--no-figure")
    assert code == 0 and hidden(out) == []
    assert [p.name for p in result_folders(out)] == ["one"]
    assert {p.name for p in (out / "one").iterdir()} == FILES
