"""The figure at every size from 6x4 to 16x12 inches: no two texts overlap (the renderer's own
boxes of every drawn text), nothing is cut off at the figure's edge, the key sits off the data,
the e panel keeps its decades with 10^0 among them, the title says the window; long windows
are drawn as min/max envelopes per pixel column, checked against a brute-force loop."""

from __future__ import annotations

import itertools
import string
from typing import Any

import numpy as np
import pytest
from conftest import SAMPLE_LOG
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import PolyCollection
from matplotlib.text import Text

from impercept.estimate.model import ELEMENT_NAMES
from impercept.pipeline import analyze_log
from impercept.report.envelope import column_envelope
from impercept.report.figure import FigureData, draw_figure

SIZES = [(6.0, 4.0), (8.0, 6.0), (10.0, 9.0), (16.0, 12.0), (16.0, 4.0), (6.0, 12.0)]


def long_data(seconds: float = 392.0, rate_hz: float = 1000.0, n_segments: int = 400) -> FigureData:
    """A long recording as the figure sees it: a 2 Hz force, stiffness drifting, many segments."""
    t = np.arange(int(seconds * rate_hz)) / rate_hz
    rng = np.random.default_rng(1)
    f = np.stack(
        [3 * np.sin(4 * np.pi * t), np.cos(0.1 * np.pi * t), -5 + 2 * np.sin(4 * np.pi * t + 1)], axis=1
    )
    p = np.stack(
        [0.01 * np.sin(0.2 * np.pi * t), 0.02 * np.sin(0.06 * np.pi * t), -0.01 * (t % 40 > 20)], axis=1
    )
    k = 300 + 200 * np.sin(2 * np.pi * t / 50)
    elements = {n: (k.copy(), np.full_like(t, 40.0)) for n in ELEMENT_NAMES}
    edges = [0.0, *np.sort(rng.uniform(0, seconds, n_segments - 1)), seconds]
    names = [string.ascii_uppercase[i % 26] + (str(i // 26) if i >= 26 else "") for i in range(n_segments)]
    segments = [(names[i], edges[i], edges[i + 1]) for i in range(n_segments)]
    return FigureData(
        time_s=t, p_r_m=p, f_N=f, e=np.exp(rng.normal(-2, 2, t.size)), elements=elements,
        t_detected_s=np.asarray(edges[1:-1]) + 0.05, segments=segments, kv=700.0, title="long.csv",
    )  # fmt: skip


@pytest.fixture(scope="module")
def sample_data() -> FigureData:
    return analyze_log(SAMPLE_LOG).figure_data()


def _drawn_texts(fig: Any) -> list[Text]:
    """Every text the renderer draws: titles, labels, the tick labels in view, the segment
    letters, the key's entries."""
    texts: list[Text] = []
    for ax in fig.axes:
        for axis in (ax.xaxis, ax.yaxis):
            lo, hi = sorted(axis.get_view_interval())
            tol = 1e-9 * max(abs(lo), abs(hi), 1.0)
            texts.extend(
                tick.label1
                for tick in axis.get_major_ticks()
                if lo - tol <= tick.get_loc() <= hi + tol and tick.label1.get_visible()
            )
        texts += [ax.xaxis.label, ax.yaxis.label, ax.title, *ax.texts]
    for legend in fig.legends:
        texts += legend.get_texts()
    texts += [t for t in fig.findobj(Text) if t.get_text() and t.get_text() == fig.get_suptitle()]
    return [t for t in texts if t.get_visible() and t.get_text().strip()]


def _check_layout(fig: Any, size: tuple[float, float]) -> None:
    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    renderer = canvas.get_renderer()
    width, height = size[0] * fig.dpi, size[1] * fig.dpi
    boxes = [(t.get_text(), t.get_window_extent(renderer).shrunk(0.98, 0.98)) for t in _drawn_texts(fig)]
    for text, box in boxes:
        assert box.x0 >= -1 and box.x1 <= width + 1 and box.y0 >= -1 and box.y1 <= height + 1, (
            size,
            text,
            box,
        )
    for (ta, a), (tb, b) in itertools.combinations(boxes, 2):
        assert not a.overlaps(b), f"{size}: {ta!r} {a} overlaps {tb!r} {b}"
    key = fig.legends[0].get_window_extent(renderer)
    for ax in fig.axes:
        assert not key.overlaps(ax.get_window_extent(renderer)), f"{size}: the key lies on a panel"
    e_axis = fig.axes[-1].yaxis
    lo, hi = e_axis.get_view_interval()
    decades = [
        t.get_loc() for t in e_axis.get_major_ticks() if lo <= t.get_loc() <= hi and t.label1.get_text()
    ]
    assert len(decades) >= 2 and 1.0 in decades, (size, decades)


@pytest.mark.parametrize("size", SIZES)
def test_sample_log_figure_has_no_overlapping_text(
    sample_data: FigureData, size: tuple[float, float]
) -> None:
    fig = draw_figure(sample_data, size_in=size)
    _check_layout(fig, size)
    assert fig.get_suptitle() == "weighing-machine.csv, 0 to 7.2 s"
    letters = [t.get_text() for t in fig.axes[0].texts]
    assert letters == ["A", "B", "C", "D", "E"]  # five segments always fit


@pytest.mark.parametrize("size", [(6.0, 4.0), (10.0, 9.0), (16.0, 12.0)])
def test_long_window_thins_letters_and_draws_envelopes(size: tuple[float, float]) -> None:
    data = long_data()
    fig = draw_figure(data, size_in=size, elements=("K_zz", "B_zz"))
    _check_layout(fig, size)
    columns = int(np.ceil(size[0] * fig.dpi))
    letters = [t.get_text() for t in fig.axes[0].texts]
    assert 3 <= len(letters) < 400  # thinned to what fits, and never none
    for ax in fig.axes:  # no curve drawn sample by sample: at most two vertices a column
        assert all(np.size(line.get_xdata()) <= 2 for line in ax.get_lines()), "a polyline over 392 s"
    force = [c for c in fig.axes[1].collections if isinstance(c, PolyCollection)]
    assert len(force) == 3  # f_x, f_y, f_z: one envelope each
    for coll in force:
        (path,) = coll.get_paths()
        assert path.vertices.shape[0] <= 2 * columns + 8


def test_zoomed_window_is_in_the_title(sample_data: FigureData) -> None:
    fig = draw_figure(sample_data, size_in=(8.0, 6.0), window_s=(2.5, 5.0), elements=("K_zz", "B_zz", "M_zz"))
    _check_layout(fig, (8.0, 6.0))
    assert fig.get_suptitle() == "weighing-machine.csv, 2.5 to 5 s"
    assert fig.axes[0].get_xlim() == (2.5, 5.0)
    assert [t.get_text() for t in fig.axes[0].texts] == ["B", "C", "D"]


def test_envelope_matches_a_brute_force_loop() -> None:
    rng = np.random.default_rng(3)
    t = np.sort(rng.uniform(0, 10, 5000))
    y = np.sin(4 * np.pi * t) + rng.normal(0, 0.1, t.size)
    y[100:180] = np.nan
    x, lo, hi = column_envelope(t, y, 1.0, 9.0, 37)
    width = 8.0 / 37
    want = []
    for c in range(37):
        a, b = 1.0 + c * width, 1.0 + (c + 1) * width
        inside = (t >= a) & ((t < b) if c < 36 else (t <= b))
        if inside.any():
            vals = y[inside][np.isfinite(y[inside])]
            want.append(
                (a + width / 2, vals.min() if vals.size else np.nan, vals.max() if vals.size else np.nan)
            )
    got = np.column_stack([x, lo, hi])
    np.testing.assert_allclose(got, np.array(want), rtol=0, atol=1e-12)
