"""impercept tune: labelled demonstrations in, a better config out."""

from __future__ import annotations

import tomllib
from pathlib import Path

import pytest
from click.testing import CliRunner

from impercept.cli.main import cli
from impercept.errors import InputError
from impercept.params import Params
from impercept.read import read_log
from impercept.simulate.mousepad_sponge import simulate_mousepad_sponge
from impercept.simulate.weighing_machine import simulate_weighing_machine
from impercept.tuning import evaluate, load_truth


@pytest.fixture(scope="module")
def labelled(tmp_path_factory: pytest.TempPathFactory) -> list[Path]:
    folder = tmp_path_factory.mktemp("labelled")
    logs = []
    for name, sim in (("wm", simulate_weighing_machine(3)), ("mp", simulate_mousepad_sponge(4))):
        path = folder / f"{name}.csv"
        sim.write(path)  # and <name>.truth.csv beside it
        logs.append(path)
    return logs


def test_tune_improves_a_bad_start_and_prints_a_config(labelled: list[Path], tmp_path: Path) -> None:
    bad = ["--param", "A=0.05", "--param", "TH=3"]
    out = CliRunner().invoke(cli, ["tune", *map(str, labelled), *bad, "-o", str(tmp_path / "tuned.toml")])
    assert out.exit_code == 0, out.output
    tuned = tomllib.loads((tmp_path / "tuned.toml").read_text())["params"]
    recordings = [read_log(p) for p in labelled]
    truths = [load_truth(p.with_name(p.stem + ".truth.csv")) for p in labelled]
    before = evaluate(recordings, truths, Params(A=0.05, TH=3.0))
    after = evaluate(recordings, truths, Params.from_mapping(tuned))
    assert after.f1 > before.f1 + 0.2, (before, after)
    assert after.f1 >= 0.9
    # the file is a config analyze takes
    res = CliRunner().invoke(
        cli,
        ["analyze", str(labelled[0]), "-o", str(tmp_path / "r"), "--config", str(tmp_path / "tuned.toml")],
    )
    assert res.exit_code == 0, res.output


def test_truth_files_are_checked(tmp_path: Path) -> None:
    bad = tmp_path / "t.csv"
    bad.write_text("when,what\n1.0,x\n")
    with pytest.raises(InputError, match="no column t_s"):
        load_truth(bad)
    bad.write_text("t_s,kind\n1.0,constraint\nsoon,constraint\n")
    with pytest.raises(InputError, match="line 3, column t_s: 'soon'"):
        load_truth(bad)
    good = tmp_path / "g.csv"
    good.write_text("t_s,kind\n1.5,constraint\n2.0,stick-slip\n")
    truth = load_truth(good)
    assert truth.changes_s == (1.5,) and truth.neutral_s == (2.0,)


def test_tune_needs_one_truth_per_log(labelled: list[Path]) -> None:
    out = CliRunner().invoke(cli, ["tune", *map(str, labelled), "--truth", str(labelled[0])])
    assert out.exit_code == 2 and "one per log" in out.output
