"""Segmentation over the scenario suite: the paper's on-line detections, the refined segments,
and ruptures' Pelt on the same regressors (its penalty the best on the suite), side by side.

python -m bench.bench_segmentation [--size small|full] [--peer-subset 12] [--no-peer] [--b-takes 12]
    [--c-takes 12] [--c-clean-takes 12]

Sets, per experiment: simulator A's tuning split (even positions of the suite: the only data
any default was chosen on), A's held-out split (odd positions), simulator B (simulate/
family_b: independent physics; a development set since its errors were studied, see
docs/segmentation.md; ``--explain`` lists the development sets' errors and their causes) and
simulator C (simulate/family_c: a third independent physics, the held-out set nobody tunes on;
its takes 0 .. 11's k_env along the normal were studied once, to find why it missed (docs/
k-env-normal.md), so the k_env check is also run on C's takes 50 .. 61, "C clean (k_env)", which
no one looked at before that fix was final).
Tuned-on and held-out are printed side by side and written as a markdown table to
docs/generated/segmentation.md. The speed ratio against Pelt is given in CPU time
(time.process_time of this process, the least of three runs for the refinement), which other
processes on a shared machine move less than wall time, and in wall time.

A boundary counts when within 0.15 s of a true change not already matched (gains and losses
of contact, the spring bottoming out); near a stick/slip switch it counts neither way
(impercept/segment/score.py). Segment stiffness: each refined segment's batch estimate along
its majority phase's constrained axis, the virtual effector removed, against the truth, where
its band is narrower than 10%. Along the contact normal (segment/table.py: the left eigenvector
of K nearest the mean force), "within 5%" counts the soft segments whose k_env band is under 5%.
"""

from __future__ import annotations

import argparse
import math
import time
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from impercept import Params, estimate
from impercept.estimate.result import EstimationResult
from impercept.segment import segment_log
from impercept.segment.directions import k_env_band, k_env_from_apparent
from impercept.segment.score import Score, match_boundaries, score_boundaries, total
from impercept.segment.table import Segment
from impercept.simulate.board_sponge import sponge_force
from impercept.simulate.family_b.experiments import ScenarioB, suite_b
from impercept.simulate.family_c.experiments import CLEAN_FIRST, ScenarioC, run_c, suite_c
from impercept.simulate.log import SimulatedLog
from impercept.simulate.mousepad_sponge import run_mousepad_sponge
from impercept.simulate.scenarios import FAMILIES, Scenario, suite

PENALTIES = (10.0, 30.0, 100.0, 300.0, 1000.0, 3000.0, 10000.0, 30000.0)
DEVELOPMENT = ("A tuned-on", "B (development)")
"""The sets the refinement may be studied and changed on (``--explain`` lists their errors): A's
tuning split and, since its errors were studied (docs/segmentation.md), simulator B."""


class Case:
    """One simulated log with its on-line run and its refined segments."""

    def __init__(self, scenario: Scenario | ScenarioB | ScenarioC, params: Params) -> None:
        self.scenario = scenario
        self.sponge: tuple[NDArray[np.float64], NDArray[np.float64]] | None = None
        if (
            isinstance(scenario, Scenario) and scenario.family == "mousepad-sponge"
        ):  # keep the true indentation for the sponge's truth
            run = run_mousepad_sponge(
                scenario.seed, period_s=1.0 / scenario.rate_hz, sponge_N_per_m=scenario.env_N_per_m,
                noise_N=scenario.noise_N, bias_N=scenario.bias_N, speed=scenario.speed,
                hand_N_per_m=scenario.hand_N_per_m, counts_per_rev=scenario.counts_per_rev,
            )  # fmt: skip
            self.sim: SimulatedLog = run.log
            depth = run.true.sponge_depth_m
            self.sponge = (depth, sponge_force(run.surface, depth))
        elif isinstance(scenario, ScenarioC) and scenario.family == "mousepad-sponge":
            run_of_c = run_c(scenario)  # the sponge's static force at its true indentation
            self.sim = run_of_c.log
            self.sponge = (run_of_c.sponge_depth_m, run_of_c.sponge_static_N)
        else:
            self.sim = scenario.simulate()
        sim = self.sim
        t0 = time.perf_counter()
        used, _ = params.for_period(float(sim.time_s[1] - sim.time_s[0]))  # as analyze does
        self.result: EstimationResult = estimate(sim.time_s, sim.p_r_m, sim.f_N, used)
        t1 = time.perf_counter()
        self.segments, self.refinement = segment_log(self.result)
        t2 = time.perf_counter()
        self.t_online_s = t1 - t0
        self.t_refine_s = t2 - t1
        self.changes = [c.t_s for c in sim.constraint_changes]
        self.neutral = [c.t_s for c in sim.changes if c.kind != "constraint"]

    def score(self, boundaries: NDArray[np.int64]) -> Score:
        return score_boundaries(self.sim.time_s[boundaries], self.changes, self.neutral)


def _axis(family: str, phase: str) -> int:
    if family == "mousepad-sponge":
        return 1 if phase == "C" else 2
    return 2


def stiffness_checks(case: Case) -> list[tuple[float, float, float]]:
    """(true k_env, estimated k_env, relative band) of each refined segment with a finite truth
    (the sponge's: the slope of its force over the segment's indentations)."""
    out = []
    res = case.result
    kv = res.params.Kv
    for seg in case.segments:
        if seg.batch is None:
            continue
        phase, truth = _majority_truth(case, seg)
        if not (math.isfinite(truth) and truth > 0):
            continue
        a = _axis(case.scenario.family, phase)
        k = float(seg.batch.theta_I[1 + a, a])
        band = float(seg.batch.band[1 + a, a])
        if not k < kv:
            continue
        k_env = k_env_from_apparent(k, kv)
        out.append((truth, k_env, k_env_band(k, band, kv) / abs(k_env)))
    return out


def _majority_truth(case: Case, seg: Segment) -> tuple[str, float]:
    """The phase covering most of the segment and its true stiffness [N/m]: the sponge is
    nonlinear, so its truth over the segment is the least-squares slope of its own force against
    its indentation over the segment's samples (NaN with fewer than 10 inside)."""
    phases, counts = np.unique(case.sim.phase[seg.k_start : seg.k_end + 1], return_counts=True)
    phase = str(phases[np.argmax(counts)])
    truth = case.sim.phase_stiffness_N_per_m.get(phase, math.nan)
    if case.sponge is not None and phase == "C":
        depth, force = (x[seg.k_start : seg.k_end + 1] for x in case.sponge)
        inside = depth > 0
        truth = (
            float(np.polyfit(depth[inside], force[inside], 1)[0])
            if np.count_nonzero(inside) >= 10
            else math.nan
        )
    return phase, truth


def normal_checks(case: Case) -> list[tuple[float, float, float]]:
    """(true k, k_env along the contact normal, its relative band) of each refined segment on a
    soft phase (finite positive truth) whose normal direction is labelled soft."""
    out = []
    for seg in case.segments:
        env = seg.env
        if env is None or env.normal_dir is None or env.normal_dir.k_env_N_per_m is None:
            continue
        _, truth = _majority_truth(case, seg)
        k = env.normal_dir.k_env_N_per_m
        if not (
            math.isfinite(truth) and truth > 0 and math.isfinite(k) and env.k_env_normal_band is not None
        ):
            continue
        out.append((truth, k, env.k_env_normal_band / abs(k)))
    return out


def _peer(cases: Sequence[Case], beta: float) -> tuple[list[Score], tuple[float, float], int]:
    """Pelt's scores on the cases, its (wall, CPU) time [s] and the samples it went through."""
    from bench.peer_pelt import pelt_boundaries  # noqa: PLC0415 - ruptures only for the peer

    scores = []
    wall = cpu = 0.0
    samples = 0
    for c in cases:
        t0, c0 = time.perf_counter(), time.process_time()
        b = pelt_boundaries(c.result, beta)
        wall += time.perf_counter() - t0
        cpu += time.process_time() - c0
        samples += c.result.n_samples
        scores.append(c.score(b))
    return scores, (wall, cpu), samples


def explain(case: Case) -> list[str]:
    """Each false boundary and each missed change of one log, with what produced it: the
    nearest true change and stick/slip switch, the reason the boundary was kept and its contrast,
    whether it stands for an on-line detection (and when that was detected) or a loose candidate
    the on-line test never confirmed, and, for a miss, the nearest boundary, on-line change
    instant and candidate (a development aid: B and A's tuning split only)."""
    ref = case.refinement
    if ref is None:
        return []
    t = case.sim.time_s
    bounds = t[ref.boundaries]
    changes = np.asarray(case.changes)
    neutral = np.asarray(case.neutral)
    m = match_boundaries(bounds, changes, neutral)

    def near(x: NDArray[np.float64], at: float) -> str:
        return f"{x[np.argmin(np.abs(x - at))]:.2f} s" if x.size else "none"

    out = []
    for i, kind in enumerate(m.boundary_kind):
        if kind != "fp":
            continue
        det = ref.t_detected_s[i]
        origin = f"on-line (detected at {det:.2f} s)" if np.isfinite(det) else "loose candidate"
        out.append(
            f"    false boundary {bounds[i]:.2f} s: nearest change {near(changes, bounds[i])}, stick/slip "
            f"{near(neutral, bounds[i])}; kept by {ref.reason[i]} (contrast {ref.contrast[i]:.2f}, "
            f"LR {ref.lr[i]:.0f}); {origin}"
        )
    online = t[case.result.detections.kappa]
    cands = t[ref.candidates]
    out.extend(
        f"    missed change {changes[j]:.2f} s: nearest boundary {near(bounds, changes[j])}, on-line "
        f"change instant {near(online, changes[j])}, candidate {near(cands, changes[j])}"
        for j in m.missed
    )
    return out


def _row(name: str, s: Score, rate: float | None) -> str:
    speed = f"{rate:12,.0f}" if rate is not None else f"{'':>12}"
    off = s.median_abs_offset_s * 1e3
    return (
        f"  {name:<22} F1 {s.f1:.3f}  P {s.precision:.3f}  R {s.recall:.3f}  "
        f"(tp {s.true_positives:3d} fp {s.false_positives:3d} miss {s.misses:3d} stick/slip {s.neutral:3d})  "
        f"median |offset| {off:5.1f} ms  {speed} samples/s"
    )


def _best_time(cases: Sequence[Case], repeats: int = 3) -> tuple[float, float]:
    """The least total (wall, CPU) time of on-line estimation and refinement over the cases, of
    ``repeats`` runs (the machine is shared: the least is the one least disturbed) [s]."""
    wall = cpu = math.inf
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        for c in cases:
            segment_log(estimate(c.sim.time_s, c.sim.p_r_m, c.sim.f_N, c.result.params))
        wall = min(wall, time.perf_counter() - t0)
        cpu = min(cpu, time.process_time() - c0)
    return wall, cpu


def _normal_line(cases: Sequence[Case], along_axis: bool = False) -> tuple[str, str]:
    """(within 5% of n with a band < 5%, worst) of k_env along the normal (or the constrained axis)."""
    checks = [c for case in cases for c in (stiffness_checks(case) if along_axis else normal_checks(case))]
    narrow = [(t, k) for t, k, rb in checks if rb < 0.05]
    within = sum(1 for t, k in narrow if abs(k / t - 1) <= 0.05)
    worst = max((abs(k / t - 1) for t, k in narrow), default=math.nan)
    return f"{within} of {len(narrow)}", f"{worst:.1%}"


def _sets(family: str, args: argparse.Namespace, params: Params) -> dict[str, list[Case]]:
    """The sets of one experiment, by name (module doc)."""
    a_all = suite(family, args.size)
    return {
        "A tuned-on": [Case(sc, params) for sc in a_all[0::2]],
        "A held-out": [Case(sc, params) for sc in a_all[1::2]],
        "B (development)": [Case(sc, params) for sc in suite_b(family, args.b_takes)],
        "C (held-out)": [Case(sc, params) for sc in suite_c(family, args.c_takes)],
        "C clean (k_env)": [Case(sc, params) for sc in suite_c(family, args.c_clean_takes, CLEAN_FIRST)],
    }


def main(argv: Sequence[str] | None = None, out: Callable[[str], None] = print) -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--size", default="small", choices=("small", "full"))
    ap.add_argument("--peer-subset", type=int, default=4, help="logs of each A split for Pelt")
    ap.add_argument("--no-peer", action="store_true")
    ap.add_argument("--b-takes", type=int, default=12, help="takes per experiment of simulator B")
    ap.add_argument("--c-takes", type=int, default=12, help="takes per experiment of simulator C")
    ap.add_argument("--c-clean-takes", type=int, default=12, help=f"C's takes {CLEAN_FIRST} on, for k_env")
    ap.add_argument("--markdown", default="docs/generated/segmentation.md", help="'' for nowhere")
    ap.add_argument("--explain", action="store_true", help="list the development sets' errors, with causes")
    args = ap.parse_args(argv)
    params = Params()
    estimate(np.arange(100) * 1e-3, np.zeros((100, 3)), np.zeros((100, 3)), params)  # compile outside timing
    md = [
        f"Segmentation F1 (tolerance 0.15 s; stick/slip neither way): simulator A {args.size} suite split by "
        f"position (even: tuned on, odd: held out), simulator B {args.b_takes} takes per experiment "
        f"(a development set: its errors were studied), simulator C {args.c_takes} takes per experiment "
        f"(never tuned on; its k_env along the normal was studied once) and C's takes {CLEAN_FIRST} on "
        f"({args.c_clean_takes} per experiment, not looked at before that k_env fix was final).",
        "",
        "| experiment | set | logs | on-line F1 | refined F1 | refined tp / fp / miss "
        "| k_env normal within 5 % (band < 5 %) | worst | k_env axis within 5 % (band < 5 %) | worst |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for family in FAMILIES:
        sets = _sets(family, args, params)
        for name, cases in sets.items():
            n = sum(c.result.n_samples for c in cases)
            t_on = sum(c.t_online_s for c in cases)
            t_ref = sum(c.t_refine_s for c in cases)
            online = total(c.score(c.result.detections.kappa) for c in cases)
            refined = total(c.score(c.refinement.boundaries) for c in cases if c.refinement is not None)
            out(f"{family}, {name}: {len(cases)} logs, {n:,} samples")
            out(_row("paper's on-line", online, n / t_on))
            out(_row("refined (impercept)", refined, n / (t_on + t_ref)))
            if args.explain and name in DEVELOPMENT:
                for c in cases:
                    lines = explain(c)
                    if lines:
                        out(f"  seed {c.scenario.seed}:")
                        out("\n".join(lines))
            within, worst = _normal_line(cases)
            ax_within, ax_worst = _normal_line(cases, along_axis=True)
            out(
                f"  k_env along the contact normal, soft segments with a band < 5%: {within} within 5% "
                f"(worst {worst}); along the phase's constrained axis: {ax_within} (worst {ax_worst})"
            )
            md.append(
                f"| {family} | {name} | {len(cases)} | {online.f1:.3f} | {refined.f1:.3f} | "
                f"{refined.true_positives} / {refined.false_positives} / {refined.misses} "
                f"| {within} | {worst} | {ax_within} | {ax_worst} |"
            )
        if not args.no_peer:  # Pelt is slow (quadratic on these logs): a few logs of each split
            subset = sets["A tuned-on"][: args.peer_subset]
            search = {beta: total(_peer(subset, beta)[0]).f1 for beta in PENALTIES}
            beta = max(search, key=lambda b: search[b])
            held = sets["A held-out"][: args.peer_subset]
            scores, (wall, cpu), samples = _peer(held, beta)
            mine_wall, mine_cpu = _best_time(held)
            mine = total(c.score(c.refinement.boundaries) for c in held if c.refinement is not None)
            out(_row(f"Pelt, beta={beta:g}", total(scores), samples / wall))
            grid = ", ".join(f"{b:g}: {f:.3f}" for b, f in search.items())
            out(f"    on the first {len(held)} A held-out logs (refined there: F1 {mine.f1:.3f}); "
                f"penalty searched on {len(subset)} A tuning logs (beta: F1): {grid}")  # fmt: skip
            ratio_cpu, ratio_wall = cpu / mine_cpu, wall / mine_wall
            out(f"    speed ratio refined / Pelt on the same logs: {ratio_cpu:,.0f}x in CPU time "
                f"({ratio_wall:,.0f}x in wall time)")  # fmt: skip
            md.append(f"| {family} | Pelt beta={beta:g} (first {len(held)} A held-out) | {len(held)} | | "
                      f"{total(scores).f1:.3f} (refined {mine.f1:.3f}) | speed refined / Pelt "
                      f"{ratio_cpu:,.0f}x CPU ({ratio_wall:,.0f}x wall) | | | | |")  # fmt: skip
    if args.markdown:  # '' writes nowhere
        path = Path(args.markdown)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text("\n".join(md) + "\n", encoding="utf-8")
        out(f"markdown table: {path}")


if __name__ == "__main__":
    main()
