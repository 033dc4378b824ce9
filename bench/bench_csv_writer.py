"""estimates.csv's writer, old and new, side by side in one process on the same rows.

    python -m bench.bench_csv_writer [--minutes 60] [--repeat 3]

The rows are the kept estimates (``--every 10``) of bench_long's cached hour-long CSV (the first
``--minutes`` of it), 71 columns. Old: Arrow's C++ CSV writer (pyarrow.csv.write_csv in batches
of 65,536 rows, the writer before this one, kept here); new: report/files.py EstimatesCsvWriter
(orjson's text and the compiled pass of report/csv_text.py). Each is timed by the CPU time of
this thread (Arrow's writer runs in the calling thread too) and the wall clock, best of
``--repeat``; both files are read back with Arrow and compared bit for bit.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from bench.bench_long import build
from impercept.estimate import estimate
from impercept.params import Params
from impercept.read import read_log
from impercept.report.files import ESTIMATE_COLUMNS, EstimatesCsvWriter, estimate_rows

ARROW_BATCH_ROWS = 1 << 16


def arrow_writer(path: Path, rows: NDArray[np.float64]) -> None:
    """The old estimates.csv writer: header, then Arrow's write_csv of each batch's columns."""
    import pyarrow as pa  # noqa: PLC0415
    import pyarrow.csv as pacsv  # noqa: PLC0415

    opts = pacsv.WriteOptions(include_header=False, batch_size=8192)
    with path.open("wb") as fh:
        fh.write((",".join(ESTIMATE_COLUMNS) + "\n").encode())
        for lo in range(0, rows.shape[0], ARROW_BATCH_ROWS):
            part = rows[lo : lo + ARROW_BATCH_ROWS]
            cols = {k: pa.array(part[:, j], from_pandas=True) for j, k in enumerate(ESTIMATE_COLUMNS)}
            pacsv.write_csv(pa.table(cols), fh, opts)


def new_writer(path: Path, rows: NDArray[np.float64]) -> None:
    out = EstimatesCsvWriter(path)
    try:
        out.write_rows(rows)
    finally:
        out.close()


def read_back(path: Path) -> NDArray[np.float64]:
    import pyarrow.csv as pacsv  # noqa: PLC0415

    table = pacsv.read_csv(path, convert_options=pacsv.ConvertOptions(strings_can_be_null=True))
    assert table.column_names == ESTIMATE_COLUMNS
    cols = [table.column(k).to_numpy(zero_copy_only=False) for k in ESTIMATE_COLUMNS]
    return np.column_stack(cols).astype(np.float64)


def best(func: Callable[[], None], repeat: int) -> tuple[float, float]:
    """(CPU s of this thread, wall s), each the least of ``repeat`` runs."""
    cpu, wall = [], []
    for _ in range(repeat):
        c0, w0 = time.thread_time(), time.perf_counter()
        func()
        cpu.append(time.thread_time() - c0)
        wall.append(time.perf_counter() - w0)
    return min(cpu), min(wall)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--minutes", type=float, default=60.0)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    rec = read_log(build(60.0, ("csv",))["csv"])
    n = min(rec.n_samples, round(args.minutes * 60 / rec.period_s) + 1)
    params = Params().for_period(rec.period_s)[0]
    rows = estimate_rows(estimate(rec.time_s[:n], rec.p_r_m[:n], rec.f_N[:n], params, every=10))
    print(f"{rows.shape[0]:,} rows x {rows.shape[1]} columns ({np.isnan(rows).sum():,} NaN)")
    with tempfile.TemporaryDirectory() as tmp:
        paths = {"old": Path(tmp) / "arrow.csv", "new": Path(tmp) / "new.csv"}
        writers = {"old": arrow_writer, "new": new_writer}
        new_writer(paths["new"], rows[:10])  # the compiled pass loaded
        times = {k: best(lambda k=k: writers[k](paths[k], rows), args.repeat) for k in ("old", "new")}  # type: ignore[misc]
        sizes = {k: p.stat().st_size for k, p in paths.items()}
        same = {k: np.array_equal(read_back(p), rows, equal_nan=True) for k, p in paths.items()}
        bits = np.array_equal(read_back(paths["new"]).view(np.int64), rows.view(np.int64))
    for key, label in (("old", "Arrow write_csv"), ("new", "orjson + pass")):
        cpu, wall = times[key]
        print(f"  {label:<16} {cpu:6.2f} s cpu {wall:6.2f} s wall  {sizes[key] / 2**20:7.1f} MiB  "
              f"reads back equal: {same[key]}")  # fmt: skip
    (cpu_new, wall_new), (cpu_old, wall_old) = times["new"], times["old"]
    print(f"new / old: {cpu_new / cpu_old:.2f}x cpu, {wall_new / wall_old:.2f}x wall; "
          f"new reads back bit for bit: {bits}")  # fmt: skip


if __name__ == "__main__":
    main()
