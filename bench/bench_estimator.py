"""Estimator speed: the compiled square-root kernel vs the literal reference, and vs the kernel
of an earlier commit (default 18b9544, before the kernel took one state structure), same process.

python -m bench.bench_estimator [--samples 1000000] [--prefix 3000] [--old 18b9544]

The old kernel and its estimator wrapper are read with ``git show`` into modules of a temporary
folder and timed alternately with the current ones (best of 5 each); their outputs must agree
bit for bit.
"""

from __future__ import annotations

import argparse
import importlib.util
import subprocess
import sys
import tempfile
import time
import tracemalloc
from pathlib import Path
from types import ModuleType

import numpy as np

from bench.logs import spring_log
from impercept import Params, estimate
from impercept.estimate.estimator import ImpedanceEstimator
from impercept.estimate.reference import estimate_reference
from impercept.estimate.result import EstimationResult

ROOT = Path(__file__).resolve().parents[1]


def _git_show(commit: str, path: str) -> str:
    return subprocess.run(
        ["git", "show", f"{commit}:{path}"], cwd=ROOT, capture_output=True, text=True, check=True
    ).stdout


def old_estimator(commit: str, folder: Path) -> ModuleType:
    """impercept/estimate/estimator.py of ``commit`` driving that commit's kernel.py (modules
    ``old_kernel`` and ``old_estimator`` in ``folder``; the rest of impercept is today's)."""
    mods = {}
    for name, path in (("old_kernel", "kernel.py"), ("old_estimator", "estimator.py")):
        file = folder / f"{name}.py"
        file.write_text(_git_show(commit, f"impercept/estimate/{path}"), encoding="utf-8")
        spec = importlib.util.spec_from_file_location(name, file)
        assert spec is not None and spec.loader is not None
        mod = importlib.util.module_from_spec(spec)
        sys.modules[name] = mod
        if name == "old_estimator":
            mod.__dict__["kernel"] = mods["old_kernel"]
        spec.loader.exec_module(mod)
        mods[name] = mod
    est = mods["old_estimator"]
    for const in ("IPAR", "IST", "NA", "NR"):
        setattr(est, const, getattr(mods["old_kernel"], const))
    est.kernel = mods["old_kernel"]  # type: ignore[attr-defined]
    return est


def _same(a: EstimationResult, b: EstimationResult) -> bool:
    names = ("p_m", "du", "kappa", "e", "theta_I", "band", "valid", "cond")
    same = all(np.array_equal(getattr(a, n), getattr(b, n), equal_nan=True) for n in names)
    return same and np.array_equal(a.detections.k_c, b.detections.k_c)


def old_vs_new(commit: str, t: np.ndarray, p: np.ndarray, f: np.ndarray, params: Params) -> None:
    """Time the old and the current estimator alternately on the same log; print the ratio."""
    with tempfile.TemporaryDirectory() as tmp:
        old = old_estimator(commit, Path(tmp))
        old.estimate(t[:100], p[:100], f[:100], params)  # compile outside the timing
        best = {"old": np.inf, "new": np.inf}
        res = {}
        order = [("old", old.estimate), ("new", estimate)]
        for _ in range(5):
            order.reverse()  # neither always runs first
            for name, fn in order:
                t0 = time.perf_counter()
                res[name] = fn(t, p, f, params)
                best[name] = min(best[name], time.perf_counter() - t0)
    n = t.shape[0]
    labels = {"old": f"kernel of {commit} (26 arrays + int)", "new": "kernel now (2 structures)"}
    for name, what in labels.items():
        print(f"{what:<34}: {n / best[name]:12,.0f} samples/s  ({best[name]:.3f} s)")
    print(f"ratio new/old time: {best['new'] / best['old']:.3f}  (below 1: the new one is faster)")
    print(f"outputs bit-identical: {_same(res['old'], res['new'])}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--samples", type=int, default=1_000_000)
    ap.add_argument("--prefix", type=int, default=3000, help="samples the reference runs on")
    ap.add_argument("--old", default="18b9544", help="commit whose kernel to time beside this one")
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
    if args.old:
        old_vs_new(args.old, t, p, f, params)


if __name__ == "__main__":
    main()
