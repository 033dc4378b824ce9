"""Simulator family B: the two experiments (weighing machine, mousepad-sponge) with other physics.

Written independently of family A (impercept/simulate/weighing_machine.py, mousepad_sponge.py)
to score the segmentation on data it was not tuned on: penalty contact (Hunt-Crossley), LuGre
friction, a hysteretic viscoelastic sponge, the hand as an impedance tracking a reference path
(family_b/dynamics.py); the sensor drifts, is quantised (1/64 N) and noisy; positions are
Cartesian, quantised to 20 um (no encoder kinematics); 200 Hz to 1 kHz.

Truth (``SimulatedLog.changes``): kind "constraint" where the set of active contacts changes (a
contact lost or a stop left for less than 20 ms is no change); kind "stick-slip" where the
tangential speed on a surface crosses 2 mm/s (LuGre has no switch; these count neither way).
``phase_stiffness_N_per_m``: z on the plate's spring (its k), inf on the frame stop and the pad
(2e4 N/m penalty: rigid through Kv), the sponge's static stiffness k0 along y, 0 in free space.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from numpy.typing import NDArray

from impercept.simulate.family_b import dynamics as dyn
from impercept.simulate.log import Change, SimulatedLog

__all__ = ["B_FAMILIES", "ScenarioB", "simulate_b", "suite_b"]

B_FAMILIES = ("weighing-machine", "mousepad-sponge")
BOTTOM_N = 4.9
"""The plate stops on its frame at this spring force [N] (travel = BOTTOM_N / k)."""
_EVENTS = {
    "weighing-machine": {(0, 1): "touch the plate", (1, 2): "bottom out", (2, 1): "leave the stop",
                         (1, 0): "lift off", (0, 2): "touch the plate bottomed", (2, 0): "lift off the stop"},
    "mousepad-sponge": {(0, 1): "touch the pad", (1, 2): "meet the sponge", (2, 1): "leave the sponge",
                        (1, 0): "lift off", (0, 2): "touch the sponge", (2, 0): "lift off the sponge"},
}  # fmt: skip
"""The truth's event name of each change of contact level."""
MIN_DWELL_S = 0.02
SLIP_M_PER_S = 2e-3
FORCE_LSB_N = 1.0 / 64.0
POSITION_LSB_M = 2e-5


@dataclasses.dataclass(frozen=True)
class ScenarioB:
    """One take of family B."""

    family: str
    seed: int
    env_N_per_m: float
    hand_N_per_m: float = 1200.0
    rate_hz: float = 500.0
    noise_N: float = 0.02
    speed: float = 1.0

    @property
    def name(self) -> str:
        k, h = self.env_N_per_m, self.hand_N_per_m
        return f"B-{self.family}-k{k:.4g}-h{h:.4g}-{self.rate_hz:.4g}Hz-s{self.seed}"

    def simulate(self) -> SimulatedLog:
        return simulate_b(self)


def suite_b(family: str, n: int = 12) -> tuple[ScenarioB, ...]:
    """n takes of one experiment: stiffness, hand, rate, noise and speed drawn per seed (fixed)."""
    out = []
    fam = B_FAMILIES.index(family)
    for i in range(n):
        rng = np.random.default_rng([7, fam, i])
        k = float(np.exp(rng.uniform(np.log(150.0), np.log(2000.0))))
        out.append(
            ScenarioB(
                family,
                seed=7000 + 100 * fam + i,
                env_N_per_m=k,
                hand_N_per_m=float(np.exp(rng.uniform(np.log(800.0), np.log(2500.0)))),
                rate_hz=float((200.0, 250.0, 500.0, 1000.0)[i % 4]),
                noise_N=float(np.exp(rng.uniform(np.log(0.005), np.log(0.04)))),
                speed=float(rng.uniform(0.8, 1.25)),
            )
        )
    return tuple(out)


def _reference(times: list[float], points: list[tuple[float, float, float]], t: NDArray[np.float64],
               ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:  # fmt: skip
    """A piecewise quintic (smoothstep) reference through waypoints: position and velocity."""
    wt = np.asarray(times)
    wp = np.asarray(points)
    leg = np.clip(np.searchsorted(wt, t, side="right") - 1, 0, len(wt) - 2)
    t0, t1 = wt[leg], wt[leg + 1]
    s = np.clip((t - t0) / (t1 - t0), 0.0, 1.0)
    shape = s * s * s * (10 - 15 * s + 6 * s * s)
    dshape = 30 * s * s * (1 - s) ** 2 / (t1 - t0)
    x = wp[leg] + (wp[leg + 1] - wp[leg]) * shape[:, None]
    v = (wp[leg + 1] - wp[leg]) * dshape[:, None]
    return x, v


def _params(sc: ScenarioB) -> NDArray[np.float64]:
    p = np.zeros(dyn.N_PRM)
    p[dyn.TIP_KG] = 0.6
    p[dyn.HAND_K] = sc.hand_N_per_m
    p[dyn.HAND_B] = 2.0 * 0.5 * np.sqrt(sc.hand_N_per_m * 0.6)  # damping ratio 0.5
    p[dyn.CONTACT_K] = 2e4
    p[dyn.HC_LAMBDA] = 0.3
    p[dyn.MU_C] = 0.35
    p[dyn.MU_S] = 0.5
    p[dyn.V_S] = 0.005
    p[dyn.SIGMA0] = 2000.0
    p[dyn.SIGMA1] = 2.0 * np.sqrt(2000.0) * 0.1
    p[dyn.SIGMA2] = 0.5
    p[dyn.PLATE_KG] = 0.08
    p[dyn.SPRING_K] = sc.env_N_per_m
    p[dyn.SPRING_B] = 1.5
    p[dyn.TRAVEL] = BOTTOM_N / sc.env_N_per_m
    p[dyn.STOP_K] = 5e4
    p[dyn.STOP_B] = 20.0
    p[dyn.SPONGE_Y] = -0.04
    p[dyn.SPONGE_K0] = sc.env_N_per_m
    p[dyn.SPONGE_K1] = 0.15 * sc.env_N_per_m
    p[dyn.SPONGE_C1] = 0.05 * 0.15 * sc.env_N_per_m  # relaxation time 50 ms
    p[dyn.SPONGE_C] = 1.0
    p[dyn.MODE] = 0.0 if sc.family == "weighing-machine" else 1.0
    return p


def _waypoints(
    sc: ScenarioB, rng: np.random.Generator
) -> tuple[list[float], list[tuple[float, float, float]]]:
    """The hand's reference: times [s] (at speed 1) and points [m]."""
    kh, k = sc.hand_N_per_m, sc.env_N_per_m

    def j(s: float) -> float:
        """A jitter in -s .. s."""
        return float(rng.uniform(-s, s))

    if sc.family == "weighing-machine":
        travel = BOTTOM_N / k
        over = 3.0 / kh  # the hand aims 3 N beyond the stop
        spring_mid = 0.5 * travel + 0.5 * (BOTTOM_N * 0.5) / kh
        pts = [
            (0.0, 0.0, 0.03), (j(1e-3), j(1e-3), 0.004), (j(2e-3), j(2e-3), -spring_mid),
            (j(2e-3), j(2e-3), -0.4 * spring_mid), (j(2e-3), j(2e-3), -travel - BOTTOM_N / kh - over),
            (j(2e-3), j(2e-3), -travel - BOTTOM_N / kh - 0.5 * over), (j(2e-3), j(2e-3), -spring_mid),
            (j(2e-3), j(2e-3), -0.5 * spring_mid), (0.0, 0.0, 0.03),
        ]  # fmt: skip
        times = [0.0, 1.0, 2.0, 2.8, 4.0, 5.0, 6.0, 6.8, 8.0]
    else:
        press = 2.0 / kh  # 2 N on the pad
        depths = [min(d, 6.0 / k) for d in (0.006, 0.010, 0.008)]
        ys = -0.04
        push = [ys - d - 0.5 * k * d / kh for d in depths]  # the hand leads the tip into the sponge
        pts = [(0.0, 0.0, 0.03), (0.0, 0.0, -press)]
        times = [0.0, 1.0 + j(0.1)]
        t = times[-1] + 0.4
        pts.append((j(1e-3), -0.01, -press))
        times.append(t)
        t += 1.0
        pts.append((j(1e-3), ys + 0.002, -press))
        times.append(t)
        for p_y in push:
            t += 0.7
            pts.append((j(1e-3), p_y, -press))
            times.append(t)
            t += 0.5
            pts.append((j(1e-3), ys - 0.5 * (ys - p_y) * 0.3, -press))
            times.append(t)
        t += 0.8
        pts.append((j(1e-3), -0.005, -press))
        times.append(t)
        t += 1.0
        pts.append((0.0, -0.005, 0.03))
        times.append(t)
    return [t / sc.speed for t in times], pts


def _levels(st: NDArray[np.float64], family: str, travel: float) -> NDArray[np.int64]:
    """Contact level per fine sample: weighing 0 free, 1 spring, 2 stop; sponge 0 free, 1 pad,
    2 pad and sponge."""
    touch = st[:, 0] > 0.0
    if family == "weighing-machine":
        return np.where(touch, np.where(st[:, 1] > travel, 2, 1), 0).astype(np.int64)
    return np.where(touch, np.where(st[:, 1] > 0.0, 2, 1), np.where(st[:, 1] > 0.0, 2, 0)).astype(np.int64)


def _debounce(level: NDArray[np.int64], per_s: float) -> NDArray[np.int64]:
    """Runs shorter than MIN_DWELL_S take the level before them."""
    out = level.copy()
    edges = np.flatnonzero(out[1:] != out[:-1]) + 1
    starts = np.concatenate(([0], edges))
    ends = np.concatenate((edges, [len(out)]))
    for a, b in zip(starts[1:], ends[1:], strict=True):
        if (b - a) / per_s < MIN_DWELL_S and b < len(out):
            out[a:b] = out[a - 1]
    return out


def simulate_b(sc: ScenarioB) -> SimulatedLog:
    """One take of family B (deterministic in the scenario)."""
    rng = np.random.default_rng(sc.seed)
    prm = _params(sc)
    times, pts = _waypoints(sc, rng)
    fine_hz = 1.0 / dyn.SUBSTEP_S
    t_fine = np.arange(0.0, times[-1] + 0.5, dyn.SUBSTEP_S)
    x_ref, v_ref = _reference(times, pts, t_fine)
    freq = rng.uniform(7.0, 12.0, (4, 3))
    ph = rng.uniform(0, 2 * np.pi, (4, 3))
    trem = 0.08 * np.sin(2 * np.pi * freq[None] * t_fine[:, None, None] + ph[None]).sum(axis=1)
    x0 = np.asarray(pts[0], dtype=np.float64)
    xs, acc, fs, st = dyn.integrate(x_ref, v_ref, trem, x0, prm)
    step = round(fine_hz / sc.rate_hz)
    idx = np.arange(0, t_fine.size, step)
    period = step * dyn.SUBSTEP_S
    n = idx.size
    time_s = np.arange(n, dtype=np.float64) * float(period)
    # sensor: the tool beyond it (5 g) adds its inertia; bias, drift, noise, quantisation
    f = fs[idx] + 0.005 * acc[idx]
    drift = np.outer(time_s / max(time_s[-1], 1e-9), rng.uniform(-0.08, 0.08, 3))
    walk = np.cumsum(rng.standard_normal((n, 3)), axis=0) * 0.002 * np.sqrt(period)
    f = f + rng.uniform(-0.15, 0.15, 3) + drift + walk + sc.noise_N * rng.standard_normal((n, 3))
    f = np.round(f / FORCE_LSB_N) * FORCE_LSB_N
    p = np.array([0.3, 0.0, 0.1]) + xs[idx]
    p = np.round(p / POSITION_LSB_M) * POSITION_LSB_M
    level = _debounce(_levels(st, sc.family, prm[dyn.TRAVEL]), fine_hz)
    lev = level[idx]
    letters = np.empty(n, dtype="<U1")
    stiff: dict[str, float] = {}
    changes: list[Change] = []
    letter = 0
    by_level = {0: 0.0, 1: sc.env_N_per_m if sc.family == "weighing-machine" else np.inf}
    by_level[2] = np.inf if sc.family == "weighing-machine" else sc.env_N_per_m
    for k in range(n):
        if k > 0 and lev[k] != lev[k - 1]:
            letter += 1
            event = _EVENTS[sc.family].get((int(lev[k - 1]), int(lev[k])), f"level {lev[k - 1]} -> {lev[k]}")
            changes.append(Change(float(time_s[k]), event, chr(64 + letter), chr(65 + letter)))
        letters[k] = chr(65 + letter)
        stiff[letters[k]] = float(by_level[int(lev[k])])
    # stick/slip: tangential speed across SLIP_M_PER_S while touching (neither way in the score)
    slip = _debounce(((st[:, 2] > SLIP_M_PER_S) & (st[:, 0] > 0)).astype(np.int64), fine_hz)[idx] > 0
    for k in (np.flatnonzero(slip[1:] != slip[:-1]) + 1).tolist():
        ph_ = str(letters[k])
        changes.append(Change(float(time_s[k]), "slip" if slip[k] else "stick", ph_, ph_, kind="stick-slip"))
    changes.sort(key=lambda c: c.t_s)
    return SimulatedLog(
        scenario=f"B-{sc.family}", time_s=time_s, p_r_m=p, f_N=f, phase=letters, changes=tuple(changes),
        phase_stiffness_N_per_m=stiff, seed=sc.seed,
    )  # fmt: skip
