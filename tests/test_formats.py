"""The same recording from different formats gives the same analysis."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from conftest import ROOT, SAMPLE_LOG
from mcap.writer import Writer
from test_cli import run

from impercept.errors import InputError
from impercept.pipeline import analyze_log
from impercept.read import read_log
from impercept.read.ros_json import json_schema

SAMPLE_MCAP = ROOT / "sample_logs" / "weighing-machine.mcap"


def test_shipped_mcap_is_the_shipped_csv() -> None:
    """Both are the simulator's output for seed 0; the MCAP stores the sensor's sign."""
    csv_rec, mcap_rec = read_log(SAMPLE_LOG), read_log(SAMPLE_MCAP)
    np.testing.assert_allclose(mcap_rec.time_s, csv_rec.time_s, rtol=0, atol=1e-9)
    np.testing.assert_array_equal(mcap_rec.p_r_m, csv_rec.p_r_m)
    np.testing.assert_array_equal(mcap_rec.f_N, csv_rec.f_N)
    assert mcap_rec.details["force_topic"] == "/ft_sensor/wrench"
    assert mcap_rec.details["position_topic"] == "/tip/point"


def test_segment_table_is_the_same_from_csv_and_mcap() -> None:
    a, b = analyze_log(SAMPLE_LOG), analyze_log(SAMPLE_MCAP)
    np.testing.assert_array_equal(a.result.detections.k_c, b.result.detections.k_c)
    assert [s.label for s in a.segments] == [s.label for s in b.segments]
    for sa, sb in zip(a.segments, b.segments, strict=True):
        assert sa.t_start_s == pytest.approx(sb.t_start_s, abs=1e-9)
        assert sa.t_end_s == pytest.approx(sb.t_end_s, abs=1e-9)
        assert sa.batch is not None and sb.batch is not None
        np.testing.assert_allclose(sb.batch.theta_I, sa.batch.theta_I, rtol=1e-12, atol=1e-9)
        np.testing.assert_allclose(sb.batch.band, sa.batch.band, rtol=1e-12)
        assert [d.label for d in sa.directions] == [d.label for d in sb.directions]
    np.testing.assert_allclose(b.result.theta_I, a.result.theta_I, rtol=1e-12, atol=1e-9)


def test_results_mcap_keeps_the_input_time_origin(tmp_path: Path) -> None:
    log = tmp_path / "late.mcap"
    origin_ns = 1_700_000_000_123_000_000
    _write(log, [("/p", "geometry_msgs/PointStamped"), ("/w", "geometry_msgs/WrenchStamped")], origin_ns)
    rec = read_log(log)
    assert rec.time_s[0] == 0.0 and rec.details["time_origin_ns"] == origin_ns


def _write(path: Path, channels: list[tuple[str, str]], origin_ns: int = 0, n: int = 400) -> None:
    rng = np.random.default_rng(0)
    with path.open("wb") as fh:
        w = Writer(fh)
        w.start()
        ids = {}
        for topic, ros in channels:
            sid = w.register_schema(
                name=ros, encoding="jsonschema", data=json.dumps(json_schema(ros)).encode()
            )
            ids[topic] = (w.register_channel(topic=topic, message_encoding="json", schema_id=sid), ros)
        for k in range(n):
            ns = origin_ns + k * 1_000_000
            header = {"stamp": {"sec": ns // 10**9, "nanosec": ns % 10**9}, "frame_id": "base"}
            for cid, ros in ids.values():
                vec = dict(
                    zip(
                        "xyz",
                        (0.3 + 0.01 * np.sin(k / 30), 0.1, 0.2 + 1e-3 * rng.standard_normal()),
                        strict=True,
                    )
                )
                msg = (
                    {"header": header, "point": vec}
                    if ros.endswith("PointStamped")
                    else {"header": header, "wrench": {"force": vec, "torque": {"x": 0, "y": 0, "z": 0}}}
                )
                w.add_message(cid, log_time=ns, publish_time=ns, data=json.dumps(msg).encode())
        w.finish()  # type: ignore[no-untyped-call]


def test_mcap_without_force_topic_names_what_it_has(tmp_path: Path) -> None:
    log = tmp_path / "noforce.mcap"
    _write(log, [("/tip/point", "geometry_msgs/PointStamped")])
    with pytest.raises(
        InputError, match=r"no force topic of type geometry_msgs/WrenchStamped; topics: /tip/point"
    ):
        read_log(log)
    out = run("analyze", log, "-o", tmp_path / "out")
    assert out.returncode == 1 and len(out.stderr.strip().splitlines()) == 1 and "Traceback" not in out.stderr
    assert not (tmp_path / "out" / "noforce").exists()


def test_truncated_mcap_is_refused_with_one_line(tmp_path: Path) -> None:
    data = SAMPLE_MCAP.read_bytes()
    log = tmp_path / "cut.mcap"
    log.write_bytes(data[: len(data) // 2])
    out = run("analyze", log, "-o", tmp_path / "out")
    assert out.returncode == 1 and "cut.mcap" in out.stderr and "Traceback" not in out.stderr
    assert len(out.stderr.strip().splitlines()) == 1


def test_simulate_writes_mcap(tmp_path: Path) -> None:
    out = run("simulate", "weighing-machine", "-o", tmp_path / "wm.mcap", "--seed", "2")
    assert out.returncode == 0, out.stderr
    assert (tmp_path / "wm.truth.csv").is_file()
    assert len(analyze_log(tmp_path / "wm.mcap").result.detections) == 4
