"""Simulator family B (simulate/family_b): physics sanity, independent of the estimator."""

from __future__ import annotations

import numpy as np
import pytest

from impercept.simulate.family_b.experiments import BOTTOM_N, suite_b


@pytest.mark.parametrize("family", ["weighing-machine", "mousepad-sponge"])
def test_takes_have_the_four_contact_changes_in_order(family: str) -> None:
    for sc in suite_b(family, 3):
        sim = sc.simulate()
        changes = sim.constraint_changes
        assert len(changes) == 4, (sc.name, changes)
        assert [c.to_phase for c in changes] == ["B", "C", "D", "E"]
        assert np.all(np.diff(sim.time_s) > 0)
        assert sim.phase_stiffness_N_per_m["A"] == 0.0 and sim.phase_stiffness_N_per_m["E"] == 0.0


def test_weighing_machine_force_is_the_spring_until_the_stop() -> None:
    sc = suite_b("weighing-machine", 1)[0]
    sim = sc.simulate()
    on_spring = sim.phase == "B"
    # pushing down: the tip applies -z force; on the spring it stays below the stop's 4.9 N
    # (plus the sensor's bias, drift and noise), in free space it is near zero
    assert np.median(sim.f_N[on_spring, 2]) < -0.5
    assert np.percentile(-sim.f_N[on_spring, 2], 95) < BOTTOM_N + 0.6
    assert np.percentile(-sim.f_N[sim.phase == "C", 2], 50) > BOTTOM_N
    assert np.max(np.abs(sim.f_N[sim.phase == "A", 2])) < 1.0


def test_sensor_is_quantised_and_positions_cartesian() -> None:
    sim = suite_b("mousepad-sponge", 2)[1].simulate()
    lsb = 1.0 / 64.0
    assert np.allclose(sim.f_N / lsb, np.round(sim.f_N / lsb), atol=1e-9)
    assert np.allclose(sim.p_r_m / 2e-5, np.round(sim.p_r_m / 2e-5), atol=1e-6)
    # in the sponge the tip is pushed back along +y: it applies -y force to the sponge
    assert np.median(sim.f_N[sim.phase == "C", 1]) < -0.5
