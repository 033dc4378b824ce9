"""docs/your-own-logs.md: every config on the page, run through the CLI on a recording in its
layout, gives the base-frame CSV's detections and segment table."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from ros_fixtures import (
    ArmScene,
    arm_scene,
    assert_same_segment_tables,
    base_csv,
    write_arm_bag,
    write_reaction_csv,
    write_two_files,
)

ROOT = Path(__file__).resolve().parents[1]
PAGE = ROOT / "docs" / "your-own-logs.md"
BLOCK = re.compile(r"<!-- layout: (\w+) -->\n```toml\n(.*?)```", re.S)


def _configs() -> dict[str, str]:
    return dict(BLOCK.findall(PAGE.read_text(encoding="utf-8")))


def _analyze(log: Path, out: Path, config: Path | None = None) -> dict[str, object]:
    args = [sys.executable, "-m", "impercept.cli", "analyze", str(log), "-o", str(out), "--no-figure"]
    if config is not None:
        args += ["--config", str(config)]
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    run = subprocess.run(args, capture_output=True, text=True, check=False, env=env)
    assert run.returncode == 0, run.stderr
    (folder,) = [p for p in out.iterdir() if p.is_dir()]
    report: dict[str, object] = json.loads((folder / "report.json").read_text(encoding="utf-8"))
    report["_segments"] = (folder / "segments.csv").read_text(encoding="utf-8")
    return report


def test_the_page_has_the_four_configs() -> None:
    assert set(_configs()) == {"reaction_csv", "arm", "pose_only", "two_files"}


@pytest.fixture(scope="module")
def scene() -> ArmScene:
    return arm_scene()


@pytest.fixture(scope="module")
def reference(scene: ArmScene, tmp_path_factory: pytest.TempPathFactory) -> dict[str, object]:
    d = tmp_path_factory.mktemp("reference")
    return _analyze(base_csv(scene, d / "base.csv"), d / "out")


def _write(layout: str, scene: ArmScene, d: Path) -> Path:
    if layout == "reaction_csv":
        return write_reaction_csv(scene, d / "palpation.csv")
    if layout == "arm":
        return write_arm_bag(scene, d / "arm.bag", layout="arm", storage="ros1")
    if layout == "pose_only":
        return write_arm_bag(scene, d / "pose-only", layout="pose_only", storage="sqlite3")
    force, _pose = write_two_files(scene, d / "force.csv", d / "pose.csv")
    return force


@pytest.mark.parametrize("layout", ["reaction_csv", "arm", "pose_only", "two_files"])
def test_each_config_on_the_page_gives_the_base_frame_numbers(
    layout: str, scene: ArmScene, reference: dict[str, object], tmp_path: Path
) -> None:
    config = tmp_path / "config.toml"
    config.write_text(_configs()[layout], encoding="utf-8")
    got = _analyze(_write(layout, scene, tmp_path), tmp_path / "out", config)
    want_dets = [(d["t_detected_s"], d["t_change_s"]) for d in reference["detections"]]  # type: ignore[attr-defined]
    got_dets = [(d["t_detected_s"], d["t_change_s"]) for d in got["detections"]]  # type: ignore[attr-defined]
    np.testing.assert_allclose(np.array(got_dets), np.array(want_dets), rtol=1e-12)
    assert_same_segment_tables(str(got["_segments"]), str(reference["_segments"]), 1e-6)
    warnings = [n["message"] for n in got.get("warnings", [])]  # type: ignore[attr-defined]
    assert not [w for w in warnings if "looks reversed" in w or "neither tf" in w], warnings
