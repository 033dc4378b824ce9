"""Simulator family C (simulate/family_c): its physics against derivations made here, its truth
against the simulated contact geometry, determinism, rates and the encoders."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from conftest import ROOT

from impercept.kinematics import forward, load_profile
from impercept.kinematics.inverse import inverse
from impercept.simulate.family_c import stepping as stp
from impercept.simulate.family_c.experiments import (
    ORIGIN_M,
    PhysicsC,
    ScenarioC,
    _params,
    run_c,
    suite_c,
)
from impercept.simulate.family_c.sensor import low_pass

FAMILIES = ("weighing-machine", "mousepad-sponge")


def _hold(levels_z: list[tuple[float, float, float, float]], dt: float) -> tuple[np.ndarray, np.ndarray]:
    """A piecewise-linear reference through (t, x, y, z) points at step dt: position, velocity."""
    pts = np.asarray(levels_z)
    t = np.arange(0.0, pts[-1, 0], dt)
    x = np.column_stack([np.interp(t, pts[:, 0], pts[:, a]) for a in (1, 2, 3)])
    v = np.gradient(x, dt, axis=0)
    return x, v


def _scenario(family: str, k: float = 500.0, hand: float = 1500.0) -> ScenarioC:
    return ScenarioC(family, seed=1, env_N_per_m=k, hand_N_per_m=hand)


@pytest.mark.parametrize("family", FAMILIES)
def test_takes_go_free_contact_free_at_their_rates(family: str) -> None:
    for sc in suite_c(family, 4):
        sim = sc.simulate()
        assert np.allclose(np.diff(sim.time_s), 1.0 / sc.rate_hz, rtol=0, atol=1e-12)  # rate honoured
        changes = sim.constraint_changes
        assert changes[0].event.startswith("touch the") and changes[-1].event == "lift off", changes
        assert [c.to_phase for c in changes] == [chr(66 + i) for i in range(len(changes))]
        k = sim.phase_stiffness_N_per_m
        assert k["A"] == 0.0 and k[changes[-1].to_phase] == 0.0
        assert any(math.isinf(v) for v in k.values())  # the stop or the pad
        assert len(changes) >= 4
    assert suite_c(family, 1)[0].rate_hz == 100.0  # the real demonstrations' rate is in the suite


def _geometric_level(run: object, family: str, travel: float) -> np.ndarray:
    """Contact level from positions alone: a rigid contact is active where its gap is closed
    (zero after the step), the sponge where its face sits on the tip (u = d > 0)."""
    st = run.state  # type: ignore[attr-defined]
    z = run.tip_m[:, 2]  # type: ignore[attr-defined]
    if family == "weighing-machine":
        touching = np.abs(z - st[:, stp.PLATE_Z]) < 1e-12
        bottomed = np.abs(st[:, stp.PLATE_Z] + travel) < 1e-12
    else:
        touching = np.abs(z) < 1e-12
        bottomed = (st[:, stp.SPONGE_D] > 0) & (st[:, stp.SPONGE_U] == st[:, stp.SPONGE_D])
    return np.where(bottomed, 2, np.where(touching, 1, 0))


@pytest.mark.parametrize("family", FAMILIES)
def test_truth_changes_where_the_contact_gaps_close_and_open(family: str) -> None:
    for sc in suite_c(family, 3):
        run = run_c(sc)
        log = run.log
        geo = _geometric_level(run, family, sc.physics.bottom_N / sc.env_N_per_m)
        k_of = log.phase_stiffness_N_per_m
        if family == "weighing-machine":
            level_of = {p: 0 if k == 0 else (2 if math.isinf(k) else 1) for p, k in k_of.items()}
        else:
            level_of = {p: 0 if k == 0 else (1 if math.isinf(k) else 2) for p, k in k_of.items()}
        labelled = np.array([level_of[p] for p in log.phase.tolist()])
        assert np.mean(labelled == geo) > 0.98, sc.name
        for c in log.constraint_changes:
            i = int(np.searchsorted(log.time_s, c.t_s - 1e-9))
            assert geo[i] == level_of[c.to_phase] and geo[i - 1] != level_of[c.to_phase], (sc.name, c)


def test_plate_force_is_k_times_indentation_at_rest_and_the_hand_on_the_stop() -> None:
    sc = _scenario("weighing-machine", k=400.0, hand=1000.0)
    prm = _params(sc)
    dt = 2e-4
    travel = 4.9 / 400.0
    rest = -0.5 * travel - 0.5 * 4.9 / 1000.0  # hand aim for half the travel
    deep = -travel - 7.0 / 1000.0  # 2.1 N past the stop's 4.9 N
    pts = [(0, 0, 0, 0.002), (4, 0, 0, rest), (8, 0, 0, rest), (11, 0, 0, deep), (14, 0, 0, deep)]
    x_ref, v_ref = _hold(pts, dt)
    xs, _, fs, st = stp.integrate_c(x_ref, v_ref, np.array([0.0, 0.0, 0.002]), prm, dt)
    at = int(7.9 / dt)
    z = xs[at, 2]
    assert z == pytest.approx(st[at, stp.PLATE_Z], abs=1e-12)  # tip on the plate
    assert -fs[at, 2] == pytest.approx(400.0 * -z, rel=1e-4)  # F = k * indentation
    assert -fs[at, 2] == pytest.approx(1000.0 * (z - rest), rel=1e-4)  # = the hand's pull
    end = -1
    assert st[end, stp.PLATE_Z] == pytest.approx(-travel, abs=1e-12)  # bottomed
    assert -fs[end, 2] == pytest.approx(1000.0 * (-travel - deep), rel=1e-4)  # the hand holds it there
    assert st[end, stp.SECOND_N] == pytest.approx(1000.0 * (-travel - deep) - 4.9, rel=1e-3)  # the stop


def _sponge(u: np.ndarray, k0: float, d0: float) -> np.ndarray:
    return k0 * d0 * (np.exp(u / d0) - 1.0)


def test_sponge_follows_its_exponential_static_curve_and_never_pulls() -> None:
    sc = _scenario("mousepad-sponge", k=300.0, hand=1500.0)
    prm = _params(sc)
    dt = 2e-4
    face = sc.physics.sponge_face_m
    # floating above the pad (no friction), into the sponge at 0.5 mm/s, held, then out fast
    pts = [(0, 0, face + 0.001, 0.01), (22, 0, face - 0.012, 0.01), (24, 0, face - 0.012, 0.01),
           (24.05, 0, face + 0.005, 0.01), (25, 0, face + 0.005, 0.01)]  # fmt: skip
    x_ref, v_ref = _hold(pts, dt)
    xs, vs, fs, st = stp.integrate_c(x_ref, v_ref, np.array([0.0, face + 0.001, 0.01]), prm, dt)
    d = np.maximum(face - xs[:, 1], 0.0)
    k0, d0, tau = 300.0, sc.physics.sponge_d0_m, sc.physics.sponge_tau_s
    slow = (np.arange(d.size) * dt > 4) & (np.arange(d.size) * dt < 21)
    expected = _sponge(d, k0, d0) + tau * k0 * np.exp(d / d0) * (-vs[:, 1])  # F_s + tau k dd/dt
    # the integrator's force uses the indentation at the step's start: d lags one step
    assert np.allclose(-fs[slow, 1], expected[np.flatnonzero(slow) - 1], rtol=2e-3)
    held = int(23.9 / dt)
    assert -fs[held, 1] == pytest.approx(float(_sponge(d[held], k0, d0)), rel=1e-3)  # static: F_s(d)
    assert d[held] > d0 and -fs[held, 1] > 1.5 * k0 * d[held]  # stiffer than k0: (e^x - 1) / x > 1.5 at x > 1
    assert np.all(fs[:, 1] <= 0.0)  # only pushes, even as the tip leaves at 0.34 m/s
    left = st[int(24.1 / dt)]
    assert left[stp.SPONGE_D] == 0.0 and left[stp.SPONGE_U] > 0.0  # the face lags behind, recovering


def test_friction_breaks_away_at_mu_s_and_slides_at_mu_c() -> None:
    sc = _scenario("mousepad-sponge", k=300.0, hand=1000.0)
    ph = PhysicsC()
    prm = _params(sc)
    dt = 2e-4
    press = -2.0 / 1000.0  # 2 N on the pad
    pts = [(0, 0, 0, press), (1, 0, 0, press), (3, 0.004, 0, press), (3.5, 0.004, 0, press),
           (5.5, 0.104, 0, press)]  # fmt: skip
    x_ref, v_ref = _hold(pts, dt)
    xs, _, fs, st = stp.integrate_c(x_ref, v_ref, np.array([0.0, 0.0, 0.0]), prm, dt)
    ratio = np.abs(fs[:, 0]) / np.maximum(-fs[:, 2], 1e-9)
    t = np.arange(xs.shape[0]) * dt
    moving = np.flatnonzero((t > 1) & (st[:, stp.SLIP_SPEED] > 0))
    first = moving[0]
    assert ratio[first - 1] == pytest.approx(ph.mu_s, rel=0.02)  # it held up to mu_s N
    assert np.all(ratio[(t > 0.5) & (st[:, stp.STICK] == 1)] <= ph.mu_s + 1e-9)
    sliding = (t > 4.5) & (t < 5.4)  # 50 mm/s: mu(v) = mu_c + (mu_s - mu_c) exp(-12.5)
    mu_v = ph.mu_c + (ph.mu_s - ph.mu_c) * np.exp(-st[sliding, stp.SLIP_SPEED] / ph.stribeck_m_per_s)
    assert np.allclose(ratio[sliding], mu_v, rtol=1e-9)
    assert np.allclose(ratio[sliding], ph.mu_c, rtol=1e-3)


@pytest.mark.parametrize("family", FAMILIES)
def test_contacts_push_only_and_friction_only_takes_energy(family: str) -> None:
    sc = suite_c(family, 2)[1]
    prm = _params(sc)
    dt = 2e-4
    from impercept.simulate.family_c.experiments import via_points  # noqa: PLC0415 - one test
    from impercept.simulate.family_c.hand import min_jerk  # noqa: PLC0415

    via_s, via_m = via_points(sc, np.random.default_rng(sc.seed))
    x_ref, v_ref = min_jerk(np.arange(0.0, via_s[-1], dt), via_s, via_m)
    xs, _, fs, st = stp.integrate_c(x_ref, v_ref, via_m[0].copy(), prm, dt)
    assert np.all(st[:, stp.SURFACE_N] >= 0) and np.all(st[:, stp.SECOND_N] >= 0)
    assert np.all(fs[:, 2] <= 0)  # the tip only ever pushes down on plate or pad
    step = np.diff(np.vstack([via_m[0], xs]), axis=0)
    friction = fs[:, :2].copy()  # the tip's tangential force on the pad or plate: without the sponge's
    friction[:, 1] += st[:, stp.SECOND_N] if family == "mousepad-sponge" else 0.0
    tangential = np.sum(friction * step[:, :2], axis=1)  # work the tip does through friction
    assert np.all(tangential >= -1e-15) and tangential.sum() > 0
    work = np.cumsum(np.sum(fs * step, axis=1))  # the tip's work on the environment so far [J]
    if family == "weighing-machine":
        zp = st[:, stp.PLATE_Z]
        vp = np.diff(np.concatenate([[0.0], zp])) / dt
        stored = 0.5 * sc.env_N_per_m * zp**2 + 0.5 * prm[stp.PLATE_KG] * vp**2
    else:  # the sponge's elastic energy: the integral of F_s over its face's indentation
        u, k0, d0 = st[:, stp.SPONGE_U], sc.env_N_per_m, sc.physics.sponge_d0_m
        stored = k0 * d0 * (d0 * np.expm1(u / d0) - u)
    assert np.all(work >= stored - 1e-3 * stored.max())  # passive: no more out than went in
    assert work[-1] > 0  # a take from rest to rest leaves energy in the environment


def test_sponge_phase_stiffness_is_the_slope_of_its_static_curve() -> None:
    sc = suite_c("mousepad-sponge", 2)[1]
    run = run_c(sc)
    log = run.log
    phase = next(c.to_phase for c in log.constraint_changes if c.event == "meet the sponge")
    inside = (log.phase == phase) & (run.sponge_depth_m > 0)
    d = run.sponge_depth_m[inside]
    slope = np.polyfit(d, _sponge(d, sc.env_N_per_m, sc.physics.sponge_d0_m), 1)[0]
    assert log.phase_stiffness_N_per_m[phase] == pytest.approx(slope, rel=1e-9)
    assert sc.env_N_per_m < slope < sc.env_N_per_m * np.exp(d.max() / sc.physics.sponge_d0_m)
    # in the sponge the tip is pushed back along +y: it applies -y force to the sponge
    assert np.median(log.f_N[log.phase == phase, 1]) < -0.5


def test_weighing_machine_log_reads_the_spring_then_the_stop() -> None:
    sc = suite_c("weighing-machine", 1)[0]
    run = run_c(sc)
    log = run.log
    on_spring = (log.phase == "B") & (np.abs(run.tip_m_per_s[:, 2]) < 0.002)
    # quasi-static on the spring: force near k * indentation (plate inertia, damping, sensor aside)
    resid = -run.force_N[on_spring, 2] - sc.env_N_per_m * -run.tip_m[on_spring, 2]
    assert np.median(np.abs(resid)) < 0.02 * 4.9 + sc.physics.plate_N_s_per_m * 0.002
    assert np.percentile(-log.f_N[log.phase == "C", 2], 50) > sc.physics.bottom_N
    assert np.max(np.abs(log.f_N[log.phase == "A", 2])) < 1.0


def test_determinism_per_seed() -> None:
    sc = suite_c("mousepad-sponge", 1)[0]
    a, b = sc.simulate(), sc.simulate()
    assert np.array_equal(a.f_N, b.f_N) and np.array_equal(a.p_r_m, b.p_r_m) and a.changes == b.changes
    other = ScenarioC(**{**sc.__dict__, "seed": sc.seed + 1}).simulate()
    assert not np.array_equal(a.f_N[:50], other.f_N[:50])


def test_low_pass_is_first_order_at_its_bandwidth() -> None:
    dt, bw = 1e-4, 150.0
    y = low_pass(np.ones((400, 3)), dt, bw)
    tau = 1.0 / (2 * np.pi * bw)
    t = (np.arange(400) + 1) * dt
    assert np.allclose(y[:, 0], 1.0 - np.exp(-t / tau), rtol=0, atol=1e-12)


def test_positions_come_through_floor_counts_and_the_forward_kinematics() -> None:
    sc = suite_c("weighing-machine", 1)[0]
    run = run_c(sc)
    log = run.log
    prof = load_profile()
    assert log.counts is not None and np.array_equal(log.counts, np.round(log.counts))
    p_fk, _ = forward(prof, prof.counts_to_rad(log.counts))
    assert np.allclose(p_fk, log.p_r_m, rtol=0, atol=1e-12)
    true = np.asarray(ORIGIN_M[sc.family]) + run.tip_m
    exact = inverse(prof, true) / (2 * np.pi) * prof.counts_per_rev
    frac = exact - log.counts
    assert np.all(frac >= 0) and np.all(frac < 1)  # edges passed: the floor
    assert np.max(np.linalg.norm(log.p_r_m - true, axis=1)) < 2e-4  # a count is ~0.1 mm at the tip
    again = inverse(prof, log.p_r_m) / (2 * np.pi) * prof.counts_per_rev
    assert np.allclose(again, log.counts, rtol=0, atol=1e-6)  # counts -> position -> counts


def _cli(*args: str) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.run([sys.executable, "-m", "impercept.cli", *args], capture_output=True, text=True,
                          env=env, check=False)  # fmt: skip


def test_cli_simulates_a_c_take_and_analyzes_its_encoder_counts(tmp_path: Path) -> None:
    """impercept simulate --family c writes the log (as encoder counts) and its truth; impercept
    analyze reads it through the kinematic profile at the rate asked for."""
    log = tmp_path / "c.csv"
    out = _cli("simulate", "mousepad-sponge", "-o", str(log), "--family", "c", "--seed", "2", "--rate", "100",
               "--format", "csv-encoders")  # fmt: skip
    assert out.returncode == 0, out.stderr
    assert "family c, seed 2, 100 Hz" in out.stderr
    sim = replace(suite_c("mousepad-sponge", 3)[2], rate_hz=100.0).simulate()
    truth = (tmp_path / "c.truth.csv").read_text().splitlines()
    assert truth[0] == "t_s,event,from,to,kind" and len(truth) == 1 + len(sim.changes)
    assert [r.split(",")[1] for r in truth[1:]] == [c.event for c in sim.changes]
    done = _cli("analyze", str(log), "-o", str(tmp_path / "r"))
    assert done.returncode == 0, done.stderr
    report = json.loads((tmp_path / "r" / "c" / "report.json").read_text())
    assert report["sample_period_s"] == pytest.approx(0.01, rel=1e-9)
    assert report["counts"]["samples"] == sim.time_s.size
    assert report["input"]["kinematics"]["joint_input"] == "counts"
