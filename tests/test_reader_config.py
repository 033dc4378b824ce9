"""Each reader's config table is one validated object: an unknown key or a bad value is refused
in one line quoting it and the accepted ones, whatever log is read; a table is read by the
reader that takes the file (an MCAP file's ROS channels by the ROS reader, with its table)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from conftest import ROOT, SAMPLE_LOG
from rosbags.rosbag2 import StoragePlugin, Writer
from test_cli import run

from impercept.errors import ParameterError
from impercept.read import find_reader, read_log, registered_readers
from impercept.read.ros.types import typestore

SAMPLES = ROOT / "sample_logs"


@pytest.mark.parametrize(
    ("config", "message"),
    [
        ({"ros": {"time": "lgo"}}, 'config [ros] time = \'lgo\': use "header" or "log"'),
        ({"mcap": {"time": "lgo"}}, 'config [mcap] time = \'lgo\': use "header" or "log"'),
        ({"ros": {"force_topc": "/w"}}, "config [ros]: unknown key 'force_topc'; keys are force_field"),
        ({"ros": {"force_sign": 2}}, "config [ros] force_sign = 2: use -1"),
        ({"ros": {"force_sign": True}}, "config [ros] force_sign = True: use -1"),
        ({"mcap": {"force_frame": "world"}}, 'config [mcap] force_frame = \'world\': use "sensor" or "base"'),
        ({"ros": {"joints": ["a", "b"]}}, "config [ros] joints = ['a', 'b']: the names of the arm's three"),
        (
            {"ros": {"force_field": "wrench..force"}},
            "config [ros] force_field = 'wrench..force': a field path",
        ),
        ({"ros": {"position_topic": 3}}, "config [ros] position_topic = 3: a topic name"),
        ({"csv": {"force_frame": "tool"}}, 'config [csv] force_frame = \'tool\': use "sensor" or "base"'),
        ({"csv": {"delimter": ";"}}, "config [csv]: unknown key 'delimter'"),
        ({"ros": "header"}, "config [ros]: a table of keys"),
    ],
)
def test_bad_tables_are_refused_whatever_the_log(config: dict[str, object], message: str) -> None:
    for log in (SAMPLE_LOG, SAMPLES / "weighing-machine.bag", SAMPLES / "weighing-machine-ros2.mcap"):
        with pytest.raises(ParameterError) as info:
            read_log(log, config)
        assert str(info.value).startswith(message), str(info.value)
        assert "\n" not in str(info.value)


def test_bad_table_is_one_line_from_the_cli(tmp_path: Path) -> None:
    cfg = tmp_path / "c.toml"
    cfg.write_text('[ros]\ntime = "lgo"\n')
    out = run("analyze", SAMPLES / "weighing-machine.bag", "--config", cfg, "-o", tmp_path / "out")
    assert out.returncode == 1
    assert out.stderr.strip().splitlines() == [
        'impercept: error: config [ros] time = \'lgo\': use "header" or "log"'
    ]
    assert not (tmp_path / "out").exists()


def test_good_values_read_as_the_defaults() -> None:
    default = read_log(SAMPLES / "weighing-machine.bag")
    named = read_log(
        SAMPLES / "weighing-machine.bag",
        {
            "ros": {
                "time": "header",
                "force_sign": -1,
                "force_topic": "/ft_sensor/wrench",
                "force_field": "wrench.force",
            }
        },
    )
    np.testing.assert_array_equal(named.f_N, default.f_N)
    flipped = read_log(SAMPLES / "weighing-machine.bag", {"ros": {"force_sign": 1.0}})
    np.testing.assert_array_equal(flipped.f_N, -default.f_N)


def test_each_file_has_exactly_one_reader() -> None:
    logs = [
        SAMPLE_LOG,
        SAMPLES / "weighing-machine.mcap",
        SAMPLES / "weighing-machine-ros2.mcap",
        SAMPLES / "weighing-machine.bag",
        SAMPLES / "weighing-machine-ros2",
    ]
    want = ["csv", "mcap", "rosbag2", "rosbag1", "rosbag2"]
    for log, name in zip(logs, want, strict=True):
        takers = [r.name for r in registered_readers() if r.can_read(log)]
        assert takers == [name], (log, takers)
        assert find_reader(log).name == name


def _encoder_mcap(path: Path) -> None:
    """A ROS 2 MCAP (rosbags' writer, mcap storage) of encoder counts and the wrench in the
    sensor frame, as the Mini-Robot records."""
    from impercept.simulate.weighing_machine import simulate_weighing_machine  # noqa: PLC0415

    sim = simulate_weighing_machine(0)
    counts, f_sensor = sim.encoder_view()
    store = typestore()
    t = store.types
    folder = path.with_suffix("")
    with Writer(folder, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        c_enc = w.add_connection("/joint_encoders", "impercept_msgs/msg/EncoderCounts", typestore=store)
        c_w = w.add_connection("/ft_sensor/wrench", "geometry_msgs/msg/WrenchStamped", typestore=store)
        vec = t["geometry_msgs/msg/Vector3"]
        for k in range(sim.time_s.shape[0]):
            ns = round(float(sim.time_s[k]) * 1e9)
            header = t["std_msgs/msg/Header"](
                stamp=t["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=ns % 10**9), frame_id=""
            )
            enc = t["impercept_msgs/msg/EncoderCounts"](header=header, counts=counts[k].astype(np.int64))
            f = (-f_sensor[k]).tolist()
            wr = t["geometry_msgs/msg/WrenchStamped"](
                header=header,
                wrench=t["geometry_msgs/msg/Wrench"](
                    force=vec(x=f[0], y=f[1], z=f[2]), torque=vec(x=0.0, y=0.0, z=0.0)
                ),
            )
            w.write(c_enc, ns, store.serialize_cdr(enc, "impercept_msgs/msg/EncoderCounts"))
            w.write(c_w, ns, store.serialize_cdr(wr, "geometry_msgs/msg/WrenchStamped"))
    (mcap,) = folder.glob("*.mcap")
    mcap.rename(path)


def test_mcap_table_reaches_the_ros_reader_of_a_ros_mcap(tmp_path: Path) -> None:
    """[mcap] force_frame = "sensor" on a ROS 2 MCAP of joint encoders: the ROS reader takes the
    file and honours it (it was refused, checked for JSON channels first); [ros] wins where both."""
    log = tmp_path / "enc.mcap"
    _encoder_mcap(log)
    assert find_reader(log).name == "rosbag2"
    ref = read_log(SAMPLES / "weighing-machine-encoders.bag")
    for config in ({"mcap": {"force_frame": "sensor"}}, {"ros": {"force_frame": "sensor"}}, {}):
        rec = read_log(log, config)
        assert rec.details["position_type"] == "impercept_msgs/EncoderCounts"
        np.testing.assert_array_equal(rec.p_r_m, ref.p_r_m)
        np.testing.assert_array_equal(rec.f_N, ref.f_N)
    both = read_log(log, {"mcap": {"force_sign": 1}, "ros": {}})
    np.testing.assert_array_equal(both.f_N, ref.f_N)  # [ros] used: the default sign
    flipped = read_log(log, {"mcap": {"force_sign": 1}})
    assert not np.array_equal(flipped.f_N, ref.f_N)
