"""impedance.png drawn by a second process (report/figure_beside.py): the same bytes as the figure
drawn in this process, its errors raised here with nothing written, and a block left early
stops the process without a PNG."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from conftest import SAMPLE_LOG

from impercept.errors import OutputError
from impercept.pipeline import analyze_to_folder, small_pages
from impercept.report.figure import FigureData, draw_figure, save_figure
from impercept.report.figure_beside import FigureBeside


def _small_figure() -> FigureData:
    t = np.linspace(0.0, 2.0, 201)
    wave = np.sin(2 * np.pi * t)
    elements = {n: (300.0 + 50.0 * wave, np.full_like(t, 20.0)) for n in ("K_xx", "K_yy", "K_zz")}
    return FigureData(
        time_s=t, p_r_m=np.column_stack([wave, 2 * wave, t]) * 1e-3, f_N=np.column_stack([wave, -wave, t]),
        e=np.exp(wave), elements=elements, t_detected_s=np.array([0.7]),
        segments=[("A", 0.0, 0.5), ("B", 0.5, 1.2), ("C", 1.2, 2.0)], kv=700.0, title="small",
    )  # fmt: skip


def test_analyze_draws_the_same_png_beside_as_in_process(tmp_path: Path) -> None:
    """figure_beside_from=0: a log's figure comes from the second process, byte for byte the one
    drawn here from the same analysis."""
    log = tmp_path / "short.csv"  # the first 2.5 s: contacts, segments, detections, quickly
    log.write_text("".join(SAMPLE_LOG.read_text().splitlines(keepends=True)[:2501]))
    analysis, folder = analyze_to_folder(log, tmp_path / "out", figure_beside_from=0)
    assert len(analysis.segments) > 1 and len(analysis.result.detections) > 0
    here = save_figure(draw_figure(analysis.figure_data()), tmp_path / "here.png")
    assert (folder / "impedance.png").read_bytes() == here.read_bytes()
    assert sorted(p.name for p in folder.iterdir()) == sorted(
        ["estimates.csv", "segments.csv", "phases.csv", "report.json", "impedance.png"]
    )


def test_an_error_in_the_figure_process_is_raised_here(tmp_path: Path) -> None:
    """A PNG that cannot be written (its folder is a file): save_figure's OutputError, raised
    by wait() in this process; no partial file is left."""
    (tmp_path / "file").write_text("not a folder")
    path = tmp_path / "file" / "impedance.png"
    data = _small_figure()
    with FigureBeside(path) as beside, pytest.raises(OutputError, match="cannot write the figure"):
        beside.curves(data)
        beside.finish(data)
        beside.wait()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file"]


def test_leaving_early_stops_the_process_and_writes_nothing(tmp_path: Path) -> None:
    """Curves handed over, the block left before the marks (an error in the analysis): the
    process is stopped, no PNG appears."""
    path = tmp_path / "impedance.png"
    with pytest.raises(KeyboardInterrupt), FigureBeside(path) as beside:
        beside.curves(_small_figure())
        raise KeyboardInterrupt
    assert beside._proc.poll() is not None
    assert list(tmp_path.iterdir()) == []


def test_small_pages_turns_numpy_huge_page_advice_off_inside_and_back_after() -> None:
    """pipeline.small_pages (analyze_to_folder runs inside it): numpy's MADV_HUGEPAGE advice off
    in the block, as it was after it, also when the block raises."""
    advise = np._core.multiarray._set_madvise_hugepage
    original = advise(True)
    for before in (True, False):
        advise(before)
        with pytest.raises(RuntimeError), small_pages():
            assert advise(False) is False  # off inside (and left off)
            raise RuntimeError
        assert advise(before) is before
    advise(original)


def test_no_process_to_be_had_draws_the_figure_here(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Where the process cannot start (a process limit): FigureBeside.start gives None, its pipes
    closed, and analyze_to_folder draws the figure in this process: the PNG is still written."""
    from impercept.report import figure_beside  # noqa: PLC0415 - the module whose Popen fails

    def refuse(*_args: object, **_kwargs: object) -> None:
        raise BlockingIOError(11, "Resource temporarily unavailable")

    monkeypatch.setattr(figure_beside.subprocess, "Popen", refuse)
    fds = len(list(Path("/proc/self/fd").iterdir()))
    assert FigureBeside.start(tmp_path / "x.png") is None
    assert len(list(Path("/proc/self/fd").iterdir())) == fds
    log = tmp_path / "short.csv"
    log.write_text("".join(SAMPLE_LOG.read_text().splitlines(keepends=True)[:1501]))
    _, folder = analyze_to_folder(log, tmp_path / "out", figure_beside_from=0)
    assert (folder / "impedance.png").stat().st_size > 0
