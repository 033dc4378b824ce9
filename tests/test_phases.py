"""Contact phases (impercept/segment/phases.py): the pure pieces against hand derivations, and
the phases of simulated demonstrations against the simulator's own truth."""

from __future__ import annotations

import csv
import itertools
import json
import math
from pathlib import Path

import numpy as np
import pytest
from conftest import ROOT
from matplotlib.patches import Rectangle
from mcap.reader import make_reader

from bench.bench_phases import match, true_edges
from impercept import Params, estimate
from impercept.pipeline import analyze_to_folder
from impercept.read.levels import force_noise
from impercept.report.figure import draw_figure
from impercept.report.figure_phases import shade_phases
from impercept.report.load import load_figure_data, load_phases
from impercept.report.phases_out import PHASE_COLUMNS, force_strip
from impercept.segment import segment_log
from impercept.segment.batch import BatchEstimate
from impercept.segment.phases import (
    PhaseParams,
    _split_lifts,
    apparent_to_env,
    find_phases,
    normal_stiffness,
    stiffness_kind,
)
from impercept.simulate.scenarios import suite


def test_apparent_to_env_inverts_the_virtual_effector() -> None:
    kv = 700.0
    for k_env in (10.0, 312.0, 5000.0):
        apparent = k_env * kv / (k_env + kv)  # springs in series
        got, band = apparent_to_env(apparent, 1.0, kv)
        assert got == pytest.approx(k_env, rel=1e-12)
        h = 1e-4  # the band maps through the derivative: a central difference
        slope = (apparent_to_env(apparent + h, 0, kv)[0] - apparent_to_env(apparent - h, 0, kv)[0]) / (2 * h)
        assert band == pytest.approx(slope, rel=1e-6)
    assert apparent_to_env(kv, 1.0, kv)[0] == math.inf
    assert apparent_to_env(123.0, 4.0, math.inf) == (123.0, 4.0)


def _batch(k: np.ndarray, rng: np.random.Generator) -> BatchEstimate:
    theta = rng.normal(size=(10, 3))
    theta[1:4, :] = k.T  # K[a, b] = theta_I[1 + b, a]
    a = rng.normal(size=(10, 10))
    g = a @ a.T + np.eye(10)
    s = rng.normal(size=(3, 3))
    s_eff = s @ s.T + np.eye(3)
    band = np.sqrt(0.5 * np.outer(g.diagonal(), s_eff.diagonal()))
    return BatchEstimate(theta, band, s_eff, g, 100)


def test_normal_stiffness_along_an_axis_is_the_diagonal_element_and_its_band() -> None:
    rng = np.random.default_rng(3)
    k = rng.normal(size=(3, 3)) * 100
    b = _batch(k, rng)
    for axis in range(3):
        n = np.eye(3)[axis]
        got, band = normal_stiffness(b, n, 0.5)
        assert got == pytest.approx(k[axis, axis])
        assert band == pytest.approx(b.band[1 + axis, axis])  # K_aa's own band in the batch table
    n = np.array([1.0, 2.0, 2.0]) / 3.0
    assert normal_stiffness(b, n, 0.5)[0] == pytest.approx(
        sum(n[i] * k[i, j] * n[j] for i in range(3) for j in range(3))
    )


@pytest.mark.parametrize(
    ("k", "band", "kind"),
    [(3.0, 5.0, "free"), (300.0, 5.0, "soft"), (698.0, 5.0, "rigid"), (-50.0, 5.0, "non-passive"),
     (100.0, 400.0, "unknown"), (math.nan, 1.0, "unknown")],
)  # fmt: skip
def test_stiffness_kind(k: float, band: float, kind: str) -> None:
    assert stiffness_kind(k, band, 700.0) == kind


def test_split_lifts_cuts_where_the_force_rests_long_enough() -> None:
    dev = np.array([0, 5, 5, 5, 0, 0, 5, 5, 0, 0, 0, 0, 5, 5, 0], dtype=float)
    # a rest of 2 samples (4, 5) is kept inside; one of 4 (8 .. 11) cuts the contact in two
    assert _split_lifts(dev, 1, 13, 1.0, 3) == [(1, 7), (12, 13)]
    assert _split_lifts(dev, 1, 13, 1.0, 5) == [(1, 13)]


def test_force_strip_keeps_each_bins_extremes() -> None:
    t = np.arange(10_000) * 1e-3
    f = np.zeros((10_000, 3))
    f[1234, 2] = -7.0  # a spike survives the decimation
    strip = force_strip(t, f, bins=100)
    assert len(strip["time_s"]) <= 200
    assert max(strip["force_N"]) == 7.0 and strip["time_s"][strip["force_N"].index(7.0)] == pytest.approx(
        1.234
    )


def _phases_of(sc):  # type: ignore[no-untyped-def]
    sim = sc.simulate()
    used, _ = Params().for_period(float(sim.time_s[1] - sim.time_s[0]))
    res = estimate(sim.time_s, sim.p_r_m, sim.f_N, used)
    segments, _ = segment_log(res)
    return sim, segments, find_phases(sim.time_s, sim.f_N, segments, force_noise(sim.f_N), kv=used.Kv,
                                      a_param=used.A)  # fmt: skip


@pytest.mark.parametrize("family", ["weighing-machine", "mousepad-sponge"])
def test_held_out_simulations_one_contact_with_its_onset_and_release(family: str) -> None:
    # the last scenarios of the small suite: held out from the choice of PhaseParams' defaults
    for sc in suite(family, "small")[-3:]:
        sim, segments, phases = _phases_of(sc)
        # the phases tile the log
        assert phases[0].k_start == 0 and phases[-1].k_end == sim.time_s.shape[0] - 1
        assert all(b.k_start == a.k_end + 1 for a, b in itertools.pairwise(phases))
        assert all(a.is_contact != b.is_contact for a, b in itertools.pairwise(phases))
        contact = [p for p in phases if p.is_contact]
        on, off = true_edges(sim)
        assert len(contact) == len(on) == len(off) == 1, (sc.name, contact)
        assert match(on, [contact[0].t_start_s], 0.15)[0] == 1, (sc.name, on, contact[0])
        assert match(off, [contact[0].t_end_s], 0.15)[0] == 1, (sc.name, off, contact[0])
        assert contact[0].kind in {"mixed", "rigid", "soft"}  # determined (a stiff sponge looks rigid)
        assert set(contact[0].segments) <= {s.label for s in segments}


@pytest.mark.parametrize("family", ["weighing-machine", "mousepad-sponge"])
def test_the_papers_contact_is_mixed(family: str) -> None:
    # spring then frame then spring; pad then sponge then pad: a soft and a rigid piece
    _, _, phases = _phases_of(suite(family, "small")[0])
    assert [p.kind for p in phases] == ["free", "mixed", "free"]


def test_weighing_machine_spring_k_env_along_the_normal() -> None:
    sc = suite("weighing-machine", "small")[0]  # the paper's spring, 312 N/m
    _, _, phases = _phases_of(sc)
    contact = next(p for p in phases if p.is_contact)
    assert abs(contact.normal[2]) > 0.99  # pressed down
    assert contact.k_env_N_per_m == pytest.approx(312.0, abs=max(3 * contact.k_env_band_N_per_m, 0.05 * 312))


def test_params_change_the_grouping() -> None:
    sc = suite("weighing-machine", "small")[0]
    sim = sc.simulate()
    used, _ = Params().for_period(1e-3)
    res = estimate(sim.time_s, sim.p_r_m, sim.f_N, used)
    segments, _ = segment_log(res)
    noise = force_noise(sim.f_N)
    strict = find_phases(sim.time_s, sim.f_N, segments, noise, kv=used.Kv, a_param=used.A,
                         params=PhaseParams(contact_fraction=0.99))  # fmt: skip
    assert [p.kind for p in strict] == ["free"]  # nothing presses hard enough


def test_analyze_writes_phases_csv_report_and_mcap(tmp_path: Path) -> None:
    _, folder = analyze_to_folder(ROOT / "sample_logs" / "weighing-machine.csv", tmp_path, mcap=True)
    with (folder / "phases.csv").open(newline="") as fh:
        reader = csv.DictReader(fh)
        assert reader.fieldnames == PHASE_COLUMNS
        rows = list(reader)
    report = json.loads((folder / "report.json").read_text())
    assert [r["kind"] for r in rows] == [p["kind"] for p in report["phases"]] == ["free", "mixed", "free"]
    assert [float(r["t_start_s"]) for r in rows] == [p["t_start_s"] for p in report["phases"]]
    assert set(report["phase_units"]) == set(PHASE_COLUMNS)
    truth = np.loadtxt(
        ROOT / "sample_logs" / "weighing-machine.truth.csv", delimiter=",", skiprows=1, usecols=0
    )
    assert float(rows[1]["t_start_s"]) == pytest.approx(truth[0], abs=0.15)
    assert float(rows[1]["t_end_s"]) == pytest.approx(truth[-1], abs=0.15)
    with (folder / "results.mcap").open("rb") as fh:
        msgs = [
            json.loads(m.data)
            for _, ch, m in make_reader(fh).iter_messages()
            if ch.topic == "/impercept/phase"
        ]
    assert [m["kind"] for m in msgs] == ["free", "mixed", "free"]
    assert msgs[1]["k_env_N_per_m"] == pytest.approx(float(rows[1]["k_env_N_per_m"]))


def test_plot_shades_each_contact_phase_on_every_panel(tmp_path: Path) -> None:
    _, folder = analyze_to_folder(ROOT / "sample_logs" / "weighing-machine.csv", tmp_path, figure=False)
    phases = load_phases(folder)
    fig = draw_figure(load_figure_data(folder))
    before = [len(ax.patches) for ax in fig.axes]
    shade_phases(fig, phases)
    contact = [p for p in phases if p["kind"] != "free"]
    for ax, n0 in zip(fig.axes, before, strict=True):
        spans = [p for p in ax.patches[n0:] if isinstance(p, Rectangle)]
        # the mixed contact of the weighing machine: spring, frame, spring, each its own band
        assert [k for k, _, _ in contact[0]["pieces"]] == ["soft", "rigid", "soft"]
        assert len(spans) == 3
        x0, x1 = spans[0].get_x(), spans[-1].get_x() + spans[-1].get_width()
        assert (x0, x1) == pytest.approx((contact[0]["t_start_s"], contact[0]["t_end_s"]))


@pytest.mark.parametrize("seed", [13, 22, 95])
def test_a_segment_straddling_a_ramp_is_not_the_free_level_wandering(seed: int) -> None:
    # held-out weighing-machine logs whose free segment next to the contact holds part of the
    # ramp: its median once read as the free level wandering by newtons (PhaseParams.level_spread)
    (sc,) = [s for s in suite("weighing-machine", "full") if s.seed == seed]
    sim, _, phases = _phases_of(sc)
    contact = [p for p in phases if p.is_contact]
    on, off = true_edges(sim)
    assert match(on, [p.t_start_s for p in contact], 0.15)[0] == len(on), (on, contact)
    assert match(off, [p.t_end_s for p in contact], 0.15)[0] == len(off), (off, contact)
