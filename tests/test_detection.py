"""The paper's on-line detection on the simulated experiments."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import SAMPLE_LOG

from impercept import estimate
from impercept.read import read_log
from impercept.simulate.log import SimulatedLog
from impercept.simulate.spring import simulate_constant_spring
from impercept.simulate.weighing_machine import simulate_weighing_machine

TOLERANCE_S = 0.15


def _assert_each_change_found_once(change_s: np.ndarray, truth_s: list[float]) -> None:
    assert len(change_s) == len(truth_s), f"changes placed at {change_s}, true {truth_s}"
    for placed, true in zip(np.sort(change_s), sorted(truth_s), strict=True):
        assert abs(placed - true) <= TOLERANCE_S, f"change placed at {placed:.3f} s, true {true:.3f} s"


def test_shipped_sample_log_segments_at_the_true_changes() -> None:
    rec = read_log(SAMPLE_LOG)
    res = estimate(rec.time_s, rec.p_r_m, rec.f_N)
    truth = np.loadtxt(SAMPLE_LOG.with_name("weighing-machine.truth.csv"), delimiter=",", skiprows=1,
                       usecols=0)  # fmt: skip
    assert len(truth) == 4
    _assert_each_change_found_once(res.detections.t_change_s, list(truth))
    # detected after the change, placed before the detection
    assert np.all(res.detections.t_detected_s > res.detections.t_change_s)


@pytest.mark.parametrize("seed", [1, 2, 3, 4, 5])
def test_weighing_machine_changes_are_each_detected_once(seed: int) -> None:
    sim: SimulatedLog = simulate_weighing_machine(seed)
    res = estimate(sim.time_s, sim.p_r_m, sim.f_N)
    _assert_each_change_found_once(res.detections.t_change_s, [c.t_s for c in sim.changes])


@pytest.mark.parametrize("seed", [0, 1])
def test_no_detection_on_a_minute_of_one_spring(seed: int) -> None:
    sim = simulate_constant_spring(seed, duration_s=60.0)
    assert sim.time_s[-1] >= 60.0
    res = estimate(sim.time_s, sim.p_r_m, sim.f_N)
    assert len(res.detections) == 0
    assert np.isfinite(res.e).mean() > 0.9  # the test was running all along
    k_app = 312.0 * 700.0 / 1012.0
    assert abs(np.nanmedian(res.K[:, 2, 2]) / k_app - 1) < 0.02
