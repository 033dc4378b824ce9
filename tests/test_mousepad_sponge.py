"""The simulated Experiment II (mouse pad and sponge): its physics, phases, truth and CLI."""

from __future__ import annotations

import itertools
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from conftest import ROOT
from numpy.typing import NDArray

from impercept import estimate
from impercept.read import read_log
from impercept.simulate.board_sponge import sponge_force
from impercept.simulate.mousepad_sponge import MousepadSpongeRun, run_mousepad_sponge

SAMPLE = ROOT / "sample_logs" / "mousepad-sponge.csv"
ORIGIN = np.array([0.25, 0.05, 0.12])
KV = 700.0


def _clean(**kwargs: Any) -> MousepadSpongeRun:
    """No sensor noise or bias, true positions: the log's numbers are the physics'."""
    return run_mousepad_sponge(3, noise_N=0.0, bias_N=0.0, encoders=False, **kwargs)


def _velocity(run: MousepadSpongeRun) -> NDArray[np.float64]:
    v: NDArray[np.float64] = np.gradient(run.log.p_r_m, run.log.time_s, axis=0)
    return v


@pytest.mark.parametrize("k0", [120.0, 300.0, 1500.0])
def test_sponge_force_follows_its_law(k0: float) -> None:
    """Without friction, f_y in the sponge is k0 d + k0 / d0^2 d^3 + b dd/dt: a least-squares
    fit of the log's force on the log's indentation gives the sponge's numbers back."""
    run = _clean(sponge_N_per_m=k0, mu=0.0)
    log, surf = run.log, run.surface
    d = surf.sponge_face_m - (log.p_r_m[:, 1] - ORIGIN[1])
    dd = -_velocity(run)[:, 1]
    sel = d > 0.0
    assert sel.sum() > 1000
    assert d.max() > 1e-3
    coef, *_ = np.linalg.lstsq(np.column_stack([d[sel], d[sel] ** 3, dd[sel]]), -log.f_N[sel, 1], rcond=None)
    assert coef[0] == pytest.approx(k0, rel=0.02)
    assert coef[1] == pytest.approx(k0 / surf.sponge_d0_m**2, rel=0.05)
    assert coef[2] == pytest.approx(surf.sponge_N_s_per_m, rel=0.25)
    # and the law is progressive: at the deepest push the force exceeds k0 d by the cubic term
    k = int(np.argmax(np.where(sel, d, 0.0)))
    assert -log.f_N[k, 1] - k0 * d[k] > 0.5 * k0 * d[k] ** 3 / surf.sponge_d0_m**2


def test_board_normal_force_matches_its_stiffness() -> None:
    run = _clean()
    log, surf = run.log, run.surface
    depth = -(log.p_r_m[:, 2] - ORIGIN[2])
    sel = depth > 0.0
    assert sel.sum() > 4000
    coef, *_ = np.linalg.lstsq(
        np.column_stack([depth[sel], -_velocity(run)[sel, 2]]), -log.f_N[sel, 2], rcond=None
    )
    assert coef[0] == pytest.approx(surf.board_N_per_m, rel=0.02)
    assert coef[1] == pytest.approx(surf.board_N_s_per_m, rel=0.25)
    # nearly rigid: ~2 N of pressing sinks the tip less than 0.2 mm
    assert np.median(-log.f_N[sel, 2]) > 1.5
    assert depth.max() < 0.2e-3


def test_friction_is_mu_times_normal_while_sliding_and_below_while_sticking() -> None:
    run = _clean()
    log, mu = run.log, run.surface.mu
    board_only = run.on_board & ~run.in_sponge & (-log.f_N[:, 2] > 0.5)
    tangential = np.hypot(log.f_N[:, 0], log.f_N[:, 1])
    ratio = tangential / np.maximum(-log.f_N[:, 2], 1e-9)
    speed = np.hypot(*_velocity(run)[:, :2].T)
    sliding = board_only & (speed > 5e-3)  # from the positions alone
    assert sliding.sum() > 1000
    assert np.median(ratio[sliding]) == pytest.approx(mu, rel=0.01)
    assert np.mean(np.abs(ratio[sliding] - mu) < 0.05 * mu) > 0.95
    assert np.mean(run.slipping[sliding]) > 0.99  # the simulator calls it slipping too
    sticking = board_only & ~run.slipping
    assert sticking.sum() > 500
    assert np.all(ratio[sticking] < 1.02 * mu)
    assert np.median(ratio[sticking]) < 0.9 * mu
    assert np.median(speed[sticking]) < 1e-3


def test_phases_in_the_documented_order() -> None:
    log = run_mousepad_sponge(0).log
    runs = log.phase[np.concatenate(([True], log.phase[1:] != log.phase[:-1]))]
    assert "".join(runs) == "ABCDE"
    events = [(c.event, c.from_phase, c.to_phase) for c in log.constraint_changes]
    assert events == [
        ("touch-down", "A", "B"),
        ("sponge-contact", "B", "C"),
        ("sponge-release", "C", "D"),
        ("lift-off", "D", "E"),
    ]
    k = log.phase_stiffness_N_per_m
    assert k == {"A": 0.0, "B": 3e4, "C": 300.0, "D": 3e4, "E": 0.0}
    # B slides in -y to the sponge, C pushes in -y and back, D slides back in +y, E lifts in +z
    y = log.p_r_m[:, 1] - ORIGIN[1]
    b, c, d, e = (log.phase == p for p in "BCDE")
    assert y[b][-1] - y[b][0] < -0.035
    assert y[c].min() < y[c][0] - 0.005
    assert y[d][-1] - y[d][0] > 0.035
    assert log.p_r_m[e, 2][-1] - log.p_r_m[e, 2][0] > 0.02


@pytest.mark.parametrize("kwargs", [{}, {"sponge_N_per_m": 4000.0, "speed": 1.3, "hand_N_per_m": 900.0}])
def test_truth_coincides_with_the_contact_state(kwargs: dict[str, Any]) -> None:
    run = run_mousepad_sponge(1, **kwargs)
    log, true = run.log, run.true
    for c in log.changes:
        k = round(c.t_s / 1e-3)
        if c.kind == "constraint":
            if c.event == "touch-down":
                assert true.board_depth_m[k - 1] <= 0.0 < true.board_depth_m[k]
            elif c.event == "lift-off":
                assert true.board_depth_m[k - 1] >= -0.1e-3 > true.board_depth_m[k]
            elif c.event == "sponge-contact":
                assert true.sponge_depth_m[k - 1] <= 0.0 < true.sponge_depth_m[k]
            else:
                assert c.event == "sponge-release"
                assert true.sponge_depth_m[k - 1] >= -0.1e-3 > true.sponge_depth_m[k]
        else:  # a slip moves the friction contact over the next 20 ms; a stick holds it
            assert c.kind == "stick-slip" and c.from_phase == c.to_phase in {"B", "C", "D"}
            moved = true.slide_m[k : k + 20].sum()
            assert moved > 1e-6 if c.event == "slip" else moved < 0.1e-3
    # between changes the contact state holds (within the 0.1 mm hysteresis)
    for letter, on_board, in_sponge in (("A", False, False), ("B", True, False), ("C", True, True),
                                        ("D", True, False), ("E", False, False)):  # fmt: skip
        sel = log.phase == letter
        board, sponge = true.board_depth_m[sel], true.sponge_depth_m[sel]
        assert np.all(board >= -0.1e-3) if on_board else np.all(board <= 0.0)
        assert np.all(sponge >= -0.1e-3) if in_sponge else np.all(sponge <= 0.0)
    # stick and slip alternate on each surface contact, and the truth is in time order
    kinds = [c.event for c in log.changes if c.kind == "stick-slip"]
    assert len(kinds) >= 6
    assert all(a != b for a, b in itertools.pairwise(kinds))
    times = [c.t_s for c in log.changes]
    assert times == sorted(times)


def test_force_builds_as_the_sponge_compresses() -> None:
    """Fig. 5's look: in C the pushing force follows the indentation, z stays put on the board."""
    run = run_mousepad_sponge(0)
    log = run.log
    c = log.phase == "C"
    d = run.true.sponge_depth_m[c]
    vd = np.gradient(d, log.time_s[c])
    for moving in (vd > 2e-3, vd < -2e-3):  # pushing in, backing off: friction shifts the force
        assert moving.sum() > 500
        assert np.corrcoef(d[moving], -log.f_N[c, 1][moving])[0, 1] > 0.95
    assert np.ptp(log.p_r_m[c, 2]) < 0.5e-3  # through the encoders: a few counts
    expected = sponge_force(run.surface, d)
    assert np.max(-log.f_N[c, 1]) == pytest.approx(np.max(expected) + run.surface.mu * 2.0, rel=0.25)


def test_shipped_sample_log_is_the_simulation_and_its_sponge_looks_soft(tmp_path: Path) -> None:
    run = run_mousepad_sponge(0)
    run.log.write(tmp_path / "mousepad-sponge.csv")
    assert (tmp_path / "mousepad-sponge.csv").read_bytes() == SAMPLE.read_bytes()
    truth = SAMPLE.with_name("mousepad-sponge.truth.csv")
    assert (tmp_path / "mousepad-sponge.truth.csv").read_bytes() == truth.read_bytes()
    assert SAMPLE.stat().st_size < 2_000_000

    rec = read_log(SAMPLE)
    res = estimate(rec.time_s, rec.p_r_m, rec.f_N)
    k_yy, _ = res.element("K_yy")
    c = run.log.phase == "C"
    t_c = run.log.time_s[c]
    inner = c & (run.log.time_s > t_c[0] + 0.5) & (run.log.time_s < t_c[-1] - 0.2) & res.valid
    # the sponge's linear stiffness over the depths of C: the slope of its law there
    d = run.true.sponge_depth_m[c]
    k_env = float(np.polyfit(d, sponge_force(run.surface, d), 1)[0])
    k_app = k_env * KV / (k_env + KV)
    assert np.median(k_yy[inner]) == pytest.approx(k_app, rel=0.3)
    # on the board alone, z looks rigid through the virtual effector: near Kv
    k_zz, _ = res.element("K_zz")
    d_phase = (run.log.phase == "D") & res.valid
    assert np.median(k_zz[d_phase]) == pytest.approx(KV * 3e4 / (3e4 + KV), rel=0.1)


def test_cli_writes_log_and_truth(tmp_path: Path) -> None:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    out = subprocess.run(
        [sys.executable, "-m", "impercept.cli", "simulate", "mousepad-sponge", "-o", str(tmp_path / "ms.csv"),
         "--seed", "2", "--rate", "500"],
        capture_output=True, text=True, check=False, env=env, cwd=ROOT,
    )  # fmt: skip
    assert out.returncode == 0, out.stderr
    rows = (tmp_path / "ms.csv").read_text().splitlines()
    assert rows[0] == "time_s,x_m,y_m,z_m,fx_N,fy_N,fz_N,phase"
    want = run_mousepad_sponge(2, period_s=2e-3).log
    assert len(rows) - 1 == len(want.time_s)
    assert float(rows[2].split(",")[0]) == pytest.approx(0.002)
    truth = (tmp_path / "ms.truth.csv").read_text().splitlines()
    assert truth[0] == "t_s,event,from,to,kind"
    assert len(truth) - 1 == len(want.changes)
    kinds = [line.split(",")[4] for line in truth[1:]]
    assert kinds.count("constraint") == 4 and kinds.count("stick-slip") == len(kinds) - 4
