"""bench/segment_cpu.py: it times segment_log on a log's estimate, and its kept estimate gives
the same segments as a fresh one."""

from __future__ import annotations

import re
from pathlib import Path

from conftest import ROOT

from bench.segment_cpu import estimated, main
from impercept.segment import segment_log


def test_it_prints_the_segments_of_the_log_and_keeps_the_estimate(tmp_path: Path) -> None:
    log = ROOT / "sample_logs" / "weighing-machine.csv"
    keep = tmp_path / "est.pkl"
    fresh = estimated(log, 10, keep)  # estimated, and kept
    kept = estimated(log, 10, keep)  # read back
    assert kept is not fresh and kept.n_samples == fresh.n_samples
    a, _ = segment_log(fresh)
    b, _ = segment_log(kept)
    assert [(s.k_start, s.k_end, s.label) for s in a] == [(s.k_start, s.k_end, s.label) for s in b]
    line = main([str(log), "--repeats", "1", "--keep", str(keep)])
    m = re.fullmatch(
        r"segment_log ([\d.]+) s cpu, ([\d.]+) s wall \(least of 1, threads=1\), "
        r"(\d+) segments, ([\d,]+) samples",
        line,
    )
    assert m is not None, line
    assert int(m.group(3)) == len(a) and int(m.group(4).replace(",", "")) == fresh.n_samples
