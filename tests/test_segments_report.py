"""The segment table, the figure, and results for Foxglove / PlotJuggler."""

from __future__ import annotations

import json
import math
import re
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
from conftest import SAMPLE_LOG
from matplotlib.image import imread
from mcap.reader import make_reader
from signals import multisine
from test_cli import run

from impercept import Params, estimate
from impercept.pipeline import analyze_log, analyze_recording
from impercept.read.records import Recording
from impercept.segment import segments_from_detections
from impercept.simulate.weighing_machine import simulate_weighing_machine

EXPECTED_Z = {"A": "free", "B": "soft", "C": "rigid", "D": "soft", "E": "free"}


def _z_direction(seg):  # type: ignore[no-untyped-def]
    return max(seg.directions, key=lambda d: abs(d.axis[2]))


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_weighing_machine_table_reads_free_soft_rigid_soft_free_along_z(seed: int) -> None:
    sim = simulate_weighing_machine(seed)
    rec = Recording(Path(f"wm{seed}.csv"), sim.time_s, sim.p_r_m, sim.f_N, 1e-3)
    segs = analyze_recording(rec).segments
    assert [s.label for s in segs] == list("ABCDE")
    for s in segs:
        z = _z_direction(s)
        if s.label in "BD":  # elsewhere K is near-isotropic (0 free, Kv rigid) and its axes arbitrary
            assert abs(z.axis[2]) > 0.9
        assert z.label == EXPECTED_Z[s.label], (
            f"{s.label}: {z.label} ({z.k_N_per_m:.1f} +- {z.band_N_per_m:.1f})"
        )
        if z.label == "soft":
            assert z.k_env_N_per_m == pytest.approx(312.0, rel=0.05)
        assert s.n_samples == s.k_end - s.k_start + 1 and s.motion > 0
        assert s.best is not None and s.end is not None and s.batch is not None
        # the most certain instant is at least as certain as the end of the segment
        assert np.sum(s.best.band[1:4]) <= np.sum(s.end.band[1:4])


def test_direction_with_little_motion_is_unknown_not_free() -> None:
    rng = np.random.default_rng(1)
    t, p, _, _ = multisine(6000)
    p[:, 0] = 0.3 + (p[:, 0] - 0.3) * 1e-3  # x moves by micrometres only
    f = 0.02 * rng.standard_normal(p.shape)
    res = estimate(t, p, f, Params())
    (seg,) = segments_from_detections(res)
    by_axis = {int(np.argmax(np.abs(d.axis))): d for d in seg.directions}
    assert by_axis[0].label == "unknown"
    assert by_axis[1].label == "free" and by_axis[2].label == "free"


def test_segments_csv_and_report_agree(sample_results: Path) -> None:
    folder = sample_results / "weighing-machine"
    report = json.loads((folder / "report.json").read_text())
    rows = (folder / "segments.csv").read_text().splitlines()
    header = rows[0].split(",")
    assert len(set(header)) == len(header)  # no column twice
    for col in (
        "K_zz",
        "K_zz_band",
        "t_best_s",
        "best_K_zz",
        "end_K_zz_band",
        "dir1_label",
        "dir1_k_env_N_per_m",
    ):
        assert col in header
    first = dict(zip(header, rows[1].split(","), strict=True))
    seg0 = report["segments"][0]
    assert float(first["K_zz"]) == seg0["batch"]["K_zz"]
    assert first["dir1_label"] == seg0["directions"][0]["label"]


def test_figure_files_are_valid_images_of_the_asked_size(sample_results: Path, tmp_path: Path) -> None:
    folder = sample_results / "weighing-machine"
    png = imread(folder / "impedance.png")
    assert png.shape[:2] == (9 * 120, 10 * 120)  # default 10x9 in at 120 dpi
    assert png[..., :3].std() > 0.05  # not blank
    out = run(
        "plot", folder, "--size", "8x6", "--dpi", "50", "-o", tmp_path / "f.png", "--elements", "K_zz,B_zz"
    )
    assert out.returncode == 0, out.stderr
    assert imread(tmp_path / "f.png").shape[:2] == (300, 400)
    assert run("plot", folder, "--size", "8x6", "-o", tmp_path / "f.pdf").returncode == 0
    pdf = (tmp_path / "f.pdf").read_bytes()
    assert pdf.startswith(b"%PDF") and re.search(rb"/MediaBox \[ ?0 0 576 432 ?\]", pdf)
    assert (
        run("plot", folder, "--size", "8x6", "-o", tmp_path / "f.svg", "--from", "2", "--to", "5").returncode
        == 0
    )
    svg = ET.parse(tmp_path / "f.svg").getroot()
    assert svg.get("width") == "576pt" and svg.get("height") == "432pt"


def test_readme_figure_is_the_readme_command_output(sample_results: Path) -> None:
    readme = (Path(__file__).resolve().parents[1] / "README.md").read_text()
    image = re.search(r"!\[[^\]]*\]\(([^)]+\.png)\)", readme)
    assert image, "the README shows the sample log's figure"
    shipped = imread(Path(__file__).resolve().parents[1] / image.group(1))
    assert imread(sample_results / "weighing-machine" / "impedance.png").shape == shipped.shape


@pytest.mark.parametrize(
    ("target", "needle"),
    [("folder", "not an impercept results folder"), ("element", "unknown element 'K_qq'; elements are: c_x")],
)
def test_plot_refuses_with_one_line(sample_results: Path, target: str, needle: str) -> None:
    if target == "folder":
        out = run("plot", sample_results)
        assert "results folders inside it: weighing-machine" in out.stderr
    else:
        out = run("plot", sample_results / "weighing-machine", "--elements", "K_zz,K_qq")
    assert out.returncode in (1, 2) and needle in out.stderr
    assert len(out.stderr.strip().splitlines()) == 1


def test_mcap_results_read_back_with_schemas_and_times(tmp_path: Path) -> None:
    assert run("analyze", SAMPLE_LOG, "-o", tmp_path, "--mcap-out").returncode == 0
    folder = tmp_path / "weighing-machine"
    analysis = analyze_log(SAMPLE_LOG)
    res = analysis.result
    with (folder / "results.mcap").open("rb") as fh:
        reader = make_reader(fh)
        summary = reader.get_summary()
        assert summary is not None
        for ch in summary.channels.values():
            schema = summary.schemas[ch.schema_id]
            assert schema.encoding == "jsonschema" and json.loads(schema.data)["type"] == "object"
        counts = {summary.channels[c].topic: n for c, n in summary.statistics.channel_message_counts.items()}
        assert counts == {
            "/impercept/estimate": res.n_samples,
            "/impercept/detection": 4,
            "/impercept/segment": 5,
            "/impercept/phase": 3,  # free, the contact, free
        }
        times = []
        k_zz = []
        for _schema, _channel, message in reader.iter_messages(topics=["/impercept/estimate"]):
            times.append(message.log_time)
            k_zz.append(json.loads(message.data)["K_zz"])
    np.testing.assert_array_equal(np.array(times), np.round(res.time_s * 1e9).astype(np.int64))
    want = res.element("K_zz")[0]
    got = np.array([math.nan if v is None else v for v in k_zz])
    np.testing.assert_array_equal(got, want)
