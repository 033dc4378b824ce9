"""One take of either experiment from any simulator family, as ``impercept simulate`` asks.

a: impercept/simulate/weighing_machine.py and mousepad_sponge.py with the paper's numbers
(``seed`` seeds the hand and sensor); b and c: the seed-th take of the family's suite
(family_b, family_c: stiffness, hand, noise and speed drawn for it), at ``rate_hz``.
"""

from __future__ import annotations

import dataclasses

from impercept.simulate.family_b.experiments import suite_b
from impercept.simulate.family_c.experiments import take_c
from impercept.simulate.log import SimulatedLog
from impercept.simulate.mousepad_sponge import simulate_mousepad_sponge
from impercept.simulate.weighing_machine import simulate_weighing_machine

__all__ = ["SIM_FAMILIES", "simulate_take"]

SIM_FAMILIES = ("a", "b", "c")


def simulate_take(family: str, scenario: str, seed: int, rate_hz: float) -> SimulatedLog:
    """The log of ``scenario`` (weighing-machine or mousepad-sponge) from simulator ``family``.

    Family b integrates at 10 kHz, so its rate is 10 kHz over a whole number of steps nearest
    ``rate_hz``; a and c honour ``rate_hz`` exactly.
    """
    if family == "a":
        sim = simulate_mousepad_sponge if scenario == "mousepad-sponge" else simulate_weighing_machine
        return sim(seed, period_s=1.0 / rate_hz)
    if family == "b":
        return dataclasses.replace(suite_b(scenario, seed + 1)[seed], rate_hz=rate_hz).simulate()
    if family == "c":
        return dataclasses.replace(take_c(scenario, seed), rate_hz=rate_hz).simulate()
    raise ValueError(f"unknown simulator family {family!r}: a, b or c")
