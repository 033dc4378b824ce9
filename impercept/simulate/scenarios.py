"""A suite of simulated recordings, shared by tests and benchmarks: what varies in real ones.

``suite(family, size)`` is a fixed list: for each family the paper's own numbers first, then a
Latin hypercube (every range split into equal steps, each step used once, the steps of the
parameters paired by a fixed permutation) over

| parameter | range | scale |
| --- | --- | --- |
| env stiffness | 50-5000 N/m (the scale's spring / the sponge's base stiffness k0) | log |
| hand speed factor | 0.75-1.3 | linear |
| hand stiffness | 800-3000 N/m | log |
| sensor noise | 0.005-0.05 N (standard deviation per axis) | log |
| sensor bias | 0-0.2 N (at most, per axis) | linear |
| sample rate | 100-1000 Hz (whole Hz) | log |
| encoder resolution | 4000, 8000, 16000, 32000, 64000 counts per joint revolution | cycled |

with both ends of every range in the list. "small" has 24 scenarios per family, "full" 100.
The weighing machine's travel is 4.9 N / k, at most 40 mm (below 122.5 N/m the spring bottoms
out below 4.9 N: 2 N at 50 N/m), and the hand's depths follow the spring and the hand's
stiffness so that the spring still bottoms out and is released (weighing_machine.py). A soft
spring pushed fast by a soft hand may bounce off the frame: the truth then has the extra C-D-C
changes. The sponge is pushed with at most 6 N, so a stiff sponge is indented less (1.2 mm at
5000 N/m).
"""

from __future__ import annotations

import dataclasses

import numpy as np
from numpy.typing import NDArray

from impercept.simulate.log import SimulatedLog

__all__ = ["FAMILIES", "RANGES", "SIZES", "Scenario", "suite"]

FAMILIES = ("weighing-machine", "mousepad-sponge")
SIZES = {"small": 24, "full": 100}
RANGES: dict[str, tuple[float, float]] = {
    "env_N_per_m": (50.0, 5000.0),
    "speed": (0.75, 1.3),
    "hand_N_per_m": (800.0, 3000.0),
    "noise_N": (0.005, 0.05),
    "bias_N": (0.0, 0.2),
    "rate_hz": (100.0, 1000.0),
    "counts_per_rev": (4000.0, 64000.0),
}
"""The suite's range of each ``Scenario`` field (both ends included)."""
_COUNTS = (4000.0, 8000.0, 16000.0, 32000.0, 64000.0)
_LOG = {"env_N_per_m", "hand_N_per_m", "noise_N", "rate_hz"}


@dataclasses.dataclass(frozen=True)
class Scenario:
    """One simulated recording: which experiment, and the numbers that vary between takes."""

    family: str
    """"weighing-machine" or "mousepad-sponge"."""
    seed: int
    env_N_per_m: float
    """The scale's spring or the sponge's base stiffness [N/m]."""
    speed: float = 1.0
    """Hand speed factor: > 1 runs the same procedure faster."""
    hand_N_per_m: float = 1500.0
    """The hand's stiffness [N/m]."""
    noise_N: float = 0.02
    """Sensor noise, standard deviation per axis [N]."""
    bias_N: float = 0.1
    """Sensor bias: at most this per axis [N], drawn from the seed."""
    rate_hz: float = 1000.0
    counts_per_rev: float = 16000.0
    """Encoder resolution [counts per joint revolution]."""

    def __post_init__(self) -> None:
        if self.family not in FAMILIES:
            raise ValueError(f"unknown scenario family {self.family!r}; known: {', '.join(FAMILIES)}")

    @property
    def name(self) -> str:
        """A readable id, unique within a suite: family, numbers, seed."""
        return (
            f"{self.family}-k{self.env_N_per_m:.4g}-v{self.speed:.3g}-h{self.hand_N_per_m:.4g}"
            f"-n{self.noise_N:.3g}-b{self.bias_N:.3g}-{self.rate_hz:.4g}Hz-{self.counts_per_rev:.5g}cpr-s{self.seed}"
        )

    def simulate(self) -> SimulatedLog:
        """The recording (deterministic: the same scenario gives the same log)."""
        if self.family == "weighing-machine":
            from impercept.simulate.weighing_machine import simulate_weighing_machine  # noqa: PLC0415

            return simulate_weighing_machine(
                self.seed, period_s=1.0 / self.rate_hz, spring_N_per_m=self.env_N_per_m, noise_N=self.noise_N,
                bias_N=self.bias_N, speed=self.speed, hand_N_per_m=self.hand_N_per_m,
                counts_per_rev=self.counts_per_rev,
            )  # fmt: skip
        from impercept.simulate.mousepad_sponge import simulate_mousepad_sponge  # noqa: PLC0415

        return simulate_mousepad_sponge(
            self.seed, period_s=1.0 / self.rate_hz, sponge_N_per_m=self.env_N_per_m, noise_N=self.noise_N,
            bias_N=self.bias_N, speed=self.speed, hand_N_per_m=self.hand_N_per_m,
            counts_per_rev=self.counts_per_rev,
        )  # fmt: skip


def _paper(family: str) -> Scenario:
    from impercept.simulate.mousepad_sponge import SPONGE_N_PER_M  # noqa: PLC0415
    from impercept.simulate.weighing_machine import SPRING_N_PER_M  # noqa: PLC0415

    return Scenario(family, 0, SPRING_N_PER_M if family == "weighing-machine" else SPONGE_N_PER_M)


def _levels(name: str, n: int) -> NDArray[np.float64]:
    lo, hi = RANGES[name]
    if name in _LOG:
        return np.geomspace(lo, hi, n)
    return np.linspace(lo, hi, n)


def suite(family: str | None = None, size: str = "small") -> tuple[Scenario, ...]:
    """The scenarios of ``family`` (None: both, weighing machine first), ``size`` "small" (24
    per family) or "full" (100): the paper's numbers, then a Latin hypercube over ``RANGES``."""
    if size not in SIZES:
        raise ValueError(f"unknown suite size {size!r}; known: {', '.join(SIZES)}")
    families = FAMILIES if family is None else (family,)
    out: list[Scenario] = []
    for fam in families:
        if fam not in FAMILIES:
            raise ValueError(f"unknown scenario family {fam!r}; known: {', '.join(FAMILIES)}")
        n = SIZES[size] - 1
        fam_index = FAMILIES.index(fam)
        rng = np.random.default_rng([fam_index, n])  # fixed: the suite never changes
        cols = {name: rng.permutation(_levels(name, n)) for name in RANGES if name != "counts_per_rev"}
        cpr = rng.permutation(np.resize(np.array(_COUNTS), n))
        out.append(_paper(fam))
        out.extend(
            Scenario(
                fam,
                seed=1000 * fam_index + i + 1,
                env_N_per_m=float(cols["env_N_per_m"][i]),
                speed=float(cols["speed"][i]),
                hand_N_per_m=float(cols["hand_N_per_m"][i]),
                noise_N=float(cols["noise_N"][i]),
                bias_N=float(cols["bias_N"][i]),
                rate_hz=float(np.round(cols["rate_hz"][i])),
                counts_per_rev=float(cpr[i]),
            )
            for i in range(n)
        )
    return tuple(out)
