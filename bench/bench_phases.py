"""Contact phases (phases.csv) against the truth: simulated onsets and releases within 0.15 s,
tuned-on and held-out seeds side by side, and the real wiping demonstrations within 0.5 s.

python -m bench.bench_phases [--held-out full|small] [--no-real] [--c-takes 12]
    [--out docs/generated/phases.md]

Simulated truth: an onset is a constraint change from a free phase (true stiffness 0) to a
contact, a release the reverse; an edge is found when a contact phase starts (ends) within
0.15 s of it, each phase edge matched to one true edge at most. The PhaseParams defaults were
chosen on the tuned-on seeds only: the first 12 scenarios of each family of the small suite.
Held out: every scenario of the full suite (100 per family) whose seed is not among those.
Simulator family B (impercept/simulate/family_b, written independently for issue 11: penalty
contact, LuGre friction, a hysteretic sponge, an impedance hand, a drifting quantised sensor):
24 takes per experiment, all held out. Simulator family C (impercept/simulate/family_c: rigid
LCP contacts, Coulomb-Stribeck friction, a Kelvin-Voigt exponential sponge, encoder positions, a
low-passed sensor, 100 Hz to 1 kHz; the held-out set nobody tunes on): --c-takes per experiment.

Real demonstrations (../shared/data/real-demos, the six with a live sensor): contacts from the
force alone by the project's one ruler (bench/real_edges.py, as bench_real_demos and
tests/test_real_demos.py), 0.5 s tolerance, next to the final
segments' boundaries (any boundary within 0.5 s of the edge); "one phase per contact": every
force-derived contact overlaps exactly one contact phase and no contact phase two contacts.
Never tuned on.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from bench.real_edges import DATA, DEMOS, RULERS, contacts, contacts_of, counted_edges
from impercept import Params, estimate
from impercept.errors import ImperceptError
from impercept.read import read_log
from impercept.read.levels import force_noise
from impercept.segment import segment_log
from impercept.segment.phases import Phase, PhaseParams, find_phases
from impercept.segment.score import match_boundaries
from impercept.simulate.family_b.experiments import B_FAMILIES, suite_b
from impercept.simulate.family_c.experiments import C_FAMILIES, suite_c
from impercept.simulate.hand_wiping import hand_wiping, random_strokes, raster_wiping
from impercept.simulate.log import SimulatedLog
from impercept.simulate.scenarios import FAMILIES, suite

SIM_TOL_S = 0.15
REAL_TOL_S = 0.5
TUNED = 12
B_TAKES = 24
C_TAKES = 12
ROOT = Path(__file__).resolve().parent.parent
REAL = DATA


@dataclasses.dataclass
class Tally:
    found: int = 0
    edges: int = 0
    false: int = 0
    logs: int = 0

    def add(self, other: Tally) -> None:
        self.found += other.found
        self.edges += other.edges
        self.false += other.false
        self.logs += other.logs

    @property
    def rate(self) -> float:
        return self.found / self.edges if self.edges else math.nan

    def cell(self) -> str:
        return f"{self.rate:.3f} ({self.found}/{self.edges}, {self.false} false, {self.logs} logs)"


def match(true_s: Sequence[float], found_s: Sequence[float], tol_s: float) -> tuple[int, int]:
    """(true edges matched, found edges left over): segment.score's matching, nearest pairs
    first, each edge used once."""
    m = match_boundaries(found_s, true_s, tolerance_s=tol_s)
    matched = sum(j >= 0 for j in m.matched_change)
    return matched, len(found_s) - matched


def true_edges(sim: SimulatedLog) -> tuple[list[float], list[float]]:
    """(onsets, releases) [s]: constraint changes from free (stiffness 0) to contact and back."""
    k = sim.phase_stiffness_N_per_m
    onsets, releases = [], []
    for c in sim.constraint_changes:
        free_from, free_to = k[c.from_phase] == 0.0, k[c.to_phase] == 0.0
        if free_from and not free_to:
            onsets.append(c.t_s)
        elif free_to and not free_from:
            releases.append(c.t_s)
    return onsets, releases


def phases_of(time_s: np.ndarray, p_r_m: np.ndarray, f_N: np.ndarray, prm: PhaseParams) -> tuple[Phase, ...]:
    """Estimate, segment and group, as analyze does (parameters derived for the sample period)."""
    used, _ = Params().for_period(float(time_s[1] - time_s[0]))
    res = estimate(time_s, p_r_m, f_N, used)
    segments, _ = segment_log(res)
    return find_phases(time_s, f_N, segments, force_noise(f_N), kv=used.Kv, a_param=used.A, params=prm)


def score_sim(sim: SimulatedLog, prm: PhaseParams) -> Tally:
    phases = phases_of(sim.time_s, sim.p_r_m, sim.f_N, prm)
    contact = [p for p in phases if p.is_contact]
    on, off = true_edges(sim)
    n1, f1 = match(on, [p.t_start_s for p in contact if p.k_start > 0], SIM_TOL_S)
    n2, f2 = match(off, [p.t_end_s for p in contact if p.k_end < sim.time_s.shape[0] - 1], SIM_TOL_S)
    return Tally(n1 + n2, len(on) + len(off), f1 + f2, 1)


def sim_table(held_out: str, prm: PhaseParams, c_takes: int = C_TAKES) -> list[tuple[str, str, Tally, Tally]]:
    """(simulator, experiment, tuned-on tally, held-out tally) rows."""
    rows = []
    for fam in FAMILIES:
        tuned_sc = suite(fam, "small")[:TUNED]
        seeds = {s.seed for s in tuned_sc}
        held_sc = [s for s in suite(fam, held_out) if s.seed not in seeds]
        tuned, held = Tally(), Tally()
        for sc in tuned_sc:
            tuned.add(score_sim(sc.simulate(), prm))
        for sc in held_sc:
            held.add(score_sim(sc.simulate(), prm))
        rows.append(("A", fam, tuned, held))
    for fam in B_FAMILIES:  # never tuned on: all held out
        held = Tally()
        for scb in suite_b(fam, B_TAKES):
            held.add(score_sim(scb.simulate(), prm))
        rows.append(("B", fam, Tally(), held))
    for fam in C_FAMILIES:  # the held-out family nobody tunes on
        held = Tally()
        for scc in suite_c(fam, c_takes):
            held.add(score_sim(scc.simulate(), prm))
        rows.append(("C (held-out)", fam, Tally(), held))
    return rows


@dataclasses.dataclass
class RealRow:
    name: str
    contacts: int
    phases: int
    edges: int
    found_phases: int
    found_segments: int
    false_phase_edges: int
    one_per_contact: bool


def score_real(path: Path, prm: PhaseParams, rulers: Sequence[str] = RULERS) -> list[RealRow] | None:
    """One live demonstration's row by each of ``rulers`` (the project's force-derived rulers,
    bench/real_edges.py), from one analysis; None where the reader refuses it."""
    try:
        rec = read_log(path)
    except ImperceptError:
        return None
    used, _ = Params().for_period(rec.period_s)
    res = estimate(rec.time_s, rec.p_r_m, rec.f_N, used)
    segments, _ = segment_log(res)
    phases = find_phases(rec.time_s, rec.f_N, segments, force_noise(rec.f_N), kv=used.Kv, a_param=used.A,
                         params=prm)  # fmt: skip
    contact = [p for p in phases if p.is_contact]
    last = rec.time_s.shape[0] - 1
    bounds = np.array([s.t_start_s for s in segments[1:]])
    rows = []
    for ruler in rulers:
        on, off = counted_edges(rec, ruler)
        n1, f1 = match(on, [p.t_start_s for p in contact if p.k_start > 0], REAL_TOL_S)
        n2, f2 = match(off, [p.t_end_s for p in contact if p.k_end < last], REAL_TOL_S)
        seg_found = sum(
            int(bounds.size > 0 and float(np.min(np.abs(bounds - e))) <= REAL_TOL_S) for e in [*on, *off]
        )
        truth = contacts(rec, ruler)
        per_contact = [sum(_overlaps(a, b, p.t_start_s, p.t_end_s) for p in contact) for a, b in truth]
        per_phase = [sum(_overlaps(a, b, p.t_start_s, p.t_end_s) for a, b in truth) for p in contact]
        one = all(c == 1 for c in per_contact) and all(c <= 1 for c in per_phase)
        rows.append(
            RealRow(path.stem, len(truth), len(contact), len(on) + len(off), n1 + n2, seg_found, f1 + f2, one)
        )
    return rows


def _overlaps(a0: float, a1: float, b0: float, b1: float) -> bool:
    return min(a1, b1) > max(a0, b0)


HAND_SEEDS = {"developed on": range(0, 24), "held out": range(100, 124)}
"""Seeds of the simulated hand-guided demonstrations (simulate/hand_wiping.py): the constants
were chosen on the first set only."""
RASTER_SEEDS = {"developed on": range(0, 12), "held out": range(100, 112)}
"""Seeds of the simulated rastering demonstrations (hand_wiping.raster_wiping), split as HAND_SEEDS."""


def score_hand(seed: int, prm: PhaseParams, raster: bool = False) -> np.ndarray:
    """(edges found by phases, edges, found by segment boundaries, boundaries around contacts,
    contacts, 1 if one phase per contact, the most boundaries around one contact) of one
    simulated hand-guided demonstration, against the project's ruler on its noiseless force,
    within REAL_TOL_S."""
    if raster:
        sim = raster_wiping(seed)
    else:
        strokes, duration = random_strokes(seed)
        sim = hand_wiping(strokes, duration_s=duration, seed=seed)
    truth = contacts_of(sim.time_s, sim.f_clean_N[:, 2], float(sim.time_s[1] - sim.time_s[0]))
    used, _ = Params().for_period(float(sim.time_s[1] - sim.time_s[0]))
    res = estimate(sim.time_s, sim.p_r_m, sim.f_N, used)
    segments, _ = segment_log(res)
    phases = find_phases(sim.time_s, sim.f_N, segments, force_noise(sim.f_N), kv=used.Kv, a_param=used.A,
                         params=prm)  # fmt: skip
    contact = [p for p in phases if p.is_contact]
    on, off = [a for a, _ in truth], [b for _, b in truth]
    found = match(on, [p.t_start_s for p in contact], REAL_TOL_S)[0]
    found += match(off, [p.t_end_s for p in contact], REAL_TOL_S)[0]
    bounds = np.array([sg.t_start_s for sg in segments[1:]])
    seg_found = sum(
        int(bounds.size > 0 and float(np.min(np.abs(bounds - e))) <= REAL_TOL_S) for e in [*on, *off]
    )
    near = [(bounds >= a - REAL_TOL_S) & (bounds <= b + REAL_TOL_S) for a, b in truth]
    per_contact = [sum(_overlaps(a, b, p.t_start_s, p.t_end_s) for p in contact) for a, b in truth]
    per_phase = [sum(_overlaps(a, b, p.t_start_s, p.t_end_s) for a, b in truth) for p in contact]
    one = all(c == 1 for c in per_contact) and all(c <= 1 for c in per_phase)
    around = [int(np.count_nonzero(m)) for m in near]
    return np.array([found, len(on) + len(off), seg_found, sum(around), len(truth), int(one),
                     max(around, default=0)])  # fmt: skip


def hand_lines(prm: PhaseParams) -> list[str]:
    lines = [
        "",
        "Simulated hand-guided wiping demonstrations (impercept/simulate/hand_wiping.py; rastering: one",
        "long contact, hand_wiping.raster_wiping), contact edges by the project's ruler on the noiseless",
        f"force, within {REAL_TOL_S} s; boundaries within {REAL_TOL_S} s of a contact, per contact (the most "
        "around one):",
        "",
        "| seeds | demonstrations | edges | found by phases | found by segment boundaries "
        "| boundaries per contact (at most) | one phase per contact |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    rows = [("", False, name, seeds) for name, seeds in HAND_SEEDS.items()]
    rows += [("rastering, ", True, name, seeds) for name, seeds in RASTER_SEEDS.items()]
    for kind, raster, name, seeds in rows:
        each = np.array([score_hand(seed, prm, raster) for seed in seeds])
        m = each[:, :6].sum(axis=0)
        lines.append(
            f"| {kind}{name} ({seeds.start}-{seeds.stop - 1}) | {len(seeds)} | {m[1]} "
            f"| {m[0]} ({m[0] / m[1]:.0%}) "
            f"| {m[2]} ({m[2] / m[1]:.0%}) | {m[3] / max(m[4], 1):.1f} ({each[:, 6].max()}) "
            f"| {m[5]} of {len(seeds)} |"
        )
    return lines


def markdown(
    rows: list[tuple[str, str, Tally, Tally]],
    real: list[RealRow],
    held_out: str,
    secs: float,
    hand: Sequence[str] = (),
    other: Sequence[RealRow] = (),
) -> str:
    lines = [
        "# Contact phases against the truth",
        "",
        "Written by `python -m bench.bench_phases` (bench/bench_phases.py says how edges are counted).",
        f"Simulated: onsets and releases within {SIM_TOL_S} s; tuned on the first {TUNED} scenarios",
        f"of each family of the small suite, held out: the {held_out} suite without those seeds.",
        "",
        "| simulator | experiment | tuned-on | held-out |",
        "| --- | --- | --- | --- |",
    ]
    for sim, fam, tuned, held in rows:
        lines.append(f"| {sim} | {fam} | {tuned.cell() if tuned.logs else '-'} | {held.cell()} |")
    if real:
        rr = real
        tot_e = sum(r.edges for r in rr)
        tot_p = sum(r.found_phases for r in rr)
        tot_s = sum(r.found_segments for r in rr)
        ones = sum(r.one_per_contact for r in rr)
        lines += [
            "",
            "Real wiping demonstrations (live sensor), contact edges from the force by the project's ruler",
            f'"{RULERS[0]}" (bench/real_edges.py, as bench_real_demos), within {REAL_TOL_S} s; '
            "never tuned on:",
            "",
            "| demonstration | contacts | contact phases | edges | found by phases | false phase edges "
            "| found by segment boundaries | one phase per contact |",
            "| --- | --- | --- | --- | --- | --- | --- | --- |",
        ]
        for r in rr:
            lines.append(
                f"| {r.name} | {r.contacts} | {r.phases} | {r.edges} | {r.found_phases} "
                f"| {r.false_phase_edges} | {r.found_segments} | {'yes' if r.one_per_contact else 'no'} |"
            )
        lines += [
            f"| all | {sum(r.contacts for r in rr)} | {sum(r.phases for r in rr)} | {tot_e} "
            f"| {tot_p} ({tot_p / max(tot_e, 1):.0%}) | {sum(r.false_phase_edges for r in rr)} "
            f"| {tot_s} ({tot_s / max(tot_e, 1):.0%}) | {ones} of {len(rr)} |",
        ]
    if other:
        tot_e = sum(r.edges for r in other)
        tot_p = sum(r.found_phases for r in other)
        tot_s = sum(r.found_segments for r in other)
        lines += [
            "",
            f'By the ruler "{RULERS[1]}" (the lifted-off value from the log\'s last 0.5 s only, the rule '
            "until 2026-12-15; wiping-rim-6 ends in contact): "
            f"phases {tot_p} of {tot_e} ({tot_p / max(tot_e, 1):.0%}), "
            f"segment boundaries {tot_s} of {tot_e} ({tot_s / max(tot_e, 1):.0%}), one phase per contact in "
            f"{sum(r.one_per_contact for r in other)} of {len(other)}.",
        ]
    lines += [*hand, "", f"Run time {secs:.0f} s.", ""]
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--held-out", choices=("small", "full"), default="full")
    ap.add_argument("--no-real", action="store_true")
    ap.add_argument("--c-takes", type=int, default=C_TAKES, help="takes per experiment of simulator C")
    ap.add_argument("--out", type=Path, default=ROOT / "docs" / "generated" / "phases.md")
    args = ap.parse_args(argv)
    prm = PhaseParams()
    t0 = time.perf_counter()
    rows = sim_table(args.held_out, prm, args.c_takes)
    real: list[RealRow] = []
    other: list[RealRow] = []
    if not args.no_real and REAL.is_dir():
        for name in DEMOS:
            rows_by_ruler = score_real(REAL / f"wiping-{name}.csv", prm)
            if rows_by_ruler is not None:
                for into, row in zip((real, other), rows_by_ruler, strict=True):
                    into.append(row)
    hand = hand_lines(prm)
    text = markdown(rows, real, args.held_out, time.perf_counter() - t0, hand, other)
    print(text)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(text, encoding="utf-8")


if __name__ == "__main__":
    main()
