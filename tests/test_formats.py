"""The same recording from different formats gives the same analysis."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from conftest import ROOT, SAMPLE_LOG, SHARED_DATA
from mcap.writer import Writer
from test_cli import run

from impercept.errors import ImperceptError, InputError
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


def test_truncated_mcap_is_analysed_up_to_the_damage_with_a_warning(tmp_path: Path) -> None:
    data = SAMPLE_MCAP.read_bytes()
    log = tmp_path / "cut.mcap"
    log.write_bytes(data[: len(data) // 2])
    out = run("analyze", log, "-o", tmp_path / "out", "--no-figure")
    assert out.returncode == 0, out.stderr
    lines = [line for line in out.stderr.strip().splitlines() if line.startswith("impercept: warning:")]
    assert len(lines) == 1 and "cut.mcap" in lines[0]
    assert "damaged at byte" in lines[0] and "analysed up to t =" in lines[0]
    full, part = read_log(SAMPLE_MCAP), read_log(log)
    assert 0.3 * full.n_samples < part.n_samples < 0.7 * full.n_samples
    np.testing.assert_array_equal(part.f_N, full.f_N[: part.n_samples])
    report = json.loads((tmp_path / "out" / "cut" / "report.json").read_text())
    assert [w["message"] for w in report["warnings"]] == [lines[0].removeprefix("impercept: warning: ")]
    assert run("analyze", log, "-o", tmp_path / "q", "--no-figure", "--quiet").stderr == ""


def test_mcap_cut_before_any_message_is_refused(tmp_path: Path) -> None:
    log = tmp_path / "stub.mcap"
    log.write_bytes(SAMPLE_MCAP.read_bytes()[:300])
    with pytest.raises(InputError, match="breaks off before any message"):
        read_log(log)


def test_simulate_writes_mcap(tmp_path: Path) -> None:
    out = run("simulate", "weighing-machine", "-o", tmp_path / "wm.mcap", "--seed", "2")
    assert out.returncode == 0, out.stderr
    assert (tmp_path / "wm.truth.csv").is_file()
    assert len(analyze_log(tmp_path / "wm.mcap").result.detections) == 4


SAMPLES = [
    "weighing-machine.mcap",
    "weighing-machine-ros2.mcap",
    "weighing-machine.bag",
    "weighing-machine-ros2",
]


@pytest.mark.parametrize("name", SAMPLES)
def test_every_shipped_format_gives_the_csv_analysis(name: str) -> None:
    a, b = analyze_log(SAMPLE_LOG), analyze_log(ROOT / "sample_logs" / name)
    np.testing.assert_array_equal(b.result.detections.k_c, a.result.detections.k_c)
    np.testing.assert_array_equal(b.recording.p_r_m, a.recording.p_r_m)
    # encoder logs store the force in the sensor frame: rotated back, it agrees to rounding
    np.testing.assert_allclose(b.recording.f_N, a.recording.f_N, rtol=0, atol=1e-13)
    for sa, sb in zip(a.segments, b.segments, strict=True):
        assert sb.label == sa.label and sb.t_start_s == pytest.approx(sa.t_start_s, abs=1e-9)
        assert sa.batch is not None and sb.batch is not None
        np.testing.assert_allclose(sb.batch.theta_I, sa.batch.theta_I, rtol=1e-12, atol=1e-9)
        assert [d.label for d in sb.directions] == [d.label for d in sa.directions]


def test_ros2_bag_with_mcap_storage_and_its_standalone_file(tmp_path: Path) -> None:
    out = run("simulate", "weighing-machine", "-o", tmp_path / "wm2", "--format", "ros2-mcap")
    assert out.returncode == 0, out.stderr
    (inner,) = (tmp_path / "wm2").glob("*.mcap")
    ref = analyze_log(SAMPLE_LOG).result.detections.k_c
    for log in (tmp_path / "wm2", inner):
        rec = read_log(log)
        assert rec.details["reader"] == "rosbag"
        np.testing.assert_array_equal(analyze_log(log).result.detections.k_c, ref)


@pytest.mark.parametrize("bag", ["test_bag_mcap", "test_bag_sqlite3"])
def test_shared_ros2_bags_streams_found_by_type(shared_data: Path, bag: str) -> None:
    from impercept.read import find_reader  # noqa: PLC0415

    path = shared_data / "bags" / bag
    streams = find_reader(path).read(path, {})
    assert streams.details["force_topic"] == "/test/geometry_msgs/wrench_stamped"
    assert streams.details["position_topic"] == "/test/sensor_msgs/joint_state"
    assert streams.q_unit == "rad"


def _shared_files() -> list[str]:
    base = SHARED_DATA
    out = [str(p.relative_to(base)) for p in sorted((base / "bad-inputs").glob("*/*"))]
    out += [
        str(p.relative_to(base)) for p in sorted((base / "bags").glob("*")) if p.name != "mcap-conformance"
    ]
    out += [str(p.relative_to(base)) for p in sorted((base / "bags" / "mcap-conformance").glob("*.mcap"))]
    return out


@pytest.mark.parametrize("rel", _shared_files())
def test_every_shared_file_is_read_or_refused_with_a_reason(shared_data: Path, rel: str) -> None:
    """In process: either a recording, or an ImperceptError that names the file (the CLI prints
    exactly that message as its one line, as the test below checks on one file of each kind)."""
    path = shared_data / rel
    try:
        rec = read_log(path)
    except ImperceptError as exc:
        assert path.name in str(exc) and "\n" not in str(exc)
    else:
        assert rec.n_samples >= 13


@pytest.mark.parametrize(
    "rel",
    [
        "bad-inputs/rosbag1/empty-file.bag",
        "bad-inputs/rosbag1/legacy-roslib-header.bag",
        "bad-inputs/rosbag2/file_compression",
        "bad-inputs/mcap/NoData.mcap",
        "bags/fake_joint_state.bag",
        "bags/test_bag_sqlite3",
        "bags/mcap-conformance/OneMessage-ch-chx-mx-pad-rch-st-sum.mcap",
    ],
)
def test_shared_file_refused_on_the_command_line_with_one_line(
    shared_data: Path, rel: str, tmp_path: Path
) -> None:
    out = run("analyze", shared_data / rel, "-o", tmp_path / "out", "--no-figure")
    assert "Traceback" not in out.stderr
    assert out.returncode == 1
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and Path(rel).name in lines[0], out.stderr
    assert not (tmp_path / "out").exists() or not any((tmp_path / "out").iterdir())


def test_inspect_lists_streams_and_the_mapping() -> None:
    out = run("inspect", ROOT / "sample_logs" / "weighing-machine.bag")
    assert out.returncode == 0, out.stderr
    assert "/ft_sensor/wrench  geometry_msgs/WrenchStamped" in out.stdout
    assert "7201 msgs" in out.stdout and "1,000.0 Hz" in out.stdout
    assert "force_topic: /ft_sensor/wrench" in out.stdout and "position_topic: /tip/point" in out.stdout


def test_inspect_says_why_nothing_fits(shared_data: Path) -> None:
    out = run("inspect", shared_data / "bags" / "fake_joint_state.bag")
    assert out.returncode == 1
    assert "/fake_joints_state" in out.stdout and "sensor_msgs/JointState" in out.stdout
    assert "analyze cannot use it:" in out.stdout and "no force topic" in out.stdout


def test_mcap_with_ros1_channels(tmp_path: Path) -> None:
    """ROS 1 channels (ros1msg schemas, as ROS 1 tools write MCAP), decoded from the file's definitions."""
    from rosbags.typesys import Stores, get_typestore  # noqa: PLC0415

    from impercept.simulate.rosbag_out import _messages  # noqa: PLC0415
    from impercept.simulate.weighing_machine import simulate_weighing_machine  # noqa: PLC0415

    sim = simulate_weighing_machine(0)
    store = get_typestore(Stores.ROS2_HUMBLE)
    log = tmp_path / "ros1.mcap"
    with log.open("wb") as fh:
        w = Writer(fh)
        w.start(profile="ros1")
        ids = {}
        for topic, typ in (
            ("/tip/point", "geometry_msgs/msg/PointStamped"),
            ("/ft", "geometry_msgs/msg/WrenchStamped"),
        ):
            text, _md5 = store.generate_msgdef(typ, ros_version=1)
            sid = w.register_schema(name=typ.replace("/msg/", "/"), encoding="ros1msg", data=text.encode())
            ids[topic] = (w.register_channel(topic=topic, message_encoding="ros1", schema_id=sid), typ)
        for ns, point, wrench in _messages(sim, store):
            for (cid, typ), msg in zip(ids.values(), (point, wrench), strict=True):
                w.add_message(cid, log_time=ns, publish_time=ns, data=store.serialize_ros1(msg, typ))
        w.finish()  # type: ignore[no-untyped-call]
    rec = read_log(log)
    assert rec.details["reader"] == "mcap (ROS 1 channels)" and rec.details["force_topic"] == "/ft"
    ref = read_log(SAMPLE_LOG)
    np.testing.assert_array_equal(rec.f_N, ref.f_N)
    np.testing.assert_array_equal(rec.p_r_m, ref.p_r_m)


def test_streams_at_different_rates_meet_on_the_faster_ones_times(tmp_path: Path) -> None:
    """Force at 1 kHz, position at 250 Hz with an offset clock: the position is interpolated
    linearly onto the force's times within the span both cover."""
    log = tmp_path / "rates.mcap"
    with log.open("wb") as fh:
        w = Writer(fh)
        w.start()
        sid_p = w.register_schema(
            name="geometry_msgs/PointStamped",
            encoding="jsonschema",
            data=json.dumps(json_schema("geometry_msgs/PointStamped")).encode(),
        )
        sid_w = w.register_schema(
            name="geometry_msgs/WrenchStamped",
            encoding="jsonschema",
            data=json.dumps(json_schema("geometry_msgs/WrenchStamped")).encode(),
        )
        cp = w.register_channel(topic="/p", message_encoding="json", schema_id=sid_p)
        cw = w.register_channel(topic="/w", message_encoding="json", schema_id=sid_w)
        for k in range(2000):
            ns = k * 1_000_000
            vec = {"x": 0.001 * k, "y": 0.0, "z": 0.0}
            msg = {"header": {"stamp": {"sec": 0, "nanosec": 0}}, "wrench": {"force": vec, "torque": vec}}
            w.add_message(cw, log_time=ns, publish_time=ns, data=json.dumps(msg).encode())
        for k in range(480):
            ns = 2_500_000 + k * 4_000_000  # starts 2.5 ms late
            msg = {
                "header": {"stamp": {"sec": 0, "nanosec": 0}},
                "point": {"x": ns * 1e-9, "y": 0.0, "z": 0.0},
            }
            w.add_message(cp, log_time=ns, publish_time=ns, data=json.dumps(msg).encode())
        w.finish()  # type: ignore[no-untyped-call]
    rec = read_log(log)  # header stamps are zero: log times are used
    assert rec.period_s == pytest.approx(1e-3)
    assert rec.time_s[0] == pytest.approx(0.003)  # first force sample inside the position's span
    np.testing.assert_allclose(rec.p_r_m[:, 0], rec.time_s, atol=1e-12)  # x = t, interpolated exactly
    np.testing.assert_allclose(-rec.f_N[:, 0], rec.time_s, atol=1e-12)  # the sensor's sign, negated


def test_configured_topic_of_the_wrong_type_and_missing_schema(tmp_path: Path) -> None:
    log = tmp_path / "two.mcap"
    _write(log, [("/p", "geometry_msgs/PointStamped"), ("/w", "geometry_msgs/WrenchStamped")])
    with pytest.raises(
        InputError, match=r"topic '/p' is geometry_msgs/PointStamped, not geometry_msgs/WrenchStamped"
    ):
        read_log(log, {"mcap": {"force_topic": "/p"}})
    noschema = tmp_path / "noschema.mcap"
    with noschema.open("wb") as fh:
        w = Writer(fh)
        w.start()
        cid = w.register_channel(topic="/w", message_encoding="json", schema_id=0)
        for k in range(20):
            w.add_message(cid, log_time=k, publish_time=k, data=b"{}")
        w.finish()  # type: ignore[no-untyped-call]
    with pytest.raises(InputError, match=r"no force topic .* topics: /w \(no schema, json\)"):
        read_log(noschema)


def test_field_and_frame_choices_in_the_config(tmp_path: Path) -> None:
    log = tmp_path / "two.mcap"
    _write(log, [("/p", "geometry_msgs/PointStamped"), ("/w", "geometry_msgs/WrenchStamped")])
    default = read_log(log)
    named = read_log(log, {"mcap": {"force_field": "wrench.force", "position_field": "point"}})
    np.testing.assert_array_equal(named.f_N, default.f_N)
    with pytest.raises(
        InputError, match=r"topic '/w', message 1: not a geometry_msgs/WrenchStamped .*'nothing'"
    ):
        read_log(log, {"mcap": {"force_field": "wrench.nothing"}})
    with pytest.raises(InputError, match="needs joint positions"):
        read_log(log, {"mcap": {"force_frame": "sensor"}})  # never silently: no orientation known


def test_truncated_bag_is_refused_with_one_line(tmp_path: Path) -> None:
    data = (ROOT / "sample_logs" / "weighing-machine.bag").read_bytes()
    log = tmp_path / "cut.bag"
    log.write_bytes(data[: len(data) // 3])
    out = run("analyze", log, "-o", tmp_path / "out")
    assert out.returncode == 1 and "Traceback" not in out.stderr
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and "cut.bag" in lines[0]
    assert not (tmp_path / "out").exists() or not any((tmp_path / "out").iterdir())
