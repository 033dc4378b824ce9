"""Mini-Robot kinematics: counts -> angles -> tip position, and the sensor's rotation."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from test_cli import run

from impercept.errors import InputError, ParameterError
from impercept.kinematics import DEFAULT_PROFILE, forward, geometric_jacobian, load_profile
from impercept.pipeline import analyze_log


def test_moving_one_joint_moves_the_tip_by_the_jacobian_column() -> None:
    prof = load_profile()
    rng = np.random.default_rng(0)
    q = rng.uniform(-1.5, 1.5, (20, 3))
    jac = geometric_jacobian(prof, q)  # from the joint axes, not from differences
    h = 1e-6
    for i in range(3):
        dq = np.zeros(3)
        dq[i] = h
        numeric = (forward(prof, q + dq)[0] - forward(prof, q - dq)[0]) / (2 * h)
        np.testing.assert_allclose(numeric, jac[:, :, i], rtol=0, atol=1e-9)


def test_pose_known_by_hand() -> None:
    """Base yawed 90 deg, arm horizontal: the arm points along base +y at 0.10 m height, the
    sensor's x along the arm (base +y), its z (Rx(90) then Rz(90)) along base +x."""
    prof = load_profile()
    p, rot = forward(prof, np.array([[math.pi / 2, 0.0, 0.0]]))
    np.testing.assert_allclose(p[0], [0.0, 0.15 + 0.15 + 0.039, 0.10], atol=1e-15)
    np.testing.assert_allclose(rot[0] @ [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], atol=1e-15)
    np.testing.assert_allclose(rot[0] @ [0.0, 0.0, 1.0], [1.0, 0.0, 0.0], atol=1e-15)


def test_counts_decode_at_16000_per_revolution() -> None:
    prof = load_profile()
    assert prof.counts_per_rev == 16000  # 500 P/R x4 quadrature x 8:1
    np.testing.assert_allclose(prof.counts_to_rad(np.array([[4000.0, -8000.0, 16000.0]])),
                               [[math.pi / 2, -math.pi, 2 * math.pi]])  # fmt: skip


def _joint_log(tmp_path: Path, unit: str) -> tuple[Path, Path]:
    """The same motion as joint angles (or counts) with sensor-frame forces, and as Cartesian."""
    prof = load_profile()
    n = 3000
    t = np.arange(n) * 1e-3
    q = np.column_stack(
        [0.2 + 0.3 * np.sin(0.9 * t), 0.4 + 0.2 * np.sin(1.7 * t + 1), -0.8 + 0.25 * np.sin(2.3 * t)]
    )
    if unit == "counts":
        counts = np.round(q / (2 * math.pi) * prof.counts_per_rev)
        q = prof.counts_to_rad(counts)
    p, rot = forward(prof, q)
    rng = np.random.default_rng(3)
    f_base = (p - p.mean(axis=0)) @ np.diag([200.0, 300.0, 400.0]).T + 0.02 * rng.standard_normal((n, 3))
    f_sensor = np.einsum("nba,nb->na", rot, f_base)  # R^T f
    joints = counts if unit == "counts" else q
    names = "enc1,enc2,enc3" if unit == "counts" else "q1_rad,q2_rad,q3_rad"
    jlog, clog = tmp_path / f"joints-{unit}.csv", tmp_path / "cartesian.csv"
    with jlog.open("w") as fh:
        fh.write(f"time_s,{names},fx_N,fy_N,fz_N\n")
        for row in np.column_stack([t, joints, f_sensor]).tolist():
            fh.write(",".join(map(repr, row)) + "\n")
    with clog.open("w") as fh:
        fh.write("time_s,x_m,y_m,z_m,fx_N,fy_N,fz_N\n")
        for row in np.column_stack([t, p, f_base]).tolist():
            fh.write(",".join(map(repr, row)) + "\n")
    return jlog, clog


@pytest.mark.parametrize("unit", ["rad", "counts"])
def test_joint_logs_analyse_like_their_cartesian_twin(tmp_path: Path, unit: str) -> None:
    jlog, clog = _joint_log(tmp_path, unit)
    a, b = analyze_log(jlog), analyze_log(clog)
    assert a.recording.details["kinematics"]["joint_input"] == unit
    np.testing.assert_allclose(a.recording.p_r_m, b.recording.p_r_m, rtol=0, atol=1e-15)
    np.testing.assert_allclose(a.recording.f_N, b.recording.f_N, rtol=0, atol=1e-12)
    both = a.result.valid & b.result.valid
    np.testing.assert_allclose(a.result.K[both], b.result.K[both], rtol=1e-6, atol=1e-6)


def test_another_robot_profile_from_a_file(tmp_path: Path) -> None:
    text = DEFAULT_PROFILE.read_text().replace("a_m = 0.15", "a_m = 0.30", 1)
    other = tmp_path / "longer.toml"
    other.write_text(text)
    q = np.array([[0.0, 0.0, 0.0]])
    assert forward(load_profile(other), q)[0][0, 0] == pytest.approx(0.339 + 0.15)
    jlog, _ = _joint_log(tmp_path, "rad")
    assert run("analyze", jlog, "-o", tmp_path / "out", "--kinematics", other, "--no-figure").returncode == 0


def test_bad_profile_is_one_line(tmp_path: Path) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text("[[joints]]\nd_m = 0.1\n")
    with pytest.raises(ParameterError, match="exactly three"):
        load_profile(bad)
    jlog, _ = _joint_log(tmp_path, "rad")
    out = run("analyze", jlog, "-o", tmp_path / "out", "--kinematics", bad)
    assert out.returncode == 1 and len(out.stderr.strip().splitlines()) == 1 and "exactly three" in out.stderr


def test_shipped_encoder_log_goes_through_the_kinematics() -> None:
    """The sample recording as the Mini-Robot logs it: counts of 16000 per revolution and
    sensor-frame forces; the simulator's positions came through those very counts."""
    from conftest import ROOT, SAMPLE_LOG  # noqa: PLC0415

    from impercept.kinematics.inverse import inverse  # noqa: PLC0415

    enc = analyze_log(ROOT / "sample_logs" / "weighing-machine-encoders.csv")
    cart = analyze_log(SAMPLE_LOG)
    assert enc.recording.details["kinematics"]["joint_input"] == "counts"
    np.testing.assert_array_equal(enc.recording.p_r_m, cart.recording.p_r_m)
    assert [s.label for s in enc.segments] == list("ABCDE")
    np.testing.assert_array_equal(enc.result.detections.k_c, cart.result.detections.k_c)
    prof = load_profile()
    q = inverse(prof, cart.recording.p_r_m[:50])
    np.testing.assert_allclose(forward(prof, q)[0], cart.recording.p_r_m[:50], atol=1e-12)


def test_encoder_bag_is_the_encoder_csv_with_the_message_definition_inside() -> None:
    from conftest import ROOT  # noqa: PLC0415
    from rosbags.rosbag1 import Reader  # noqa: PLC0415

    bag = ROOT / "sample_logs" / "weighing-machine-encoders.bag"
    with Reader(bag) as r:
        (con,) = [c for c in r.connections if c.topic == "/joint_encoders"]
        assert con.msgtype == "impercept_msgs/msg/EncoderCounts"
        assert "int64[] counts" in con.msgdef.data
    a = analyze_log(bag)
    b = analyze_log(ROOT / "sample_logs" / "weighing-machine-encoders.csv")
    np.testing.assert_array_equal(a.recording.p_r_m, b.recording.p_r_m)
    np.testing.assert_allclose(a.recording.f_N, b.recording.f_N, rtol=0, atol=1e-15)
    np.testing.assert_array_equal(a.result.detections.k_c, b.result.detections.k_c)


def test_joint_state_bag_by_joint_name(tmp_path: Path) -> None:
    """A JointState with extra joints: the arm's three are named in [ros] joints."""
    from rosbags.rosbag2 import Writer  # noqa: PLC0415

    from impercept.read import read_log  # noqa: PLC0415
    from impercept.read.ros.types import typestore  # noqa: PLC0415

    store = typestore()
    prof = load_profile()
    n = 300
    q = np.column_stack([0.2 + 0.1 * np.sin(np.arange(n) / 40), np.full(n, 0.4), np.full(n, -0.8)])
    t = store.types
    bag = tmp_path / "js"
    with Writer(bag, version=9) as w:
        cj = w.add_connection("/joint_states", "sensor_msgs/msg/JointState", typestore=store)
        cw = w.add_connection("/wrench", "geometry_msgs/msg/WrenchStamped", typestore=store)
        for k in range(n):
            ns = k * 1_000_000
            header = t["std_msgs/msg/Header"](
                stamp=t["builtin_interfaces/msg/Time"](sec=0, nanosec=ns), frame_id=""
            )
            js = t["sensor_msgs/msg/JointState"](
                header=header,
                name=["gripper", "elbow", "shoulder", "yaw"],
                position=np.array([0.01, q[k, 2], q[k, 1], q[k, 0]]),
                velocity=np.zeros(0),
                effort=np.zeros(0),
            )
            vec = t["geometry_msgs/msg/Vector3"]
            wr = t["geometry_msgs/msg/WrenchStamped"](
                header=header,
                wrench=t["geometry_msgs/msg/Wrench"](
                    force=vec(x=0.1 * np.sin(k), y=0.0, z=1.0 + 0.01 * k), torque=vec(x=0.0, y=0.0, z=0.0)
                ),
            )
            w.write(cj, ns, store.serialize_cdr(js, "sensor_msgs/msg/JointState"))
            w.write(cw, ns, store.serialize_cdr(wr, "geometry_msgs/msg/WrenchStamped"))
    with pytest.raises(InputError, match=r"has 4 joints .* name the arm.s three"):
        read_log(bag)
    rec = read_log(bag, {"ros": {"joints": ["yaw", "shoulder", "elbow"]}})
    np.testing.assert_allclose(rec.p_r_m, forward(prof, q)[0], atol=1e-15)
    assert rec.details["kinematics"]["joint_input"] == "rad"
