"""bench/long_phases.py (bench_long's CPU time per phase of analyze): every phase it names is one
the pipeline runs, and the phases add up to no more than the process's CPU time."""

from __future__ import annotations

import re
import subprocess
import sys

from conftest import ROOT

from bench.long_phases import PHASES


def test_every_phase_is_timed_and_they_fit_in_the_process() -> None:
    log = ROOT / "sample_logs" / "weighing-machine.csv"
    lines = subprocess.run(
        [sys.executable, "-m", "bench.long_phases", str(log), "--every", "10"],
        capture_output=True, text=True, cwd=ROOT, check=True,
    ).stdout.strip().splitlines()  # fmt: skip
    out, spans = lines[-2], lines[-1]
    head, tail = out.removeprefix("cpu s by phase: ").split("; ")
    times = {label: float(v) for label, v in (part.rsplit(" ", 1) for part in head.split(", "))}
    # a phase that was never called (a name the pipeline no longer uses) would be missing
    threads = ["estimates.csv (thread)", "warm estimator (thread)"]
    assert sorted(times) == sorted(["imports", *(label for _, label in PHASES), *threads])
    assert all(v >= 0.0 for v in times.values())
    m = re.fullmatch(r"main thread ([\d.]+), others ([\d.]+) \(process ([\d.]+) cpu, ([\d.]+) wall\)", tail)
    assert m is not None, tail
    main, others, process = (float(m.group(i)) for i in (1, 2, 3))
    # every figure is printed to 0.1 s, so each sum can be off by 0.05 s per term it adds
    summed = [v for k, v in times.items() if "thread" not in k]
    assert abs(main - sum(summed)) <= 0.05 * (len(summed) + 1) + 1e-9
    assert abs(main + others - process) <= 0.15 + 1e-9
    assert times["estimates.csv (thread)"] + times["warm estimator (thread)"] <= others + 0.1
    # the wall line: the main thread's phases one after the other, from the imports on
    main_spans = spans.removeprefix("wall s from start: ").split(" | ")[0].split(", ")
    labels = [part.rsplit(" ", 1)[0] for part in main_spans]
    assert labels[:3] == ["imports", "read", "estimate"] and "wait estimates.csv" in labels
    ends = [float(x) for part in main_spans for x in part.rsplit(" ", 1)[1].split("-")]
    assert ends == sorted(ends)
