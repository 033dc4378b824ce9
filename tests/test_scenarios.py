"""The scenario suite: fixed, covering its stated ranges, and every scenario a sound recording."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from impercept.read import read_log
from impercept.simulate.log import SimulatedLog
from impercept.simulate.scenarios import FAMILIES, RANGES, SIZES, Scenario, suite
from impercept.simulate.weighing_machine import simulate_weighing_machine

FIELDS = ("env_N_per_m", "speed", "hand_N_per_m", "noise_N", "bias_N", "rate_hz", "counts_per_rev")


def test_suite_is_fixed_and_names_are_unique() -> None:
    for size, n in SIZES.items():
        both = suite(size=size)
        assert both == suite(size=size)
        assert both == suite("weighing-machine", size) + suite("mousepad-sponge", size)
        for fam in FAMILIES:
            assert len(suite(fam, size)) == n
            assert all(s.family == fam for s in suite(fam, size))
        names = [s.name for s in both]
        assert len(set(names)) == len(names)
        for fam in FAMILIES:
            assert len({s.seed for s in suite(fam, size)}) == n
    assert suite("mousepad-sponge")[0].name == "mousepad-sponge-k300-v1-h1500-n0.02-b0.1-1000Hz-16000cpr-s0"
    # the same in every process: the list is pinned, not drawn afresh
    assert (
        suite("weighing-machine")[1].name
        == "weighing-machine-k405.6-v0.875-h2359-n0.0104-b0-481Hz-8000cpr-s1"
    )
    with pytest.raises(ValueError, match="unknown"):
        suite("trampoline")
    with pytest.raises(ValueError, match="unknown"):
        suite(size="huge")


@pytest.mark.parametrize("size", list(SIZES))
@pytest.mark.parametrize("family", FAMILIES)
def test_suite_covers_the_stated_ranges(family: str, size: str) -> None:
    scenarios = suite(family, size)
    for field in FIELDS:
        values = np.array([getattr(s, field) for s in scenarios])
        lo, hi = RANGES[field]
        assert values.min() == pytest.approx(lo) and values.max() == pytest.approx(hi), field
        # spread over the range, not bunched at one end: both halves well used
        mid = np.sqrt(lo * hi) if lo > 0 else (lo + hi) / 2
        assert 0.3 < np.mean(values < mid) < 0.7, field
    assert {s.counts_per_rev for s in scenarios} == {4000.0, 8000.0, 16000.0, 32000.0, 64000.0}
    assert all(float(s.rate_hz).is_integer() for s in scenarios)


def _check_log(s: Scenario, log: SimulatedLog) -> None:
    assert np.isfinite(log.p_r_m).all() and np.isfinite(log.f_N).all(), s.name
    period = np.diff(log.time_s)
    assert np.allclose(period, 1.0 / s.rate_hz), s.name
    assert all(log.time_s[0] < c.t_s < log.time_s[-1] for c in log.changes), s.name
    kinds = {c.kind for c in log.changes}
    assert kinds <= {"constraint", "stick-slip"}
    cc = log.constraint_changes
    assert len(cc) >= 4, s.name
    assert cc[0].from_phase == "A" and cc[0].to_phase == "B", s.name
    assert cc[-1].to_phase == str(log.phase[-1]), s.name
    assert set(np.unique(log.phase)) == set(log.phase_stiffness_N_per_m), s.name
    assert log.counts is not None and np.array_equal(log.counts, np.round(log.counts))
    assert log.counts_per_rev == s.counts_per_rev
    if s.family == "weighing-machine":
        assert [(c.from_phase, c.to_phase) for c in cc[:2]] == [("A", "B"), ("B", "C")], s.name
        assert (cc[-1].from_phase, cc[-1].to_phase) == ("D", "E"), s.name
        assert all(c.kind == "constraint" for c in log.changes)
    else:
        assert [c.event for c in cc][:2] == ["touch-down", "sponge-contact"], s.name
        assert cc[-1].event == "lift-off", s.name
        assert any(c.kind == "stick-slip" for c in log.changes), s.name


@pytest.mark.parametrize("family", FAMILIES)
def test_every_small_scenario_simulates_soundly(family: str) -> None:
    for s in suite(family):
        _check_log(s, s.simulate())


@pytest.mark.parametrize("k", [50.0, 5000.0])
def test_weighing_machine_bottoms_out_and_releases_at_the_ends_of_the_range(k: float) -> None:
    """4.9 N / k of travel, at most 40 mm: a 50 N/m spring bottoms out at 2 N after 40 mm, a
    5000 N/m one at 4.9 N after 0.98 mm; the hand's depths follow so both happen."""
    for hand in (800.0, 3000.0):
        log = simulate_weighing_machine(2, spring_N_per_m=k, hand_N_per_m=hand, noise_N=0.0, bias_N=0.0)
        travel = min(4.9 / k, 0.04)
        events = [c.event for c in log.changes]
        assert events[0] == "contact" and events[1] == "bottom-out" and events[-1] == "release"
        push = -log.f_N[:, 2]
        assert np.max(push[log.phase == "B"]) < 1.1 * k * travel + 0.3  # the spring, not more
        assert np.max(push[log.phase == "C"]) > 2.0 * k * travel  # pressed onto the frame
        assert np.all(log.phase[-50:] == "E")


def test_paper_scenario_is_the_default_simulation() -> None:
    s = suite("weighing-machine")[0]
    a, b = s.simulate(), simulate_weighing_machine(0)
    assert np.array_equal(a.p_r_m, b.p_r_m) and np.array_equal(a.f_N, b.f_N)
    assert a.changes == b.changes


def test_encoder_resolution_is_honoured(tmp_path: Path) -> None:
    true = simulate_weighing_machine(1, encoders=False)
    errors = {}
    for cpr in (4000.0, 64000.0):
        log = simulate_weighing_machine(1, counts_per_rev=cpr)
        errors[cpr] = float(np.max(np.abs(log.p_r_m - true.p_r_m)))
        # the encoder formats stay the Mini-Robot's (16000 counts/rev): re-counted, same tip
        log.write(tmp_path / f"wm{cpr:.0f}.csv", "csv-encoders")
        rec = read_log(tmp_path / f"wm{cpr:.0f}.csv")
        assert np.max(np.abs(rec.p_r_m - log.p_r_m)) < errors[cpr] + 0.2e-3
    assert errors[4000.0] > 0.2e-3  # 1.6 mrad per count: ~0.4 mm at the tip
    assert errors[64000.0] < 0.05e-3
