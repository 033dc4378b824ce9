"""Batch speed: 200 simulated demonstrations with --jobs 1 vs --jobs 2, same process, in sequence.

python -m bench.bench_batch [--logs 200] [--jobs 2] [--repeat 1] [--figure]

Each log is a whole weighing-machine demonstration (seeds 0..N-1, 7.2 s at 1 kHz, as CSV) in a
temporary folder. Both runs go through impercept.batch.run_batch, as ``impercept analyze DIR
-o OUT --jobs N`` does, into fresh output folders; the worker pool's start is in the timing.
Each summary.csv is checked to hold every segment of every log, verbatim. Without --figure
the figures are not drawn (--no-figure), which leaves reading, estimation and the CSV files.
With --repeat R the two runs alternate R times and the best of each counts. The machine may be
shared: the load average printed after each run says how many other processes wanted the cores
(on 2 cores, a load above 2 besides this benchmark leaves --jobs 2 little to gain), and a
control first times a pure-Python CPU burn in 1 and in 2 processes: the best ratio any parallel
run can reach on the machine as it is at the moment.
"""

from __future__ import annotations

import argparse
import concurrent.futures
import csv
import io
import os
import shutil
import tempfile
import time
from pathlib import Path

from impercept.batch import run_batch
from impercept.pipeline import analyze_log
from impercept.simulate.weighing_machine import simulate_weighing_machine


def _simulate(args: tuple[int, Path]) -> None:
    seed, folder = args
    simulate_weighing_machine(seed).write(folder / f"wm-{seed:03d}.csv")


def _burn(n: int) -> int:
    total = 0
    for i in range(n):
        total += i * i
    return total


def _cpu_ceiling(n: int = 2_000_000, tasks: int = 8) -> float:
    """Wall time of ``tasks`` CPU burns in 2 processes over that in this one process."""
    t0 = time.perf_counter()
    for _ in range(tasks):
        _burn(n)
    serial = time.perf_counter() - t0
    with concurrent.futures.ProcessPoolExecutor(2) as pool:
        list(pool.map(_burn, [1000, 1000]))  # workers started outside the timing
        t0 = time.perf_counter()
        list(pool.map(_burn, [n] * tasks))
        return (time.perf_counter() - t0) / serial


def _check_summary(out: Path, n_logs: int) -> int:
    """summary.csv holds each result folder's segments.csv rows, in order; the segment count."""
    with (out / "summary.csv").open(encoding="utf-8", newline="") as fh:
        rows = list(csv.DictReader(fh))
    folders = sorted(p for p in out.iterdir() if p.is_dir() and not p.name.startswith("."))
    assert len(folders) == n_logs, f"{len(folders)} result folders for {n_logs} logs"
    by_log: dict[str, list[dict[str, str]]] = {}
    for row in rows:
        by_log.setdefault(row["log"], []).append(row)
    for folder in folders:
        text = (folder / "segments.csv").read_text(encoding="utf-8")
        want = list(csv.DictReader(io.StringIO(text)))
        got = by_log[folder.name]
        assert len(got) == len(want) > 0, folder.name
        for g, w in zip(got, want, strict=True):
            assert g["status"] == "ok" and {k: g[k] for k in w} == w, folder.name
    return len(rows)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--logs", type=int, default=200)
    ap.add_argument("--jobs", type=int, default=2, help="workers of the second run")
    ap.add_argument("--repeat", type=int, default=1, help="alternate the two runs this many times")
    ap.add_argument("--figure", action="store_true", help="also draw impedance.png for each log")
    args = ap.parse_args()

    tmp = Path(tempfile.mkdtemp(prefix="impercept-bench-batch-"))
    try:
        logs = tmp / "logs"
        logs.mkdir()
        t0 = time.perf_counter()
        with concurrent.futures.ProcessPoolExecutor(args.jobs) as pool:
            list(pool.map(_simulate, [(seed, logs) for seed in range(args.logs)]))
        print(f"simulated {args.logs} demonstrations in {time.perf_counter() - t0:.1f} s (not timed below)")
        analyze_log(logs / "wm-000.csv")  # numba's cache loaded outside the timing, for --jobs 1

        print(f"control: a pure CPU burn in 2 processes takes {_cpu_ceiling():.2f} of 1 process's time")
        options = {"figure": args.figure, "mcap": False}
        walls: dict[int, float] = {}
        for rep in range(args.repeat):
            for jobs in (1, args.jobs):
                out = tmp / f"out-jobs{jobs}-{rep}"
                t0 = time.perf_counter()
                report = run_batch([logs], out, jobs=jobs, write_options=options)
                wall = time.perf_counter() - t0
                walls[jobs] = min(walls.get(jobs, wall), wall)
                assert report.ok == args.logs and report.failed == 0, f"{report.failed} failed"
                segments = _check_summary(out, args.logs)
                shutil.rmtree(out)
                print(
                    f"--jobs {jobs}: {wall:7.2f} s wall, {1e3 * wall / args.logs:6.1f} ms/log, "
                    f"load {os.getloadavg()[0]:.1f}; summary.csv: {segments} segments of {args.logs} logs, "
                    "all present"
                )
        ratio = walls[args.jobs] / walls[1]
        verdict = "meets" if ratio < 0.7 else "misses"
        print(
            f"best wall: jobs1 {walls[1]:.2f} s, jobs{args.jobs} {walls[args.jobs]:.2f} s; "
            f"ratio jobs{args.jobs}/jobs1: {ratio:.3f} ({verdict} the target < 0.7 on 2 cores)"
        )
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
