"""The paper's Fig. 4/5: stacked, time-aligned panels of position, force, K elements with grey
bands, and e on a log axis, with the detections and the segment letters.

Readable without the README and at any size from 6x4 to 16x12 inches: a key above the panels
(what the colours, the grey band, the dashed Kv line, the red e = 1 line, solid and dotted
lines mean), the time window in the title, text scaled to the figure, the segment letters
thinned to those that fit, and on long windows each curve as its min/max envelope per pixel
column instead of a polyline that paints a block."""

from __future__ import annotations

import contextlib
import dataclasses
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from impercept.errors import OutputError
from impercept.report.envelope import column_envelope
from impercept.report.units import element_unit

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

__all__ = ["DEFAULT_ELEMENTS", "Curves", "FigureData", "draw_curves", "draw_figure", "save_figure"]

DEFAULT_ELEMENTS = ("K_xx", "K_yy", "K_zz")
MAX_POINTS = 100_000
"""Samples per curve an analysis hands to the figure at most (every n-th); a window denser than
its pixel columns is drawn as a min/max envelope per column (report/envelope.py)."""
ENVELOPE_FROM = 10
"""A curve becomes its envelope where its window holds more than this many samples per column."""
LINE_SPACING_PX = 6
"""Boundaries and detections are drawn across the panels while they are at least this many pixels
apart on average; more, they become ticks along each panel's top (an hour's thousands of lines
would paint the panels black)."""
AXIS_COLORS = ("tab:red", "tab:green", "tab:blue")


@dataclasses.dataclass(frozen=True)
class FigureData:
    """What the figure shows, from an analysis in memory or a results folder on disk."""

    time_s: NDArray[np.float64]
    p_r_m: NDArray[np.float64]
    f_N: NDArray[np.float64]
    e: NDArray[np.float64]
    elements: Mapping[str, tuple[NDArray[np.float64], NDArray[np.float64]]]
    """Element name -> (value, band) per sample."""
    t_detected_s: NDArray[np.float64]
    """The paper's on-line detections k_c [s], drawn dotted."""
    segments: Sequence[tuple[str, float, float]]
    """(label, t_start_s, t_end_s) of each final segment; boundaries drawn solid."""
    kv: float
    title: str = ""


def _limits(
    value: NDArray[np.float64], band: NDArray[np.float64], kv: float, name: str
) -> tuple[float, float]:
    """y-range from the values (1st-99th percentile) widened by the typical band, so that one
    huge band does not flatten the rest; stiffness also shows 0 and Kv."""
    ok = np.isfinite(value)
    if not ok.any():
        return (-1.0, 1.0)
    lo, hi = np.percentile(value[ok], [1, 99])
    typ = float(np.nanmedian(band[ok])) if np.isfinite(band[ok]).any() else 0.0
    lo, hi = lo - typ, hi + typ
    if name.startswith("K_") and math.isfinite(kv):
        lo, hi = min(lo, -0.1 * kv), max(hi, 1.15 * kv) if name[2] == name[3] else hi
        lo, hi = max(lo, -1.5 * kv), min(hi, 2.0 * kv)
    pad = 0.05 * (hi - lo) if hi > lo else 1.0
    return float(lo - pad), float(hi + pad)


@dataclasses.dataclass(frozen=True)
class _Canvas:
    """The time window drawn and how many pixel columns it spans."""

    t: NDArray[np.float64]
    """Times of the samples in the window."""
    t0: float
    t1: float
    columns: int

    @property
    def dense(self) -> bool:
        return self.t.size > ENVELOPE_FROM * self.columns and self.t1 > self.t0

    def curve(
        self,
        ax: Axes,
        y: NDArray[np.float64],
        color: Any,
        *,
        lw: float = 1.0,
        clip: tuple[float, float] | None = None,
    ) -> None:
        """``y`` as a line, or where the window is dense as its min/max envelope per column
        (filled, with an edge so that a quiet stretch still shows as a line)."""
        if clip is not None:
            y = np.clip(y, *clip)
        if not self.dense:
            ax.plot(self.t, y, color=color, lw=lw)
            return
        x, lo, hi = column_envelope(self.t, y, self.t0, self.t1, self.columns)
        self.fill(ax, x, lo, hi, color=color, alpha=0.45, edge=True, lw=0.6 * lw)

    @staticmethod
    def fill(
        ax: Axes,
        x: NDArray[np.float64],
        lo: NDArray[np.float64],
        hi: NDArray[np.float64],
        *,
        color: Any,
        alpha: float = 1.0,
        edge: bool = False,
        lw: float = 0.0,
    ) -> None:
        from matplotlib.colors import to_rgba  # noqa: PLC0415

        ok = np.isfinite(lo) & np.isfinite(hi)
        ax.fill_between(
            x, np.where(ok, lo, 0.0), np.where(ok, hi, 0.0), where=ok, facecolor=to_rgba(color, alpha),
            edgecolor=to_rgba(color, 1.0) if edge else "none", lw=lw if edge else 0.0,
        )  # fmt: skip

    def band(
        self, ax: Axes, v: NDArray[np.float64], b: NDArray[np.float64], clip: tuple[float, float]
    ) -> None:
        """The grey band v - b .. v + b (its outer envelope per column where dense)."""
        lo, hi = np.clip(v - b, *clip), np.clip(v + b, *clip)
        if self.dense:
            x, lo, _ = column_envelope(self.t, lo, self.t0, self.t1, self.columns)
            _, _, hi = column_envelope(self.t, hi, self.t0, self.t1, self.columns)
            self.fill(ax, x, lo, hi, color="0.78")
        else:
            self.fill(ax, self.t, lo, hi, color="0.78")


def _font_size(size_in: tuple[float, float], n_panels: int) -> float:
    """Text shrinks with the figure (10 pt at the default 10x9 in), down to 6 pt."""
    w, h = size_in
    return float(np.clip(min(w / 10.0, h / (1.5 * n_panels)) * 10.0, 6.0, 10.0))


def _log_ticks(ax: Axes, lo: float, hi: float, most: int) -> None:
    """Decades on e's log axis, always including 10^0 (the threshold), at most ``most``."""
    from matplotlib.ticker import FixedLocator, LogFormatterSciNotation, NullLocator  # noqa: PLC0415

    d0, d1 = math.ceil(math.log10(lo)), math.floor(math.log10(hi))
    step = max(1, math.ceil((d1 - d0 + 1) / max(2, most)))
    ax.yaxis.set_major_locator(FixedLocator([10.0**d for d in range(d0, d1 + 1) if d % step == 0]))
    ax.yaxis.set_major_formatter(LogFormatterSciNotation())
    ax.yaxis.set_minor_locator(NullLocator())


def _draw_events(axes: Sequence[Axes], data: FigureData, canvas: _Canvas) -> None:
    """Dotted lines at the on-line detections, solid at the segment boundaries, in view; as ticks
    along the panels' tops once they are closer than LINE_SPACING_PX on average."""
    t0, t1 = canvas.t0, canvas.t1
    detected = data.t_detected_s[(data.t_detected_s >= t0) & (data.t_detected_s <= t1)]
    starts = np.array([s for _, s, _ in data.segments[1:]], dtype=np.float64)
    starts = starts[(starts >= t0) & (starts <= t1)]
    many = (starts.size + detected.size) * LINE_SPACING_PX > canvas.columns
    low, lw = (0.9, 0.5) if many else (0.0, 0.9)
    for ax in axes:  # one collection per kind and panel, however many events
        _vlines(ax, detected, low, lw=0.8 * lw, linestyles=":")
        _vlines(ax, starts, low, lw=lw, linestyles="solid")
        ax.set_xlim(t0, t1)


def _vlines(ax: Axes, x: NDArray[np.float64], low: float, *, lw: float, linestyles: str) -> None:
    """What ``ax.vlines(x, low, 1.0, transform=ax.get_xaxis_transform(), colors="black", ...)``
    adds, from a plain array: the same paths (vlines builds them from a masked array, a few
    microseconds each, and then takes the data limits path by path)."""
    from matplotlib.collections import LineCollection  # noqa: PLC0415

    verts = np.empty((x.size, 2, 2))
    verts[:, :, 0] = x[:, None]
    verts[:, 0, 1], verts[:, 1, 1] = low, 1.0
    lines = LineCollection(verts, colors="black", linestyles=linestyles)  # type: ignore[arg-type]
    ax.add_collection(lines, autolim=False)
    lines.set(transform=_x_data_y_axes(ax), linewidth=lw)
    if x.size:  # x in data, y in axes units: only the x data limits grow (as vlines does)
        ax.update_datalim([(float(x.min()), 0.0), (float(x.max()), 1.0)], updatex=True, updatey=False)
        ax._request_autoscale_view()  # type: ignore[attr-defined]


def _x_data_y_axes(ax: Axes) -> Any:
    """``ax.get_xaxis_transform()`` (x in data, y in axes units) as an affine transform where
    the x axis is linear: on e's log panel the blended transform is not affine (its y scale is
    not), so each of thousands of lines would be transformed path by path; the x data
    -> pixels map is the same matrix (transData's affine part: transLimits then transAxes)."""
    from matplotlib.transforms import blended_transform_factory  # noqa: PLC0415

    if ax.get_xscale() != "linear":
        return ax.get_xaxis_transform()
    return blended_transform_factory(ax.transLimits + ax.transAxes, ax.transAxes)


def _letters(fig: Figure, ax: Axes, data: FigureData, canvas: _Canvas, size: float) -> None:
    """The segments' letters along the top of the first panel, thinned to those that fit: a
    letter is dropped where its box would touch the last one kept (after a layout pass)."""
    shown = [(lb, s0, s1) for lb, s0, s1 in data.segments if s1 >= canvas.t0 and s0 <= canvas.t1]
    mids = [(lb, 0.5 * (max(s0, canvas.t0) + min(s1, canvas.t1))) for lb, s0, s1 in shown]
    step = max(1, -(-len(mids) // max(1, canvas.columns // 10)))  # never more than could fit
    texts = [
        ax.annotate(lb, (mid, 1.0), xycoords=("data", "axes fraction"), xytext=(0, 2),
                    textcoords="offset points", ha="center", va="bottom", fontweight="bold", fontsize=size)
        for lb, mid in mids[::step]
    ]  # fmt: skip
    if not texts:
        return
    from matplotlib.backends.backend_agg import FigureCanvasAgg  # noqa: PLC0415

    renderer = FigureCanvasAgg(fig).get_renderer()  # type: ignore[no-untyped-call]
    engine = fig.get_layout_engine()
    if engine is None:
        fig.draw_without_rendering()
    else:  # where the panels go is all the letters' boxes need: the layout, not a whole draw
        engine.execute(fig)
    right = -math.inf
    gap = 0.4 * size * fig.dpi / 72.0
    for text in texts:
        box = text.get_window_extent(renderer)
        if box.x0 < right + gap:
            text.remove()
        else:
            right = box.x1


def _key(fig: Figure, size_in: tuple[float, float], fs: float) -> None:
    """What the lines, colours and the band mean, below the panels (never on the data)."""
    from matplotlib.lines import Line2D  # noqa: PLC0415
    from matplotlib.patches import Patch  # noqa: PLC0415

    key = [
        Line2D([], [], color=AXIS_COLORS[0], label="x"),
        Line2D([], [], color=AXIS_COLORS[1], label="y"),
        Line2D([], [], color=AXIS_COLORS[2], label="z"),
        Line2D([], [], color="black", label="estimate"),
        Patch(color="0.78", label="band"),
        Line2D([], [], color="0.45", ls="--", lw=0.7, label="$K_v$"),
        Line2D([], [], color="tab:red", lw=0.9, label="e = 1"),
        Line2D([], [], color="black", lw=0.9, label="boundary"),
        Line2D([], [], color="black", lw=0.8, ls=":", label="on-line detection"),
    ]
    most = int(np.clip(size_in[0] * 72.0 / (7.5 * fs), 3, len(key)))
    ncols = -(-len(key) // -(-len(key) // most))  # as few rows as fit, filled evenly
    fig.legend(handles=key, loc="outside lower center", ncols=ncols, fontsize=0.9 * fs, frameon=False,
               handlelength=1.6, columnspacing=1.2)  # fmt: skip


def _e_panel(ax_e: Axes, canvas: _Canvas, e: NDArray[np.float64], nbins: int) -> None:
    """e on a log axis with its threshold 1 in red; decades as ticks, 10^0 always among them."""
    ax_e.set_yscale("log")
    canvas.curve(ax_e, np.where(e > 0, e, np.nan), "black", lw=0.8)
    ax_e.axhline(1.0, color="tab:red", lw=0.9)
    finite = e[np.isfinite(e) & (e > 0)]
    e_lo, e_hi = 1e-4, 1e2
    if finite.size:
        e_lo = max(1e-4, float(np.percentile(finite, 1)) / 3)
        e_hi = max(10.0, float(np.percentile(finite, 99.5)) * 3)
    ax_e.set_ylim(e_lo, e_hi)
    _log_ticks(ax_e, e_lo, e_hi, nbins)


def draw_figure(
    data: FigureData,
    *,
    elements: Sequence[str] = DEFAULT_ELEMENTS,
    size_in: tuple[float, float] = (10.0, 9.0),
    window_s: tuple[float, float] | None = None,
    dpi: float = 120.0,
) -> Figure:
    """A matplotlib Figure (Agg, no display needed) of ``size_in`` inches at ``dpi``: position,
    force, the elements with their bands and e, time-aligned; the key above the panels."""
    return draw_curves(data, elements=elements, size_in=size_in, window_s=window_s, dpi=dpi).finish(data)


@dataclasses.dataclass(frozen=True)
class Curves:
    """A figure with its curves drawn (``draw_curves``), waiting for the segments: ``finish``
    adds the boundaries, detections, key, title and letters. Curves first and marks later give
    the figure ``draw_figure`` draws, artist for artist (an analysis draws its curves while it
    segments)."""

    fig: Figure
    axes: Sequence[Axes]
    canvas: _Canvas
    size_in: tuple[float, float]
    fs: float

    def finish(self, data: FigureData) -> Figure:
        """The figure with ``data``'s detections and segments (its curves are not looked at)."""
        fig, axes, canvas, fs = self.fig, self.axes, self.canvas, self.fs
        _draw_events(axes, data, canvas)
        _key(fig, self.size_in, fs)
        window = f"{canvas.t0:.6g} to {canvas.t1:.6g} s"
        fig.suptitle(f"{data.title}, {window}" if data.title else window, fontsize=1.1 * fs)
        _letters(fig, axes[0], data, canvas, 0.9 * fs)
        return fig


def draw_curves(
    data: FigureData,
    *,
    elements: Sequence[str] = DEFAULT_ELEMENTS,
    size_in: tuple[float, float] = (10.0, 9.0),
    window_s: tuple[float, float] | None = None,
    dpi: float = 120.0,
) -> Curves:
    """The first part of ``draw_figure``: the panels and their curves, from ``data``'s samples
    only (its detections and segments are not looked at)."""
    from matplotlib.figure import Figure  # noqa: PLC0415 - only the report layer needs matplotlib
    from matplotlib.layout_engine import ConstrainedLayoutEngine  # noqa: PLC0415
    from matplotlib.ticker import MaxNLocator  # noqa: PLC0415

    t = data.time_s
    sel = np.ones(t.shape, dtype=bool) if window_s is None else (t >= window_s[0]) & (t <= window_s[1])
    if not sel.any():
        raise OutputError(
            f"time window {window_s} holds no samples (the log spans {t[0]:.3f} to {t[-1]:.3f} s)"
        )
    ts = t[sel]
    # the window asked for, within the log (a zoom shows its own round numbers, not its samples')
    t0, t1 = (
        (float(ts[0]), float(ts[-1]))
        if window_s is None
        else (max(window_s[0], t[0]), min(window_s[1], t[-1]))
    )
    canvas = _Canvas(ts, float(t0), float(t1), max(1, math.ceil(size_in[0] * dpi)))
    n_panels = 2 + len(elements) + 1
    fs = _font_size(size_in, n_panels)
    panel_in = size_in[1] / (n_panels + 1.5)
    nbins = int(np.clip(panel_in * 72.0 / (2.2 * fs), 2, 6))
    ratios = [1.0, 1.0] + [1.0] * len(elements) + [0.8]
    fig = Figure(figsize=size_in, dpi=dpi, layout=ConstrainedLayoutEngine(h_pad=0.02, w_pad=0.02, hspace=0.0))
    axes = fig.subplots(n_panels, 1, sharex=True, gridspec_kw={"height_ratios": ratios})
    for a in range(3):
        canvas.curve(axes[0], 1e3 * (data.p_r_m[sel, a] - data.p_r_m[sel, a][0]), AXIS_COLORS[a])
        canvas.curve(axes[1], data.f_N[sel, a], AXIS_COLORS[a])
    labels = ["$p_r$ [mm]\nfrom start", "$f$ [N]"]
    for ax, name in zip(axes[2:-1], elements, strict=True):
        value, band = data.elements[name]
        v, b = value[sel], band[sel]
        lo, hi = _limits(v, b, data.kv, name)
        canvas.band(ax, v, b, (lo, hi))
        canvas.curve(ax, v, "black", clip=(lo, hi))
        ax.set_ylim(lo, hi)
        labels.append(f"${name[0]}_{{{name.split('_')[1]}}}$\n[{element_unit(name)}]")
        if name.startswith("K_") and math.isfinite(data.kv):
            ax.axhline(data.kv, color="0.45", lw=0.7, ls="--")
            ax.axhline(0.0, color="0.6", lw=0.5)
    ax_e = axes[-1]
    _e_panel(ax_e, canvas, data.e[sel], nbins)
    labels.append("$e_{k|\\kappa(k)}$")
    ax_e.set_xlabel("time [s]", fontsize=fs)
    for ax, label in zip(axes, labels, strict=True):
        ax.set_ylabel(label, rotation=0, ha="right", va="center", fontsize=fs)
        ax.tick_params(labelsize=0.9 * fs, length=3)
        if ax is not ax_e:
            ax.yaxis.set_major_locator(MaxNLocator(nbins=nbins, min_n_ticks=2))
    ax_e.xaxis.set_major_locator(MaxNLocator(nbins=max(3, int(size_in[0] * 72.0 / (5.0 * fs)))))
    fig.align_ylabels(axes)
    return Curves(fig, axes, canvas, size_in, fs)


def save_figure(fig: Figure, path: Path, *, dpi: int = 120) -> Path:
    """Write the figure as PNG, PDF or SVG (by the suffix), whole or not at all."""
    suffix = path.suffix.lower()
    if suffix not in {".png", ".pdf", ".svg"}:
        raise OutputError(
            f"{path}: the figure is written as .png, .pdf or .svg, not {suffix or 'no suffix'!r}"
        )
    tmp = path.with_name(f".{path.name}.partial{suffix}")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(tmp, dpi=dpi, format=suffix[1:])
        tmp.replace(path)
    except OSError as exc:
        with contextlib.suppress(OSError):  # where nothing could be written, nothing is left
            tmp.unlink(missing_ok=True)
        raise OutputError(f"{path}: cannot write the figure: {exc.strerror}") from None
    return path
