"""Reading CSV logs onto a uniform grid; real demonstrations from other projects."""

from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np
import pytest

from impercept.errors import InputError
from impercept.pipeline import analyze_log
from impercept.read import Streams, read_log, resample_uniform


def _streams(t: np.ndarray) -> Streams:
    p = np.column_stack([np.sin(t), np.cos(t), t])
    f = np.column_stack([t, 2 * t, -t])
    return Streams(Path("x.csv"), t, p, f, np.arange(2, len(t) + 2))


def test_uniform_log_is_used_as_it_is() -> None:
    t = np.arange(100) * 0.002
    rec = resample_uniform(_streams(t))
    assert rec.time_s is t or np.array_equal(rec.time_s, t)
    assert rec.period_s == pytest.approx(0.002)
    assert rec.details["resampling"]["method"] == "none (uniform)"


def test_jitter_up_to_the_tolerance_is_uniform_beyond_it_resampled() -> None:
    """0.1% of the mean period (records.UNIFORM_RTOL) is where a log stops being uniform."""
    base = np.arange(2000) * 0.001
    for frac, uniform in ((0.0009, True), (0.0011, False)):
        t = base.copy()
        t[1::2] += frac * 0.001  # every other interval frac longer, the next frac shorter
        t[-1] = base[-1]  # so the mean period stays 1 ms
        rec = resample_uniform(_streams(t))
        dt = np.diff(t)
        assert rec.details["resampling"]["max_jitter_s"] == float(np.max(np.abs(dt - (t[-1] - t[0]) / 1999)))
        assert (rec.details["resampling"]["method"] == "none (uniform)") == uniform
        assert (rec.time_s is t) == uniform


def test_jittered_log_is_interpolated_onto_the_median_period() -> None:
    rng = np.random.default_rng(0)
    t = np.cumsum(np.full(500, 0.01) + rng.uniform(-0.002, 0.002, 500))
    rec = resample_uniform(_streams(t))
    assert rec.period_s == pytest.approx(float(np.median(np.diff(t))))
    assert np.allclose(np.diff(rec.time_s), rec.period_s)
    assert rec.time_s[-1] <= t[-1] + 1e-12
    # linear signals are reproduced exactly by linear interpolation
    np.testing.assert_allclose(rec.f_N[:, 1], 2 * rec.time_s, rtol=1e-12)
    assert rec.details["resampling"]["output_samples"] == len(rec.time_s)


def test_gap_is_refused_not_bridged() -> None:
    t = np.concatenate([np.arange(50) * 0.001, 0.2 + np.arange(50) * 0.001])
    with pytest.raises(InputError, match=r"gap of 0\.151 s .* line 51 .* line 52"):
        resample_uniform(_streams(t))


REAL_DEMOS = [f"wiping-rim-{i}.csv" for i in range(1, 7)] + ["wiping-fender-1.csv", "wiping-fender-3.csv"]


def test_flat_lined_force_sensor_is_a_fault_not_a_result(shared_data: Path) -> None:
    """wiping-fender-2's force never changes: refused, saying why."""
    with pytest.raises(InputError, match=r"the force never changes .* flat-lined"):
        read_log(shared_data / "real-demos" / "wiping-fender-2.csv")


def test_long_repeated_force_is_warned_about(shared_data: Path) -> None:
    rec = read_log(shared_data / "real-demos" / "wiping-fender-1.csv")
    (warning,) = map(str, rec.details["warnings"])
    assert "repeats exactly for 5.06 s from t = 8.244 s" in warning
    # and it is stuck most of the time: live only in short bursts between long stretches
    same = np.all(rec.f_N[1:] == rec.f_N[:-1], axis=1)
    assert same.mean() > 0.9
    assert "in 14 stretches of 0.25 s or more, 96% of the log in all" in warning


def test_a_sensor_that_only_updates_now_and_then_is_warned_about(shared_data: Path) -> None:
    """wiping-rim-5: no stretch reaches 2 s, but the force is held over 90% of the log."""
    rec = read_log(shared_data / "real-demos" / "wiping-rim-5.csv")
    (warning,) = map(str, rec.details["warnings"])
    assert "only updating now and then" in warning and "91% of the log" in warning


def test_a_live_sensor_is_not_warned_about(shared_data: Path) -> None:
    rec = read_log(shared_data / "real-demos" / "wiping-rim-2.csv")
    assert not rec.details.get("warnings")


@pytest.mark.parametrize("name", REAL_DEMOS)
def test_real_demonstration_analyses_with_no_config(shared_data: Path, name: str) -> None:
    """Kinesthetic wiping demonstrations (about 100 Hz, jittered clock): read, resampled, estimated."""
    path = shared_data / "real-demos" / name
    rec = read_log(path)
    assert 0.008 < rec.period_s < 0.014
    analysis = analyze_log(path)
    res = analysis.result
    assert res.valid.mean() > 0.85
    # in contact the tool pushes down: the largest |f_z| falls in a valid, finite estimate
    k = int(np.argmax(np.abs(res.f_N[:, 2])))
    assert np.abs(res.f_N[k, 2]) > 5.0
    # the final segments tile the log, one per boundary the refinement kept of its candidates
    segs = analysis.segments
    assert segs[0].k_start == 0 and segs[-1].k_end == res.n_samples - 1
    assert all(a.k_end == b.k_start for a, b in itertools.pairwise(segs))
    assert analysis.refinement is not None
    assert 1 <= len(segs) <= analysis.refinement.candidates.size + 1


def test_other_csv_layouts_through_the_config(tmp_path: Path) -> None:
    """Semicolons, a preamble, their own column names, ms, mm and a flipped force sign."""
    from conftest import SAMPLE_LOG  # noqa: PLC0415

    ref = read_log(SAMPLE_LOG)
    other = tmp_path / "lab.csv"
    with other.open("w") as fh:
        fh.write("# exported by the lab's logger\n# units: ms, mm, N\n")
        fh.write("stamp;X;Y;Z;Fx;Fy;Fz;extra\n")
        for t, p, f in zip(ref.time_s.tolist(), ref.p_r_m.tolist(), ref.f_N.tolist(), strict=True):
            row = [t * 1e3, p[0] * 1e3, p[1] * 1e3, p[2] * 1e3, f[0], f[1], -f[2]]
            fh.write(";".join(map(repr, row)) + ";x\n")
    names = {"time_s": "stamp", "x_m": "X", "y_m": "Y", "z_m": "Z", "fx_N": "Fx", "fy_N": "Fy", "fz_N": "Fz"}
    units = {"time": "ms", "position": "mm"}
    cfg = {
        "csv": {"delimiter": ";", "header_line": 3, "units": units, "columns": names, "scale": {"fz_N": -1}}
    }
    rec = read_log(other, cfg)
    np.testing.assert_allclose(rec.p_r_m, ref.p_r_m, rtol=1e-15)
    np.testing.assert_array_equal(rec.f_N, ref.f_N)
    assert rec.period_s == pytest.approx(ref.period_s, rel=1e-12)
    bad = {"csv": {"units": {"position": "inch"}}}
    from impercept.errors import ParameterError  # noqa: PLC0415

    with pytest.raises(ParameterError, match="position = 'inch'"):
        read_log(other, bad)
