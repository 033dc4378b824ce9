"""segment_log's CPU time in this tree against another checkout, alternately, on the logs of
bench_segmentation's Pelt line (the first 4 A held-out logs of a family; issue 11's ratio).

    python -m bench.segment_ab --other /work/main [--family mousepad-sponge] [--rounds 4] [--repeats 5]

Each round runs one fresh process per tree (this one first, then the other, alternately), each
simulating and estimating the logs, loading the compiled code with one call, then timing
``--repeats`` passes of segment_log over the logs (time.process_time; the least is kept). Printed:
each tree's least over all rounds, and other / this (above 1: this tree is faster). The
machine is shared: alternating rounds and taking the least is what makes the two comparable.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
from collections.abc import Sequence
from pathlib import Path

HERE = Path(__file__).resolve().parent.parent

WORKER = """
import sys, time
from impercept import Params, estimate
from impercept.segment import segment_log
from impercept.simulate.scenarios import suite
family, repeats, n_logs = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
res = []
for sc in list(suite(family, "small"))[1::2][:n_logs]:  # A held-out: odd positions
    sim = sc.simulate()
    p, _ = Params().for_period(float(sim.time_s[1] - sim.time_s[0]))
    res.append(estimate(sim.time_s, sim.p_r_m, sim.f_N, p))
for r in res:
    segment_log(r)
best = float("inf")
for _ in range(repeats):
    c = time.process_time()
    for r in res:
        segment_log(r)
    best = min(best, time.process_time() - c)
print(best)
"""


def _one(tree: Path, family: str, repeats: int, n_logs: int) -> float:
    env = {**os.environ, "PYTHONPATH": str(tree)}
    out = subprocess.run(
        [sys.executable, "-c", WORKER, family, str(repeats), str(n_logs)],
        cwd=tree, env=env, check=True, capture_output=True, text=True,
    )  # fmt: skip
    return float(out.stdout.split()[-1])


def main(argv: Sequence[str] | None = None) -> str:
    ap = argparse.ArgumentParser(prog="python -m bench.segment_ab", description=__doc__.split("\n")[0])
    ap.add_argument("--other", type=Path, required=True, help="the other checkout's root")
    ap.add_argument("--family", default="mousepad-sponge")
    ap.add_argument("--rounds", type=int, default=4)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--logs", type=int, default=4)
    args = ap.parse_args(argv)
    mine = other = float("inf")
    for _ in range(max(1, args.rounds)):
        mine = min(mine, _one(HERE, args.family, args.repeats, args.logs))
        other = min(other, _one(args.other.resolve(), args.family, args.repeats, args.logs))
    line = (f"{args.family}, first {args.logs} A held-out logs: segment_log {mine:.4f} s cpu here, "
            f"{other:.4f} s in {args.other} (least of {args.rounds} rounds x {args.repeats}); "
            f"other / here {other / mine:.3f}")  # fmt: skip
    print(line)
    return line


if __name__ == "__main__":
    main()
