"""The paper's Experiment II: slide on a mouse pad to a sponge, push into it, slide back, lift.

Phases (the paper's Fig. 3(c)(d)), one letter per set of active constraints, in time order:
A free approach in -z; B on the board, sliding in -y towards the sponge; C on the board and in
the sponge, pushing into it three times (the tip stays in touch between pushes, as the paper's
procedure asks); D on the board again, leaving the sponge and sliding back in +y; E free again,
lifted in +z. If the tip lost the sponge between pushes (it does not with the defaults), the
letters would go on in time order: C sponge, D board, E sponge, F board, G free.

``phase_stiffness_N_per_m`` gives each phase's true stiffness along its principal constrained
direction: z on the board alone (the board's 3e4 N/m: nearly rigid through Kv = 700 N/m), y in
the sponge (its base stiffness k0, 300 N/m; its tangent stiffness at an indentation d is
k0 (1 + 3 (d / d0)^2), 1.75 k0 at d = 6 mm), 0 in free space (z).

The board (board_sponge.py) is a 3e4 N/m, 30 N s/m spring in z with stick-slip bristle friction
(mu = 0.5) in the plane; the sponge stands on it with its face 40 mm in -y of the touch-down
point and pushes back along +y with k0 d (1 + (d / 12 mm)^2) + 2 N s/m * dd/dt. The hand
(1500 N/m, 40 N s/m, 8-12 Hz tremor, minimum-jerk moves) presses down with about 2 N, so the
friction while sliding is about 1 N; it aims the three pushes at indentations of 6, 10 and 8 mm
(each +-10%; less for a stiff sponge: at most 6 N of sponge force) and backs off to 1.5 mm (at
most half the push) between pushes. Sensor and encoders as in weighing_machine.py. The log lasts
8.1 s at speed 1; with seed 0 the tip touches down at 0.85 s, meets the sponge at 2.42 s,
leaves it at 5.46 s and lifts off at 7.33 s, with 20 stick-slip switches in between.

Ground truth ``changes``: kind "constraint" where the set of active constraints changes
(touch-down on the board, sponge contact, sponge release, lift-off; a contact lost by less than
0.1 mm is not lost), and kind "stick-slip" where the tip starts slipping over the board or
sticks again while staying on it ("slip", "stick"): a slip that moves the friction contact by
less than 0.1 mm, or a stick or slip shorter than 20 ms, is no switch.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
from numpy.typing import NDArray

from impercept.simulate.board_sponge import BoardSponge, BoardSpongeRun, simulate_board_sponge, sponge_force
from impercept.simulate.encoders import through_encoders
from impercept.simulate.hand import minimum_jerk_path, tremor
from impercept.simulate.log import Change, SimulatedLog

__all__ = [
    "BOARD_N_PER_M",
    "SPONGE_N_PER_M",
    "MousepadSpongeRun",
    "run_mousepad_sponge",
    "simulate_mousepad_sponge",
]

SUBSTEPS = 10
BOARD_N_PER_M = 3e4
SPONGE_N_PER_M = 300.0
PRESS_N = 2.0
"""The hand's intended normal force on the board [N]."""
PUSH_DEPTHS_M = (0.006, 0.010, 0.008)
"""The indentations the hand aims the three pushes at [m]."""
PUSH_MAX_N = 6.0
"""Largest sponge force the hand means to push with [N]: a stiff sponge is indented less."""
BACK_OFF_M = 0.0015
"""The indentation the hand backs off to between pushes [m] (at most half the push's)."""
HYSTERESIS_M = 0.1e-3
MIN_DWELL_S = 0.02


def _waypoints(
    surface: BoardSponge, k_hand: float, rng: np.random.Generator
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The hand's desired tip positions: times (W,) [s] at speed 1 and points (W, 3) [m]."""
    z_press = -PRESS_N / k_hand - PRESS_N / surface.board_N_per_m
    friction = surface.mu * PRESS_N
    y_s = surface.sponge_face_m

    def aim(depth_m: float, pushing: bool) -> float:
        """Desired y [m] that brings the tip to ``depth_m`` in the sponge against the friction
        (the hand's force balances the sponge's and the friction, which opposes the motion)."""
        force = float(sponge_force(surface, np.array(depth_m)))
        return y_s - depth_m - (force + (friction if pushing else -friction)) / k_hand

    grid = np.linspace(0.0, 0.02, 2001)
    max_depth = float(grid[np.searchsorted(sponge_force(surface, grid), PUSH_MAX_N) - 1])
    pts: list[tuple[float, float, float]] = [(0.0, 0.0, 0.03), (1.0, 0.0, z_press), (1.4, 0.0, z_press)]
    pts.append((2.6, y_s - 0.0015, z_press))  # slide in -y until the sponge is touched
    t = 2.6
    for j, depth in enumerate(PUSH_DEPTHS_M):
        d = min(depth * rng.uniform(0.9, 1.1), max_depth)
        t += 0.5
        pts.append((t, aim(d, pushing=True), z_press))
        if j < len(PUSH_DEPTHS_M) - 1:
            t += 0.5
            pts.append((t, aim(min(BACK_OFF_M, d / 2), pushing=False), z_press))
    pts += [(t + 0.5, y_s + 0.003, z_press), (t + 1.7, friction / k_hand, z_press),
            (t + 2.0, friction / k_hand, z_press), (t + 3.0, 0.0, 0.03)]  # fmt: skip
    wp_t = np.array([p[0] for p in pts])
    wp = np.array([p[1:] for p in pts])
    wp = np.column_stack([np.zeros(len(pts)), wp])
    on_board = wp[:, 2] < 0.0  # on the board the hand barely moves in x, as in the paper
    wp[:, 0] = np.where(on_board, 0.2e-3, 3e-3) * rng.uniform(-1.0, 1.0, len(pts))
    return wp_t, wp


def _hysteresis(depth_m: NDArray[np.float64], hysteresis_m: float = HYSTERESIS_M) -> NDArray[np.bool_]:
    """In contact per sample: from depth > 0 until depth < -hysteresis_m."""
    out = np.zeros(len(depth_m), dtype=bool)
    on = False
    for k, d in enumerate(depth_m):
        if not on and d > 0.0:
            on = True
        elif on and d < -hysteresis_m:
            on = False
        out[k] = on
    return out


def _slipping(run: BoardSpongeRun, on_board: NDArray[np.bool_], period_s: float) -> NDArray[np.bool_]:
    """Slipping per sample on the board, debounced: a run of sticking or slipping samples shorter
    than 20 ms joins its neighbours, and a slip that moves the contact by less than 0.1 mm is
    none."""
    slip = (run.slide_m > 0.0) & on_board
    min_len = max(1, round(MIN_DWELL_S / period_s))
    for pass_value in (False, True):  # first close short sticks, then drop short slips
        k = 0
        n = len(slip)
        while k < n:
            if not on_board[k] or slip[k] != pass_value:
                k += 1
                continue
            j = k
            while j < n and on_board[j] and slip[j] == pass_value:
                j += 1
            inside = k > 0 and on_board[k - 1] and j < n and on_board[j]
            if pass_value is False and inside and j - k < min_len:
                slip[k:j] = True
            if pass_value is True and (j - k < min_len or run.slide_m[k:j].sum() < HYSTERESIS_M):
                slip[k:j] = False
            k = j
    return slip


# (from, to) constraint state (1: board, 2: sponge, 3: both) -> event
_EVENTS = {
    (0, 1): "touch-down", (1, 0): "lift-off", (1, 3): "sponge-contact", (3, 1): "sponge-release",
    (0, 2): "sponge-contact", (2, 0): "sponge-release", (2, 3): "touch-down", (3, 2): "lift-off",
}  # fmt: skip


@dataclasses.dataclass(frozen=True)
class MousepadSpongeRun:
    """A simulated Experiment II with the true contact state behind it."""

    log: SimulatedLog
    surface: BoardSponge
    true: BoardSpongeRun
    """The integrator's true state per sample (positions before the encoders, forces before
    the sensor's noise and bias)."""
    on_board: NDArray[np.bool_]
    """(N,) in contact with the board (with the 0.1 mm hysteresis)."""
    in_sponge: NDArray[np.bool_]
    """(N,) in contact with the sponge (with the 0.1 mm hysteresis)."""
    slipping: NDArray[np.bool_]
    """(N,) slipping over the board (debounced; False off the board)."""


def run_mousepad_sponge(
    seed: int = 0,
    *,
    period_s: float = 1e-3,
    sponge_N_per_m: float = SPONGE_N_PER_M,
    board_N_per_m: float = BOARD_N_PER_M,
    mu: float = 0.5,
    noise_N: float = 0.02,
    bias_N: float = 0.1,
    encoders: bool = True,
    counts_per_rev: float | None = None,
    tremor_N: float = 0.15,
    speed: float = 1.0,
    hand_N_per_m: float = 1500.0,
) -> MousepadSpongeRun:
    """Simulate Experiment II (module docstring); ``speed`` > 1 runs the same procedure faster,
    ``counts_per_rev`` overrides the encoders' resolution (counts per joint revolution)."""
    rng = np.random.default_rng(seed)
    surface = BoardSponge(board_N_per_m=board_N_per_m, mu=mu, sponge_N_per_m=sponge_N_per_m)
    wp_t, wp = _waypoints(surface, hand_N_per_m, rng)
    wp_t = (wp_t + np.concatenate(([0.0], rng.uniform(-0.05, 0.05, len(wp_t) - 2), [0.0]))) / speed
    n_out = round(float(wp_t[-1]) / period_s) + 1
    t_fine = np.arange(n_out * SUBSTEPS, dtype=np.float64) * (period_s / SUBSTEPS)
    x_d, v_d = minimum_jerk_path(t_fine, wp_t, wp)
    f_tremor = tremor(t_fine, rng, tremor_N)
    true = simulate_board_sponge(x_d, v_d, f_tremor, SUBSTEPS, period_s, surface, k_hand=hand_N_per_m)
    n = true.p_m.shape[0]
    time_s = np.arange(n, dtype=np.float64) * period_s
    p_r = np.array([0.25, 0.05, 0.12]) + true.p_m  # the touch-down point, in the robot's base frame
    counts = None
    if encoders:  # as the paper's encoders resolve the tip (simulate/encoders.py)
        p_r, counts = through_encoders(p_r, counts_per_rev)
    f_meas = true.f_N + rng.uniform(-bias_N, bias_N, size=3) + noise_N * rng.standard_normal((n, 3))

    on_board = _hysteresis(true.board_depth_m)
    in_sponge = _hysteresis(true.sponge_depth_m)
    slipping = _slipping(true, on_board, period_s)
    state = on_board.astype(np.int64) + 2 * in_sponge.astype(np.int64)
    letters = "ABCDEFGHIJKLMNOPQRSTUVWXYZ"
    starts = np.concatenate(([0], np.flatnonzero(state[1:] != state[:-1]) + 1))
    phase = np.empty(n, dtype="<U1")
    k_phase: dict[str, float] = {}
    changes: list[Change] = []
    for j, k0 in enumerate(starts):
        k1 = starts[j + 1] if j + 1 < len(starts) else n
        letter = letters[min(j, len(letters) - 1)]
        phase[k0:k1] = letter
        s = int(state[k0])
        k_phase[letter] = {0: 0.0, 1: board_N_per_m}.get(s, sponge_N_per_m)
        if j > 0:
            key = (int(state[k0 - 1]), s)
            event = _EVENTS.get(key, "contact-change")
            changes.append(Change(float(time_s[k0]), event, str(phase[k0 - 1]), letter))
    for k in np.flatnonzero((slipping[1:] != slipping[:-1]) & on_board[1:] & on_board[:-1]) + 1:
        event = "slip" if slipping[k] else "stick"
        changes.append(Change(float(time_s[k]), event, str(phase[k]), str(phase[k]), kind="stick-slip"))
    changes.sort(key=lambda c: (c.t_s, c.kind != "constraint"))
    log = SimulatedLog(
        scenario="mousepad-sponge", time_s=time_s, p_r_m=p_r, f_N=f_meas, phase=phase,
        changes=tuple(changes), phase_stiffness_N_per_m=k_phase, seed=seed, counts=counts,
        counts_per_rev=counts_per_rev,
    )  # fmt: skip
    return MousepadSpongeRun(log, surface, true, on_board, in_sponge, slipping)


def simulate_mousepad_sponge(seed: int = 0, **kwargs: Any) -> SimulatedLog:
    """Simulate Experiment II; keyword arguments as ``run_mousepad_sponge``."""
    return run_mousepad_sponge(seed, **kwargs).log
