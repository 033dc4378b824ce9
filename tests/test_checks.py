"""The segmentation's sanity checks: they speak up on a reversed or offset force, stay silent on
the plain recording, and never change a number."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
from ros_fixtures import ArmScene, arm_scene, base_csv, write_reaction_csv

from impercept.pipeline import analyze_log, analyze_recording
from impercept.read import read_log
from impercept.segment.checks import CheckParams, check_segments, force_offset, force_reversed

REACTION_COLUMNS = {
    "time_s": "t [s]", "x_m": "X [mm]", "y_m": "Y [mm]", "z_m": "Z [mm]",
    "fx_N": "Fx [N]", "fy_N": "Fy [N]", "fz_N": "Fz [N]",
}  # fmt: skip
READ_AS_IS = {"csv": {"delimiter": ";", "columns": REACTION_COLUMNS, "units": {"position": "mm"}}}


@pytest.fixture(scope="module")
def scene() -> ArmScene:
    return arm_scene()


def test_the_plain_recording_raises_no_warning(scene: ArmScene, tmp_path: Path) -> None:
    a = analyze_log(base_csv(scene, tmp_path / "base.csv"))
    r = a.result
    assert check_segments(a.segments, r.p_r_m, r.f_N, r.params.A) == []
    assert not any("looks" in w for w in map(str, a.recording.details.get("warnings", [])))


def test_a_reaction_force_read_as_is_is_reported_reversed(scene: ArmScene, tmp_path: Path) -> None:
    a = analyze_log(write_reaction_csv(scene, tmp_path / "reaction.csv"), config=READ_AS_IS)
    warnings = [w for w in map(str, a.recording.details["warnings"]) if "force looks reversed" in w]
    assert len(warnings) == 1
    assert "[csv.scale] fx_N = -1" in warnings[0]
    # the same check on the same segments, called directly: the pipeline only adds the text
    r = a.result
    assert force_reversed(a.segments, r.p_r_m, r.params.A) == warnings
    # a stricter rule (every contact segment) stays silent here: 2 of 3
    assert force_reversed(a.segments, r.p_r_m, r.params.A, CheckParams(reversed_share=0.99)) == []


def test_an_offset_in_free_motion_is_reported_and_changes_no_number(scene: ArmScene, tmp_path: Path) -> None:
    rec = read_log(base_csv(scene, tmp_path / "base.csv"))
    offset = dataclasses.replace(rec, f_N=rec.f_N + np.array([0.0, 0.0, 2.0]), details=dict(rec.details))
    a = analyze_recording(offset)
    warnings = [w for w in map(str, a.recording.details.get("warnings", [])) if "not zeroed" in w]
    assert len(warnings) == 1, a.recording.details.get("warnings")
    assert force_offset(a.segments, a.result.f_N) == warnings
    # the numbers are the estimator's and segmentation's alone: the check only adds text
    b = analyze_recording(dataclasses.replace(offset, details={}))
    np.testing.assert_array_equal(a.result.detections.k_c, b.result.detections.k_c)
    for s, t in zip(a.segments, b.segments, strict=True):
        assert s.batch is not None and t.batch is not None
        np.testing.assert_array_equal(s.batch.theta_I, t.batch.theta_I)
