"""One simulated recording in the layouts robots record (tests/ros_fixtures.py): each must give
the base-frame CSV's detections and segment table, and say which streams and frames it used."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
from ros_fixtures import (
    ArmScene,
    arm_scene,
    assert_same_segment_tables,
    base_csv,
    write_arm_bag,
    write_two_files,
)

from impercept.errors import InputError
from impercept.pipeline import Analysis, analyze_log
from impercept.read import read_log
from impercept.read.inspect import inspect_log
from impercept.report.files import segments_csv

RTOL = 1e-6
"""The transforms are exact at the sample times: only rounding separates the layouts."""


@pytest.fixture(scope="module")
def scene() -> ArmScene:
    return arm_scene()


@pytest.fixture(scope="module")
def folder(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("ros_frames")


@pytest.fixture(scope="module")
def reference(scene: ArmScene, folder: Path) -> Analysis:
    return analyze_log(base_csv(scene, folder / "base.csv"))


def assert_same_analysis(got: Analysis, want: Analysis) -> None:
    """Same detections and the same segment table, every number to RTOL."""
    np.testing.assert_array_equal(got.result.detections.k_c, want.result.detections.k_c)
    np.testing.assert_array_equal(got.result.detections.kappa, want.result.detections.kappa)
    np.testing.assert_allclose(
        got.result.detections.t_change_s, want.result.detections.t_change_s, rtol=1e-12
    )
    assert_same_segment_tables(segments_csv(got.segments), segments_csv(want.segments), RTOL)


def _bag(scene: ArmScene, folder: Path, layout: str, storage: str) -> Path:
    suffix = {"ros1": ".bag", "mcap-ros1": ".mcap", "mcap-json": ".mcap"}.get(storage, "")
    name = f"{layout}-{storage}{suffix}"
    return write_arm_bag(scene, folder / name, layout=layout, storage=storage)


BASE: dict[str, Any] = {"ros": {"base_frame": "base_link"}}


@pytest.mark.parametrize("storage", ["ros1", "sqlite3", "mcap", "mcap-file", "mcap-ros1", "mcap-json"])
def test_arm_with_tf_gives_the_base_frame_csv_numbers(
    scene: ArmScene, folder: Path, reference: Analysis, storage: str
) -> None:
    if storage == "mcap-file":  # the storage file of a ROS 2 bag on its own, as a standalone .mcap
        (log,) = _bag(scene, folder, "arm", "mcap").glob("*.mcap")
    else:
        log = _bag(scene, folder, "arm", storage)
    # a JSON MCAP is read with the [mcap] table (the ROS readers take [ros], else [mcap])
    got = analyze_log(log, config={"mcap": BASE["ros"]} if storage == "mcap-json" else BASE)
    assert_same_analysis(got, reference)
    d = got.recording.details
    assert d["force_topic"] == "/netft_data"
    assert d["tf"] == {"base_frame": "base_link", "tip_frame": "link_probe"}
    assert d["force_frame"] == {"from": "link_ft", "to": "base_link", "how": "tf"}
    warnings = "\n".join(d["warnings"])
    assert "'/joint_states' (JointState) is not used for positions: it has 6 joints" in warnings
    assert "force from '/netft_data', chosen of 2 WrenchStamped topics" in warnings
    assert "/forcetorque (144 messages, 60% of the other stream's span)" in warnings
    assert 'force_topic = "/netft_data"\ntip_frame = "link_probe"\nbase_frame = "base_link"' in warnings


@pytest.mark.parametrize(
    ("layout", "config", "how"),
    [
        ("tf_only", BASE, "tf"),
        ("unsorted", BASE, "tf"),
        ("transform_only", {}, "pose orientation"),
        ("pose_only", {"ros": {"tip_frame": "link_ft"}}, "pose orientation"),
    ],
)
@pytest.mark.parametrize("storage", ["ros1", "sqlite3", "mcap-json"])
def test_other_layouts_give_the_same_numbers(
    scene: ArmScene,
    folder: Path,
    reference: Analysis,
    layout: str,
    config: dict[str, Any],
    how: str,
    storage: str,
) -> None:
    if storage == "mcap-json":
        config = {"mcap": config.get("ros", {})}
    got = analyze_log(_bag(scene, folder, layout, storage), config=config)
    assert_same_analysis(got, reference)
    assert got.recording.details["force_frame"]["how"] == how


def test_the_default_base_is_the_root_of_the_tree(scene: ArmScene, folder: Path) -> None:
    got = analyze_log(_bag(scene, folder, "tf_only", "sqlite3"))
    rec = got.recording
    assert rec.details["tf"]["base_frame"] == "map"
    # map -> base_link: 30 degrees about z and (1.5, -0.4, 0): p_map = Rz(30) p + (1.5, -0.4, 0)
    c, s = np.cos(np.radians(30)), np.sin(np.radians(30))
    p = scene.sim.p_r_m[: rec.n_samples]
    want = np.column_stack([c * p[:, 0] - s * p[:, 1] + 1.5, s * p[:, 0] + c * p[:, 1] - 0.4, p[:, 2]])
    np.testing.assert_allclose(rec.p_r_m, want, atol=1e-12)


def test_a_wrench_in_a_frame_nothing_relates_is_used_as_is_with_a_warning(
    scene: ArmScene, folder: Path
) -> None:
    got = analyze_log(_bag(scene, folder, "pose_only", "sqlite3"))
    d = got.recording.details
    assert d["force_frame"] == {
        "from": "link_ft",
        "to": "base_link",
        "how": "none: used as if in the base frame",
    }
    assert any("neither tf nor the pose stream relates the two" in w for w in d["warnings"])
    # the numbers are the wrench's as they are, negated: nothing turned
    np.testing.assert_allclose(got.recording.f_N, -scene.wrench_ft[: got.recording.n_samples], rtol=0, atol=0)


def test_a_joint_state_that_does_not_fit_the_profile_is_refused_when_named(
    scene: ArmScene, folder: Path
) -> None:
    with pytest.raises(InputError, match=r"it has 6 joints .* the kinematics cannot use it"):
        analyze_log(_bag(scene, folder, "arm", "ros1"), config={"ros": {"position_topic": "/joint_states"}})


def test_a_missing_tip_frame_is_named(scene: ArmScene, folder: Path) -> None:
    with pytest.raises(InputError, match=r"tip_frame = 'tool9' is not in tf \(frames: base_link, link_1"):
        analyze_log(_bag(scene, folder, "tf_only", "ros1"), config={"ros": {"tip_frame": "tool9"}})


def test_inspect_lists_each_topic_once_with_frames_tf_and_the_choice(scene: ArmScene, folder: Path) -> None:
    path = _bag(scene, folder, "arm", "ros1")  # /tf from two publishers: two connections
    result = inspect_log(path)
    names = [s.name for s in result.streams]
    assert names == ["/forcetorque", "/joint_states", "/netft_data", "/tf", "/tf_static", "/tip_pose"]
    assert {s.name: s.count for s in result.streams}["/tf"] == scene.stamps_ns.shape[0]
    text = "\n".join(result.lines())
    assert "  /netft_data: link_ft\n" in text
    assert "  link_6 -> link_ft (static)\n" in text
    assert "choice: force /netft_data, positions from tf map <- link_probe (tf)" in text
    assert "preferred to /tip_pose" in text
    assert '    force_topic = "/netft_data"' in text


def test_a_force_file_and_a_pose_file_are_one_recording(
    scene: ArmScene, folder: Path, reference: Analysis
) -> None:
    force, _pose = write_two_files(scene, folder / "force.csv", folder / "pose.csv")
    got = analyze_log(force, config={"csv": {"position_file": "pose.csv"}})
    assert_same_analysis(got, reference)
    assert got.recording.details["files"]["position"] == str(folder / "pose.csv")


def test_a_slower_pose_file_is_interpolated_onto_the_force_times(scene: ArmScene, tmp_path: Path) -> None:
    force, _pose = write_two_files(scene, tmp_path / "f.csv", tmp_path / "p.csv", pose_every=2)
    rec = read_log(force, {"csv": {"position_file": str(tmp_path / "p.csv")}})
    n = scene.sim.time_s.shape[0]  # 721: the pose file holds samples 0, 2, ..., 720
    assert rec.n_samples == n
    p = scene.sim.p_r_m
    np.testing.assert_array_equal(rec.p_r_m[::2], p[::2])
    np.testing.assert_allclose(rec.p_r_m[1::2], 0.5 * (p[0:-1:2] + p[2::2]), rtol=0, atol=1e-15)
    np.testing.assert_array_equal(rec.f_N, scene.sim.f_N)


def test_a_missing_position_file_is_named(scene: ArmScene, tmp_path: Path) -> None:
    force, _pose = write_two_files(scene, tmp_path / "f.csv", tmp_path / "p.csv")
    with pytest.raises(InputError, match=r"position_file = 'nope.csv': no file .*nope.csv"):
        read_log(force, {"csv": {"position_file": "nope.csv"}})


def test_named_joints_of_a_bigger_arm_with_tf_are_used_with_a_warning(scene: ArmScene, folder: Path) -> None:
    # what the old refusal told users to do: the joints are used (the user named them), but said so
    cfg = {"ros": {"joints": ["joint_1", "joint_2", "joint_3"]}}
    rec = read_log(_bag(scene, folder, "arm", "ros1"), cfg)
    assert rec.details["position_topic"] == "/joint_states"
    assert any("positions from 3 of the 6 joints of '/joint_states'" in w for w in rec.details["warnings"])


def test_wrenches_before_tf_starts_are_left_out_not_extrapolated(scene: ArmScene, folder: Path) -> None:
    rec = read_log(_bag(scene, folder, "tf_late", "ros1"), BASE)
    n = scene.sim.time_s.shape[0]
    first = n // 4  # /tf from sample n // 4 on
    assert rec.n_samples == n - first
    np.testing.assert_allclose(rec.p_r_m, scene.sim.p_r_m[first:], rtol=0, atol=1e-15)
    np.testing.assert_allclose(rec.f_N, scene.sim.f_N[first:], rtol=0, atol=1e-13)


def test_the_logs_impercept_writes_keep_the_two_topic_path() -> None:
    sample = Path(__file__).resolve().parents[1] / "sample_logs"
    for name in ("weighing-machine.bag", "weighing-machine-ros2"):
        rec = read_log(sample / name)
        assert rec.details["reader"] != "rosbag (frames and tf)"
        assert "force_frame" not in rec.details
