"""A hand-guided wiping demonstration, recorded as the shared real demonstrations are.

A person guides a tool down onto a stiff surface, wipes in circles while pushing, lifts, and
may come back for another stroke; about 100 Hz. What makes such a log hard for a contact
detector is copied from how these demonstrations are recorded (../shared/data/README.md), not
from any one of them:

- the push is the person's: it ramps up and down over ``ramp_s`` (0.3-1.5 s), wipes at 10-38 N
  with a slow oscillation (0.5-1 Hz, ``wobble`` of its level) and brief ease-offs to a few N;
- the sensor's free level is not zero (``bias_N``), and its offset shifts with the tool's
  orientation by a few N (the tool's weight in the tilting sensor frame: ``tilt_N``);
- friction pushes back along the wiping motion (``mu``).

The surface is a stiff spring (``k_surface``): in contact the tip's height is the surface's
minus push / k. ``raster_wiping`` is a second kind: one long contact over which the tool
rasters a patch (strokes back and forth, the tip stopping at each reversal, friction turning
with it) while the push oscillates faster (1-3 Hz), as a palpation or a polishing pass would.
No truth is defined here: a test applies the project's force ruler to the noiseless force
(``f_clean_N``).
"""

from __future__ import annotations

import dataclasses

import numpy as np
from numpy.typing import NDArray

__all__ = ["HandWiping", "Stroke", "hand_wiping", "random_strokes", "raster_path", "raster_wiping"]


@dataclasses.dataclass(frozen=True)
class Stroke:
    """One contact: pushing from ``t_on_s`` to ``t_off_s`` (the ramps' starts: up at t_on,
    down ending at t_off), at ``level_N`` with ease-offs at ``ease_s`` (centres)."""

    t_on_s: float
    t_off_s: float
    level_N: float
    ramp_up_s: float
    ramp_down_s: float
    wobble_hz: float
    ease_s: tuple[float, ...] = ()


@dataclasses.dataclass(frozen=True)
class HandWiping:
    time_s: NDArray[np.float64]
    p_r_m: NDArray[np.float64]
    f_N: NDArray[np.float64]
    """What the sensor reads: the push and friction, offset and bias, noise."""
    f_clean_N: NDArray[np.float64]
    """The same without noise."""
    push_N: NDArray[np.float64]
    """The person's push on the surface (>= 0), the noiseless normal force."""
    strokes: tuple[Stroke, ...]


def _smoothstep(x: NDArray[np.float64]) -> NDArray[np.float64]:
    """0 below 0, 1 above 1, 3x^2 - 2x^3 between (a ramp with zero slope at both ends)."""
    c = np.clip(x, 0.0, 1.0)
    return c * c * (3.0 - 2.0 * c)


def _push(
    t: NDArray[np.float64], s: Stroke, wobble: float, ease_N: float, ease_len_s: float
) -> NDArray[np.float64]:
    """The push of one stroke [N]: ramps, level with its oscillation, ease-offs."""
    up = _smoothstep((t - s.t_on_s) / s.ramp_up_s)
    down = 1.0 - _smoothstep((t - (s.t_off_s - s.ramp_down_s)) / s.ramp_down_s)
    level = s.level_N * (1.0 + wobble * np.sin(2 * np.pi * s.wobble_hz * (t - s.t_on_s)))
    f = level * np.minimum(up, down)
    for c in s.ease_s:  # a brief ease-off: down to ease_N and back, a raised-cosine dip
        x = np.clip((t - c) / ease_len_s, -1.0, 1.0)
        dip = 0.5 * (1.0 + np.cos(np.pi * x))  # 1 at the centre, 0 beyond +- ease_len_s
        f = f - dip * np.maximum(f - ease_N, 0.0)
    return f


def hand_wiping(
    strokes: tuple[Stroke, ...],
    *,
    duration_s: float,
    period_s: float = 0.01,
    wobble: float = 0.25,
    ease_N: float = 3.0,
    ease_len_s: float = 0.35,
    bias_N: tuple[float, float, float] = (0.4, -0.7, 0.9),
    tilt_N: float = 3.0,
    mu: float = 0.3,
    k_surface: float = 20_000.0,
    surface_z_m: float = 0.35,
    noise_N: float = 0.02,
    seed: int = 0,
    path_m: NDArray[np.float64] | None = None,
    slip_speed_mps: float = 0.002,
) -> HandWiping:
    """The demonstration (module doc); time 0 .. duration_s at period_s. ``path_m`` (N, 2): the
    tip's path in the surface's plane instead of the circles (``raster_path``), with friction
    against its velocity, mu push v / sqrt(|v|^2 + slip_speed_mps^2) (Coulomb's sign made
    continuous through a reversal)."""
    rng = np.random.default_rng(seed)
    t: NDArray[np.float64] = np.arange(round(duration_s / period_s), dtype=np.float64) * period_s
    push = np.zeros_like(t)
    for s in strokes:
        push = np.maximum(push, _push(t, s, wobble, ease_N, ease_len_s))
    # the hand: above the surface between strokes (down over 1 s before each, up after), in
    # contact the tip sits push / k below the surface; circles of 3 cm at 0.8 Hz throughout
    height = np.full_like(t, 0.3)
    for s in strokes:
        near = np.minimum(_smoothstep((t - (s.t_on_s - 1.2)) / 1.2), 1.0 - _smoothstep((t - s.t_off_s) / 1.2))
        height = np.minimum(height, 0.3 * (1.0 - near))
    z = surface_z_m + height - push / k_surface
    w = 2 * np.pi * 0.8
    if path_m is None:
        x = 0.03 * np.cos(w * t) - 0.42
        y = 0.03 * np.sin(w * t) + 0.02
        # friction against the wiping velocity, mu * push
        v = np.column_stack([-0.03 * w * np.sin(w * t), 0.03 * w * np.cos(w * t)])
        v_unit = v / np.linalg.norm(v, axis=1, keepdims=True)
    else:
        x, y = path_m[:, 0] - 0.42, path_m[:, 1] + 0.02
        v = np.gradient(path_m, period_s, axis=0)
        v_unit = v / np.sqrt(np.sum(v * v, axis=1, keepdims=True) + slip_speed_mps**2)
    p = np.column_stack([x, y, z])
    fric = -mu * push[:, None] * v_unit
    # the tool's weight in a sensor frame that tilts: the person holds the tool in one pose
    # while free and another while wiping (the pose changes as the tool comes down and goes
    # up), and wobbles it slowly; the offset moves by up to about tilt_N along every axis
    poses = rng.uniform(-1.0, 1.0, size=(2 * len(strokes) + 1, 3))
    offset = np.repeat(poses[:1], t.size, axis=0)
    for i, s in enumerate(strokes):
        into = _smoothstep((t - (s.t_on_s - 1.0)) / 1.2)[:, None]  # approaching: to the wiping pose
        out = _smoothstep((t - s.t_off_s) / 1.2)[:, None]  # lifting: to the next free pose
        offset = offset + into * (poses[2 * i + 1] - poses[2 * i])
        offset = offset + out * (poses[2 * i + 2] - poses[2 * i + 1])
    phase = rng.uniform(0, 2 * np.pi, size=3)
    wobble_pose = np.sin(2 * np.pi * np.array([0.07, 0.11, 0.05]) * t[:, None] + phase)
    offset = tilt_N * (offset + 0.3 * wobble_pose)
    # the tool pushes down: the sensor reads fz < 0 (as the shared demonstrations)
    clean = np.column_stack([fric[:, 0], fric[:, 1], -push]) + offset + np.asarray(bias_N)
    noisy = clean + rng.normal(0.0, noise_N, size=clean.shape)
    return HandWiping(t, p, noisy, clean, push, strokes)


def random_strokes(seed: int, n_strokes: int | None = None) -> tuple[tuple[Stroke, ...], float]:
    """(strokes, duration) of a demonstration drawn from the ranges in the module doc: a 2-3 s
    approach, 1 to 3 strokes of 4-10 s with 2-4 s lifts between them, a 2-3 s retreat."""
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 4)) if n_strokes is None else n_strokes
    t = float(rng.uniform(2.0, 3.0))
    out = []
    for _ in range(n):
        length = float(rng.uniform(4.0, 10.0))
        up, down = float(rng.uniform(0.3, 1.5)), float(rng.uniform(0.3, 1.5))
        n_ease = int(rng.integers(0, 3))
        lo, hi = t + up + 1.0, t + length - down - 1.0
        eases = tuple(sorted(float(rng.uniform(lo, hi)) for _ in range(n_ease)))
        if len(eases) == 2 and eases[1] - eases[0] < 1.5:
            eases = eases[:1]
        out.append(Stroke(t, t + length, float(rng.uniform(10.0, 38.0)), up, down,
                          float(rng.uniform(0.5, 1.0)), eases))  # fmt: skip
        t += length + float(rng.uniform(2.0, 4.0))
    return tuple(out), t - 2.0 + float(rng.uniform(2.0, 3.0))


def raster_path(
    t: NDArray[np.float64],
    half_length_m: float,
    stroke_s: float,
    spacing_m: float,
    width_m: float,
    angle: float,
) -> NDArray[np.float64]:
    """(N, 2): a raster over a patch of the surface: strokes back and forth of +- half_length_m
    (one there and back every stroke_s, a smoothstep between reversals, so the tip stops at each),
    the lines advancing sideways by spacing_m per stroke and turning back at +- width_m / 2 (a
    triangle wave), the whole turned by ``angle`` in the plane."""
    phase = (t / stroke_s) % 1.0  # 0 .. 1: there (0 .. 0.5), back (0.5 .. 1)
    tri = np.where(phase < 0.5, 2.0 * phase, 2.0 - 2.0 * phase)  # 0 -> 1 -> 0
    along = half_length_m * (2.0 * _smoothstep(tri) - 1.0)
    period = 2.0 * width_m / spacing_m * stroke_s  # across and back at spacing_m per stroke
    side = (t / period) % 1.0
    across = width_m * (np.where(side < 0.5, 2.0 * side, 2.0 - 2.0 * side) - 0.5)
    c, s = np.cos(angle), np.sin(angle)
    return np.column_stack([c * along - s * across, s * along + c * across])


def raster_wiping(seed: int) -> HandWiping:
    """A rastering demonstration drawn from ``seed``: a 2-3 s approach, one contact of 30-60 s
    pushed at 10-30 N oscillating at 1-3 Hz by 15-40 % of its level, strokes of +- 2-5 cm every
    1.5-4 s, lines 0.5-1.5 cm apart over a 4-10 cm patch (``raster_path``), friction mu 0.2-0.5,
    a 2-3 s retreat; at 100 Hz."""
    rng = np.random.default_rng(seed)
    t_on = float(rng.uniform(2.0, 3.0))
    length = float(rng.uniform(30.0, 60.0))
    up, down = float(rng.uniform(0.3, 1.5)), float(rng.uniform(0.3, 1.5))
    level, hz = float(rng.uniform(10.0, 30.0)), float(rng.uniform(1.0, 3.0))
    stroke = Stroke(t_on, t_on + length, level, up, down, hz)
    duration = t_on + length + float(rng.uniform(2.0, 3.0))
    t = np.arange(round(duration / 0.01), dtype=np.float64) * 0.01
    path = raster_path(t, float(rng.uniform(0.02, 0.05)), float(rng.uniform(1.5, 4.0)),
                       float(rng.uniform(0.005, 0.015)), float(rng.uniform(0.04, 0.10)),
                       float(rng.uniform(0.0, np.pi)))  # fmt: skip
    wobble, mu = float(rng.uniform(0.15, 0.4)), float(rng.uniform(0.2, 0.5))
    return hand_wiping((stroke,), duration_s=duration, wobble=wobble, mu=mu, seed=seed, path_m=path)
