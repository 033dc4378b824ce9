"""Simulator family C: the two experiments (weighing machine, mousepad-sponge), physics written
apart from families A and B, as the held-out set nobody tunes on.

Rigid unilateral contacts solved as an LCP per step and Coulomb-Stribeck friction as a per-step
impulse (stepping.py), a Kelvin-Voigt sponge with an exponential static curve (sponge.py), a
minimum-jerk PD hand with a position tremor (hand.py), a low-passed force sensor with a
wandering offset (sensor.py), positions through the Mini-Robot's encoders (encoders.py).
100 Hz to 1 kHz. Truth (truth.py) in family B's conventions.

``phase_stiffness_N_per_m``: z on the plate's spring (its k), inf on the stop and the pad
(rigid constraints), 0 in free space; the sponge's phase along y: the least-squares slope of
its static curve F_s over the phase's indentations (``RunC.sponge_depth_m`` and
``RunC.sponge_static_N`` give it per sample).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from numpy.typing import NDArray

from impercept.simulate.family_c import stepping as stp
from impercept.simulate.family_c.encoders import tip_through_encoders
from impercept.simulate.family_c.hand import min_jerk, tremor_m
from impercept.simulate.family_c.sensor import low_pass, sensor_offset
from impercept.simulate.family_c.sponge import depth_for_force, sponge_static
from impercept.simulate.family_c.truth import SLIP_M_PER_S, contact_levels, debounce, truth_changes
from impercept.simulate.log import SimulatedLog

__all__ = [
    "CLEAN_FIRST",
    "C_FAMILIES",
    "PhysicsC",
    "RunC",
    "ScenarioC",
    "run_c",
    "simulate_c",
    "suite_c",
    "take_c",
]

C_FAMILIES = ("weighing-machine", "mousepad-sponge")
C_RATES_HZ = (100.0, 200.0, 500.0, 1000.0, 100.0, 250.0)
"""Sample rates of the suite's takes in turn (the real demonstrations are about 100 Hz)."""


@dataclasses.dataclass(frozen=True)
class PhysicsC:
    """The fixed physical constants of family C (SI units)."""

    tip_kg: float = 0.35
    """Effective mass of the arm at the tip, with the hand's [kg]."""
    tool_kg: float = 0.004
    """The tool beyond the sensor (the ball) [kg]: the sensor also reads its inertia."""
    hand_damping_ratio: float = 0.7
    mu_s: float = 0.45
    mu_c: float = 0.3
    stribeck_m_per_s: float = 0.004
    plate_kg: float = 0.06
    plate_N_s_per_m: float = 0.8
    bottom_N: float = 4.9
    """The plate stops on its frame at this spring force [N] (travel = bottom_N / k)."""
    sponge_face_m: float = -0.04
    """y of the sponge's face relative to the start [m]: the sponge fills y < sponge_face_m."""
    sponge_d0_m: float = 0.008
    sponge_tau_s: float = 0.02
    max_step_s: float = 2e-4
    """Longest integration step [s]: each sample period is cut into whole steps no longer."""
    drift_tau_s: float = 4.0


@dataclasses.dataclass(frozen=True)
class ScenarioC:
    """One take of family C."""

    family: str
    seed: int
    env_N_per_m: float
    """The plate's spring k, or the sponge's tangent stiffness at zero indentation k0 [N/m]."""
    hand_N_per_m: float = 1200.0
    rate_hz: float = 100.0
    noise_N: float = 0.02
    speed: float = 1.0
    """Time scale of the hand's moves (2: twice as fast)."""
    tremor_N: float = 0.06
    """RMS per axis of the tremor's pull [N] through the hand's stiffness: its displacement is
    tremor_N / hand_N_per_m (a stiff grip shakes less; 0.01 to 0.17 mm over the suite), and the
    hand's damping passes its velocity on too."""
    tremor_hz: float = 10.0
    bandwidth_hz: float = 200.0
    physics: PhysicsC = PhysicsC()

    @property
    def name(self) -> str:
        k, h = self.env_N_per_m, self.hand_N_per_m
        return f"C-{self.family}-k{k:.4g}-h{h:.4g}-{self.rate_hz:.4g}Hz-s{self.seed}"

    def simulate(self) -> SimulatedLog:
        return simulate_c(self)


def take_c(family: str, i: int) -> ScenarioC:
    """The i-th take of one experiment: every draw from a generator seeded by (11, family, i)."""
    fam = C_FAMILIES.index(family)
    rng = np.random.default_rng([11, fam, i])
    return ScenarioC(
        family,
        seed=11000 + 100 * fam + i,
        env_N_per_m=float(np.exp(rng.uniform(np.log(150.0), np.log(2000.0)))),
        hand_N_per_m=float(np.exp(rng.uniform(np.log(600.0), np.log(2500.0)))),
        rate_hz=C_RATES_HZ[i % len(C_RATES_HZ)],
        noise_N=float(np.exp(rng.uniform(np.log(0.005), np.log(0.05)))),
        speed=float(rng.uniform(0.7, 1.4)),
        tremor_N=float(rng.uniform(0.02, 0.1)),
        tremor_hz=float(rng.uniform(8.0, 12.0)),
        bandwidth_hz=float(rng.uniform(100.0, 300.0)),
    )


def suite_c(family: str, n: int = 12, first: int = 0) -> tuple[ScenarioC, ...]:
    """n takes of one experiment from take ``first`` on (fixed seeds): stiffness 150 to 2000 N/m
    (log-uniform), hand 600 to 2500 N/m, rate 100 Hz to 1 kHz, noise, speed, tremor and sensor
    bandwidth drawn. Takes 0 .. 23 were looked at (their structure, and 0 .. 11's k_env along the
    normal); ``CLEAN_FIRST`` on were not, until the k_env check was final (bench_segmentation).
    first + n <= 100 keeps the run seeds (11000 + 100 family + i) of the experiments apart."""
    if first + n > 100:
        raise ValueError(
            f"suite_c: takes {first} .. {first + n - 1} would share run seeds with the next experiment"
        )
    return tuple(take_c(family, i) for i in range(first, first + n))


CLEAN_FIRST = 50
"""The first take of family C's clean k_env set: no one looked at takes 50 on before the check
along the contact normal was fixed (takes 0 .. 11 were studied to find its error)."""


@dataclasses.dataclass(frozen=True)
class RunC:
    """A take with the true traces behind its log, per sample."""

    log: SimulatedLog
    tip_m: NDArray[np.float64]
    """(N, 3) true tip position relative to the start's origin [m]."""
    tip_m_per_s: NDArray[np.float64]
    """(N, 3) true tip velocity [m/s]."""
    force_N: NDArray[np.float64]
    """(N, 3) true force the tip applies to the environment [N] (no sensor)."""
    state: NDArray[np.float64]
    """(N, stepping.N_STATE) the integrator's state (contact forces, plate, sponge)."""
    level: NDArray[np.int64]
    """(N,) contact level before the dwell rule (truth.contact_levels)."""
    sponge_depth_m: NDArray[np.float64]
    """(N,) the tip's indentation of the sponge [m] (0 for the weighing machine)."""
    sponge_static_N: NDArray[np.float64]
    """(N,) the sponge's static force F_s at that indentation [N]."""
    step_s: float
    """The integration step [s]."""


def _params(sc: ScenarioC) -> NDArray[np.float64]:
    ph = sc.physics
    p = np.zeros(stp.N_PRM)
    p[stp.TIP_KG] = ph.tip_kg
    p[stp.HAND_K] = sc.hand_N_per_m
    p[stp.HAND_B] = 2.0 * ph.hand_damping_ratio * math.sqrt(sc.hand_N_per_m * ph.tip_kg)
    p[stp.MU_S] = ph.mu_s
    p[stp.MU_C] = ph.mu_c
    p[stp.V_S] = ph.stribeck_m_per_s
    p[stp.PLATE_KG] = ph.plate_kg
    p[stp.SPRING_K] = sc.env_N_per_m
    p[stp.SPRING_B] = ph.plate_N_s_per_m
    p[stp.TRAVEL] = ph.bottom_N / sc.env_N_per_m
    p[stp.SPONGE_Y] = ph.sponge_face_m
    p[stp.SPONGE_K0] = sc.env_N_per_m
    p[stp.SPONGE_D0] = ph.sponge_d0_m
    p[stp.SPONGE_TAU] = ph.sponge_tau_s
    p[stp.MODE] = 0.0 if sc.family == "weighing-machine" else 1.0
    return p


def via_points(sc: ScenarioC, rng: np.random.Generator) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The hand's via points: times (W,) [s] and positions (W, 3) [m] relative to the start."""
    ph, kh, k = sc.physics, sc.hand_N_per_m, sc.env_N_per_m

    def jit(size: float) -> float:
        return float(rng.uniform(-size, size))

    def dur(base: float) -> float:  # each leg's duration varies by +-15% around the take's speed
        return base * (1.0 + jit(0.15)) / sc.speed

    pts: list[tuple[float, float, float]] = [(0.0, 0.0, 0.03), (0.0, 0.0, 0.03)]
    times = [0.0, 0.3]
    if sc.family == "weighing-machine":
        travel = ph.bottom_N / k
        over = float(rng.uniform(2.0, 4.0))  # the hand pushes this far past the stop's force [N]

        def on_spring(frac: float) -> float:  # the hand's z for a tip resting at frac of travel
            return -frac * travel - frac * ph.bottom_N / kh

        legs = [
            (0.0015, 1.0), (on_spring(0.5), 0.9), (on_spring(0.25), 0.6),
            (-travel - (ph.bottom_N + over) / kh, 1.0), (-travel - (ph.bottom_N + 0.5 * over) / kh, 0.8),
            (on_spring(0.45), 0.8), (0.03, 1.0),
        ]  # fmt: skip
        for z, base in legs:
            pts.append((jit(2e-3), jit(2e-3), z))
            times.append(times[-1] + dur(base))
    else:
        d0, face = ph.sponge_d0_m, ph.sponge_face_m
        press = float(rng.uniform(1.5, 3.0))  # on the pad [N]
        zp = -press / kh
        fric = ph.mu_c * press  # the pad's friction the hand pushes through while sliding
        pts += [(0.0, 0.0, 0.0015), (0.0, 0.0, zp), (jit(1e-3), face + 0.004, zp)]
        times += [times[-1] + dur(1.0), times[-1] + dur(1.0) + dur(0.5)]
        times.append(times[-1] + dur(1.2))
        for push in rng.uniform(2.0, 5.0, 3).tolist():  # static sponge force of each push [N]
            into = face - depth_for_force(push, k, d0) - (push + fric) / kh
            back = face - depth_for_force(0.8, k, d0) - (0.8 - fric) / kh  # keeps about 0.8 N
            for y, base in ((into, 0.7), (back, 0.5)):
                pts.append((jit(1e-3), y, zp))
                times.append(times[-1] + dur(base))
        pts += [(jit(1e-3), -0.005, zp), (0.0, -0.005, 0.03)]
        times += [times[-1] + dur(1.2)]
        times.append(times[-1] + dur(1.0))
    pts.append(pts[-1])
    times.append(times[-1] + 0.5)
    return np.asarray(times), np.asarray(pts, dtype=np.float64)


ORIGIN_M = {"weighing-machine": (0.22, -0.02, 0.06), "mousepad-sponge": (0.24, 0.03, 0.05)}
"""The start of each experiment in the robot's base frame [m] (within the Mini-Robot's reach)."""


def run_c(sc: ScenarioC) -> RunC:
    """One take of family C with its true traces (deterministic in the scenario)."""
    ph = sc.physics
    rng = np.random.default_rng(sc.seed)
    via_s, via_m = via_points(sc, rng)
    sub = math.ceil(1.0 / (sc.rate_hz * ph.max_step_s))  # whole steps per sample
    period = 1.0 / sc.rate_hz
    dt = period / sub
    n = int(via_s[-1] / period)
    t_fine = np.arange(n * sub, dtype=np.float64) * dt
    x_ref, v_ref = min_jerk(t_fine, via_s, via_m)
    trem_x, trem_v = tremor_m(t_fine.size, dt, rng, sc.tremor_hz, sc.tremor_N / sc.hand_N_per_m)
    xs, vs, fs, st = stp.integrate_c(x_ref + trem_x, v_ref + trem_v, via_m[0].copy(), _params(sc), dt)
    # sensor: contact force plus the tool's inertia, low-passed at the fine step, then sampled
    acc = np.diff(np.vstack([np.zeros((1, 3)), vs]), axis=0) / dt
    felt = low_pass(np.ascontiguousarray(fs + ph.tool_kg * acc), dt, sc.bandwidth_hz)
    idx = np.arange(n) * sub + (sub - 1)  # each sample at the end of its period
    time_s = (idx + 1).astype(np.float64) * dt  # the time after the sample's step
    f = felt[idx] + sensor_offset(n, period, rng, 0.2, 0.03, ph.drift_tau_s)
    f = f + sc.noise_N * rng.standard_normal((n, 3))
    p_true = np.asarray(ORIGIN_M[sc.family]) + xs[idx]
    p_r, counts = tip_through_encoders(p_true)
    raw = contact_levels(st)
    level = debounce(raw, dt)[idx]
    slipping = debounce(((st[:, stp.SLIP_SPEED] > SLIP_M_PER_S) & (raw > 0)).astype(np.int64), dt)[idx] > 0
    letters, changes = truth_changes(sc.family, time_s, level, slipping)
    depth = st[idx, stp.SPONGE_D]
    static = sponge_static(depth, sc.env_N_per_m, ph.sponge_d0_m)
    stiff: dict[str, float] = {}
    for letter, lev in zip(letters.tolist(), level.tolist(), strict=True):
        if letter in stiff:
            continue
        if lev == 0:
            stiff[letter] = 0.0
        elif sc.family == "weighing-machine":
            stiff[letter] = sc.env_N_per_m if lev == 1 else math.inf
        elif lev == 1:
            stiff[letter] = math.inf
        else:
            inside = (letters == letter) & (depth > 0)
            stiff[letter] = (
                float(np.polyfit(depth[inside], static[inside], 1)[0])
                if np.count_nonzero(inside) >= 10
                else sc.env_N_per_m
            )
    log = SimulatedLog(
        scenario=f"C-{sc.family}", time_s=time_s, p_r_m=p_r, f_N=f, phase=letters, changes=tuple(changes),
        phase_stiffness_N_per_m=stiff, seed=sc.seed, counts=counts,
    )  # fmt: skip
    return RunC(log, xs[idx], vs[idx], fs[idx], st[idx], raw[idx], depth, static, dt)


def simulate_c(sc: ScenarioC) -> SimulatedLog:
    """One take of family C as a log with its truth (deterministic in the scenario)."""
    return run_c(sc).log
