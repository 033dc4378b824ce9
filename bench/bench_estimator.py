"""Estimator speed: the compiled square-root kernel vs the literal reference, same process.

python bench/bench_estimator.py [--samples 1000000] [--prefix 3000]
"""

from __future__ import annotations

import argparse
import time
import tracemalloc

import numpy as np

from bench.logs import spring_log
from impercept import Params, estimate
from impercept.estimate.estimator import ImpedanceEstimator
from impercept.estimate.reference import estimate_reference


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--samples", type=int, default=1_000_000)
    ap.add_argument("--prefix", type=int, default=3000, help="samples the reference runs on")
    args = ap.parse_args()
    params = Params()
    t, p, f = spring_log(args.samples)
    estimate(t[:100], p[:100], f[:100], params)  # compile (or load the cache) outside the timing

    best = np.inf
    for _ in range(3):
        t0 = time.perf_counter()
        res = estimate(t, p, f, params)
        best = min(best, time.perf_counter() - t0)
    fast_rate = args.samples / best
    assert res.valid[-1], "the benchmark log must give valid estimates"

    t0 = time.perf_counter()
    estimate_reference(t[: args.prefix], p[: args.prefix], f[: args.prefix], params)
    ref_rate = args.prefix / (time.perf_counter() - t0)

    # Working memory: stream the same log in chunks; the estimator's own state must stay flat.
    sizes = []
    for n in (args.samples // 10, args.samples):
        est = ImpedanceEstimator(params, 1e-3)
        for i in range(0, n, 100_000):
            est.update(p[i : min(i + 100_000, n)], f[i : min(i + 100_000, n)])
        sizes.append(est.ring_capacity)
    tracemalloc.start()
    est = ImpedanceEstimator(params, 1e-3)
    for i in range(0, args.samples, 100_000):
        est.update(p[i : i + 100_000], f[i : i + 100_000])
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()

    print(f"log: {args.samples} samples at 1 kHz, every output computed")
    print(f"fast (compiled, square-root form): {fast_rate:12,.0f} samples/s  ({best:.3f} s)")
    print(f"reference (literal, prefix {args.prefix}): {ref_rate:12,.0f} samples/s")
    print(f"ratio fast/reference: {fast_rate / ref_rate:,.0f}x")
    print(f"ring capacity after {args.samples // 10} and {args.samples} samples: {sizes[0]} / {sizes[1]}")
    print(f"peak traced memory streaming in 100k chunks: {peak / 2**20:.1f} MiB (one chunk's outputs)")


if __name__ == "__main__":
    main()
