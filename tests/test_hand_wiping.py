"""Contact phases and the final segments on a hand-guided wiping demonstration
(impercept/simulate/hand_wiping.py), against the project's force ruler (bench/real_edges.py)
applied to the simulation's noiseless force; and the phase cuts (segment/phase_cuts.py) on
hand-made boundaries."""

from __future__ import annotations

import numpy as np
import pytest

from bench.bench_phases import match
from bench.real_edges import contacts_of
from impercept import Params, estimate
from impercept.errors import ParameterError
from impercept.read.levels import force_noise
from impercept.segment import segment_log
from impercept.segment.phase_cuts import snap_edges
from impercept.segment.phases import find_phases
from impercept.simulate.hand_wiping import Stroke, hand_wiping, random_strokes

HELD_OUT = range(100, 112)
"""Seeds never looked at while PhaseParams and PHASE_SNAP_S were chosen (those used 0 .. 23)."""


def _run(seed: int):  # type: ignore[no-untyped-def]
    strokes, duration = random_strokes(seed)
    sim = hand_wiping(strokes, duration_s=duration, seed=seed)
    truth = contacts_of(sim.time_s, sim.f_clean_N[:, 2], 0.01)
    used, _ = Params().for_period(0.01)
    res = estimate(sim.time_s, sim.p_r_m, sim.f_N, used)
    segments, _ = segment_log(res)
    phases = find_phases(sim.time_s, sim.f_N, segments, force_noise(sim.f_N), kv=used.Kv, a_param=used.A)
    return sim, truth, segments, [p for p in phases if p.is_contact]


def test_the_simulated_push_is_what_the_ruler_sees() -> None:
    # one stroke, no ease-off: the ruler's contact is where the push exceeds 8 N (offset and
    # bias aside, which the ruler's free level takes out to within the tilt's slow wobble)
    s = Stroke(3.0, 9.0, 20.0, 1.0, 1.0, 0.7)
    sim = hand_wiping((s,), duration_s=13.0, seed=1, tilt_N=0.0, wobble=0.0)
    ((on, off),) = contacts_of(sim.time_s, sim.f_clean_N[:, 2], 0.01)
    # the smoothstep ramp 20 (3x^2 - 2x^3) reaches 8 N where 3x^2 - 2x^3 = 0.4 (x in 0 .. 1),
    # up from 3 s over 1 s and down (1 - x) to 9 s
    (x,) = [r.real for r in np.roots([-2.0, 3.0, 0.0, -0.4]) if abs(r.imag) < 1e-12 and 0 < r.real < 1]
    assert on == pytest.approx(3.0 + x, abs=0.011) and off == pytest.approx(9.0 - x, abs=0.011)


def test_held_out_demonstrations_contact_edges_within_half_a_second() -> None:
    found = edges = seg_found = one = 0
    for seed in HELD_OUT:
        _, truth, segments, contact = _run(seed)
        on, off = [a for a, _ in truth], [b for _, b in truth]
        found += match(on, [p.t_start_s for p in contact], 0.5)[0]
        found += match(off, [p.t_end_s for p in contact], 0.5)[0]
        edges += len(on) + len(off)
        bounds = np.array([s.t_start_s for s in segments[1:]])
        seg_found += sum(int(np.min(np.abs(bounds - e)) <= 0.5) for e in [*on, *off])
        per_contact = [sum(min(b, p.t_end_s) > max(a, p.t_start_s) for p in contact) for a, b in truth]
        one += int(all(c == 1 for c in per_contact))
    assert found >= 0.9 * edges, (found, edges)
    assert seg_found >= 0.9 * edges, (seg_found, edges)
    assert one >= len(HELD_OUT) - 2, one


@pytest.mark.parametrize("seed", [100, 103, 107])
def test_no_final_segment_straddles_a_contact_edge(seed: int) -> None:
    sim, _, segments, contact = _run(seed)
    starts = {s.k_start for s in segments}
    ends = {s.k_end for s in segments}
    for p in contact:  # every contact edge inside the log is a segment boundary
        assert p.k_start == 0 or p.k_start in starts, (p, sorted(starts))
        assert p.k_end == sim.time_s.shape[0] - 1 or p.k_end in ends, (p, sorted(ends))


def test_snap_edges_moves_the_nearest_boundary_or_adds_one() -> None:
    old = np.array([100, 205, 400, 410])
    # 200 takes 205 (5 away); 395 takes 400, not 410; 700 has none within 20: added
    new, source = snap_edges(old, [200, 395, 700], 20)
    assert new.tolist() == [100, 200, 395, 410, 700]
    assert source.tolist() == [0, 1, 2, 3, -1]
    # an edge already a boundary: nothing moves
    new, source = snap_edges(old, [205], 20)
    assert new.tolist() == old.tolist() and source.tolist() == [0, 1, 2, 3]
    # two edges, one boundary near both: the nearer edge takes it, the other is added
    new, _ = snap_edges(np.array([300]), [290, 305], 20)
    assert new.tolist() == [290, 300 + 5]


def test_phase_constants_are_reachable_as_parameters() -> None:
    prm = Params.from_mapping({"phases.level_spread": "0", "refinement.PHASE_SNAP_S": "0.1"})
    assert prm.phases.level_spread == 0.0 and prm.refinement.PHASE_SNAP_S == 0.1
    assert prm.phases.lift_share == Params().phases.lift_share  # the rest at their defaults
    assert Params.from_mapping(prm.as_dict()) == prm  # report.json's parameters read back
    assert Params.from_mapping({"phases": {"min_lift_s": 2}}).phases.min_lift_s == 2.0  # [params.phases]
    assert prm.replace(**{"phases.min_lift_s": 1.0}).phases.min_lift_s == 1.0
    with pytest.raises(ParameterError, match=r"phases\.min_lift_s"):
        Params.from_mapping({"phases.min_lift_s": "-1"})


def test_switching_the_phase_cuts_off_leaves_the_refined_boundaries() -> None:
    strokes, duration = random_strokes(101)
    sim = hand_wiping(strokes, duration_s=duration, seed=101)
    used, _ = Params().replace(**{"refinement.PHASE_CUTS": 0.0}).for_period(0.01)
    segments, ref = segment_log(estimate(sim.time_s, sim.p_r_m, sim.f_N, used))
    assert ref is not None
    assert [s.k_start for s in segments[1:]] == ref.boundaries.tolist()
