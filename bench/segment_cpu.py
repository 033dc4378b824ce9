"""segment_log's CPU time on one log, apart from the rest of analyze (issue 15's hour-long CSV).

    python -m bench.segment_cpu LOG [--every 10] [--repeats 2] [--keep /tmp/estimated.pkl] [--threads 1]

Reads the log as analyze does, estimates it once (keeping every N-th on-line row, as
``analyze --every N``; ``--keep``: the estimate pickled there, and read back from there next
time), calls segment_log once to load the compiled code, then prints the least CPU time
(time.process_time) of ``--repeats`` calls, the least wall time, and the number of segments
(``--threads 2``: segment_log's second thread, as ``impercept analyze`` of one log). The hour-long CSV's
estimate takes longer than its segmentation, so comparing two trees alternately on one
pickled estimate is quicker than bench_long.
"""

from __future__ import annotations

import argparse
import pickle
import time
from collections.abc import Sequence
from pathlib import Path

from impercept import Params, estimate
from impercept.estimate.result import EstimationResult
from impercept.read import read_log
from impercept.segment import segment_log


def estimated(path: Path, every: int, keep: Path | None) -> EstimationResult:
    """The log's on-line estimate (from ``keep`` if it holds one)."""
    if keep is not None and keep.exists():
        with keep.open("rb") as f:
            got: EstimationResult = pickle.load(f)  # a file this script wrote
        return got
    rec = read_log(path, {})
    params, _ = Params().for_period(rec.period_s)
    res = estimate(rec.time_s, rec.p_r_m, rec.f_N, params, every=every)
    if keep is not None:
        with keep.open("wb") as f:
            pickle.dump(res, f, protocol=5)
    return res


def main(argv: Sequence[str] | None = None) -> str:
    ap = argparse.ArgumentParser(prog="python -m bench.segment_cpu", description=__doc__.split("\n")[0])
    ap.add_argument("log", type=Path)
    ap.add_argument("--every", type=int, default=10)
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--keep", type=Path, default=None)
    ap.add_argument("--threads", type=int, default=1)
    args = ap.parse_args(argv)
    res = estimated(args.log, args.every, args.keep)
    segment_log(res, threads=args.threads)  # the compiled code loaded, the memory it touches first touched
    best = float("inf")
    wall = float("inf")
    n = 0
    for _ in range(max(1, args.repeats)):
        c0, w0 = time.process_time(), time.perf_counter()
        segs, _ = segment_log(res, threads=args.threads)
        best = min(best, time.process_time() - c0)
        wall = min(wall, time.perf_counter() - w0)
        n = len(segs)
    runs = max(1, args.repeats)
    line = (f"segment_log {best:.2f} s cpu, {wall:.2f} s wall (least of {runs}, threads={args.threads}), "
            f"{n} segments, {res.n_samples:,} samples")
    print(line)
    return line


if __name__ == "__main__":
    main()
