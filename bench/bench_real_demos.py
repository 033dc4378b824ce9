"""The shared real wiping demonstrations as a check (never tuned on): contact edges found and
boundaries per contact, for the paper's on-line detections and the refined segments.

python -m bench.bench_real_demos [--param NAME=VALUE ...] [--markdown docs/generated/real-demos.md]

The table and the totals are printed and, with the shipped defaults (no --param), written to
docs/generated/real-demos.md, which docs/segmentation.md includes (``make docs``).

Contact edges come from the force alone, independently of the estimator (bench/real_edges.py,
the one ruler bench_phases and tests/test_real_demos.py use too): the tool is in contact where fz
is more than 8 N below its lifted-off value (the larger median of fz over the log's first and last
0.5 s; the totals also by the last 0.5 s alone, the rule until 2026-12-15); runs of
contact closer than 1 s are one contact, contacts shorter than 0.5 s are dropped; each contact
has an onset and a release. An edge counts as found when a boundary lies within 0.5 s of it; an
edge before the sensor comes alive (rim-4 repeats one value for its first 3.9 s), or the end of a
contact still on at the log's last sample, is not counted.
"Boundaries per contact" counts every boundary from 0.5 s before an onset to 0.5 s after its
release (the two edges included: 2 is perfect). The live demonstrations are the six whose
sensor is neither flat-lined (fender-2) nor sample-and-hold over 90% of samples (fender-1, rim-5).
"""

from __future__ import annotations

import argparse
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from bench.real_edges import DATA, DEMOS, RULERS, TOLERANCE_S, contacts, counted_edges
from impercept import Params, estimate
from impercept.params import parse_param_overrides
from impercept.read import read_log
from impercept.read.records import Recording
from impercept.segment import segment_log

GENERATED = Path(__file__).resolve().parents[1] / "docs" / "generated" / "real-demos.md"


def measure(
    rec: Recording, boundaries_s: NDArray[np.float64], ruler: str = RULERS[0]
) -> tuple[int, int, int, int, int]:  # fmt: skip
    """(edges found, edges, boundaries around contacts, contacts, most boundaries around one contact)."""
    on, off = counted_edges(rec, ruler)
    edges = [*on, *off]
    found = sum(int(boundaries_s.size > 0 and np.min(np.abs(boundaries_s - e)) <= TOLERANCE_S) for e in edges)
    cs = contacts(rec, ruler)
    near = [int(np.count_nonzero((boundaries_s >= a - TOLERANCE_S) & (boundaries_s <= b + TOLERANCE_S)))
            for a, b in cs]  # fmt: skip
    return found, len(edges), sum(near), len(cs), max(near, default=0)


def main(argv: Sequence[str] | None = None, out: Callable[[str], None] = print) -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--param", action="append", default=[])
    ap.add_argument(
        "--markdown", default=None, help="write the table here (default: docs/generated/real-demos.md "
        "when no --param is given, nowhere otherwise; '' for nowhere)",
    )  # fmt: skip
    args = ap.parse_args(argv)
    markdown = args.markdown if args.markdown is not None else ("" if args.param else str(GENERATED))
    lines: list[str] = []
    show = out

    def out(line: str) -> None:
        lines.append(line)
        show(line)

    base = Params.from_mapping(parse_param_overrides(args.param))
    totals = {(r, k): np.zeros(5, int) for r in RULERS for k in ("on-line", "refined")}
    out("| demonstration | contacts | on-line: edges found, boundaries/contact | refined: same |")
    out("| --- | --- | --- | --- |")
    for name in DEMOS:
        rec = read_log(DATA / f"wiping-{name}.csv")
        params, _ = base.for_period(rec.period_s)
        res = estimate(rec.time_s, rec.p_r_m, rec.f_N, params)
        segments, _ = segment_log(res)
        refined = np.array([s.t_start_s for s in segments[1:]])
        online = rec.time_s[res.detections.kappa]
        cells = []
        for ruler in RULERS:
            for key, b in (("on-line", online), ("refined", refined)):
                m = np.array(measure(rec, b, ruler))
                tot = totals[ruler, key]
                tot[:4] += m[:4]
                tot[4] = max(tot[4], m[4])
                if ruler == RULERS[0]:
                    cells.append(f"{m[0]} of {m[1]}, {m[2] / max(m[3], 1):.1f}")
        out(f"| wiping-{name} | {len(contacts(rec))} | {cells[0]} | {cells[1]} |")
    for (ruler, key), m in totals.items():
        out(
            f'{key}, ruler "{ruler}": {m[0]} of {m[1]} edges within {TOLERANCE_S} s '
            f"({m[0] / max(m[1], 1):.0%}), {m[2]} boundaries around {m[3]} contacts "
            f"({m[2] / max(m[3], 1):.1f} per contact, at most {m[4]})"
        )
    if markdown:
        head = (
            "Written by `python -m bench.bench_real_demos` (shipped defaults): the shared real wiping "
            "demonstrations with a live sensor, contact edges from the force alone (bench/real_edges.py; "
            f'the table by the ruler "{RULERS[0]}", the totals by both), within {TOLERANCE_S} s; '
            "never tuned on.\n\n"
        )
        table = [ln for ln in lines if ln.startswith("|")]
        totals_md = [f"- {ln}" for ln in lines if not ln.startswith("|")]
        path = Path(markdown)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(head + "\n".join(table) + "\n\n" + "\n".join(totals_md) + "\n", encoding="utf-8")


if __name__ == "__main__":
    main()
