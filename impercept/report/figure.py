"""The paper's Fig. 4/5: stacked, time-aligned panels of position, force, K elements with grey
bands, and e on a log axis, with the detections and the segment letters."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from impercept.errors import OutputError
from impercept.report.units import element_unit

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

__all__ = ["DEFAULT_ELEMENTS", "FigureData", "draw_figure", "save_figure"]

DEFAULT_ELEMENTS = ("K_xx", "K_yy", "K_zz")
MAX_POINTS = 20_000
"""Samples drawn per curve at most (every n-th of those in the window)."""
MAX_LINES = 300
"""Boundaries and detections drawn across the panels when no more are in view; else as ticks."""
MAX_LETTERS = 60
"""Segments are lettered along the top when no more than this many are in view (use --from/--to)."""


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


def _thinned(sel: NDArray[np.bool_]) -> NDArray[np.bool_]:
    """Every n-th selected sample, so that at most MAX_POINTS are drawn (a screen shows no
    more, and matplotlib slows down)."""
    keep = np.flatnonzero(sel)
    if keep.size <= MAX_POINTS:
        return sel
    out = np.zeros_like(sel)
    out[keep[:: -(-keep.size // MAX_POINTS)]] = True
    return out


def _draw_events(axes: Sequence[Axes], data: FigureData, ts: NDArray[np.float64]) -> None:
    """Dotted lines at the on-line detections, solid at the segment boundaries, in view; as ticks
    along the panels' tops once they are too many to tell apart (thousands of lines in an
    hour's view would paint every panel black)."""
    detected = data.t_detected_s[(data.t_detected_s >= ts[0]) & (data.t_detected_s <= ts[-1])]
    starts = np.array([t0 for _, t0, _ in data.segments[1:]], dtype=np.float64)
    starts = starts[(starts >= ts[0]) & (starts <= ts[-1])]
    low = 0.0 if starts.size + detected.size <= MAX_LINES else 0.95
    for ax in axes:  # one collection per kind and panel, however many events
        trans = ax.get_xaxis_transform()
        ax.vlines(detected, low, 1.0, transform=trans, colors="black", lw=0.7, linestyles=":")
        ax.vlines(starts, low, 1.0, transform=trans, colors="black", lw=0.9)
        ax.set_xlim(ts[0], ts[-1])


def draw_figure(
    data: FigureData,
    *,
    elements: Sequence[str] = DEFAULT_ELEMENTS,
    size_in: tuple[float, float] = (10.0, 9.0),
    window_s: tuple[float, float] | None = None,
) -> Figure:
    """A matplotlib Figure (Agg, no display needed)."""
    from matplotlib.figure import Figure  # noqa: PLC0415 - only the report layer needs matplotlib

    t = data.time_s
    sel = _thinned(
        np.ones(t.shape, dtype=bool) if window_s is None else (t >= window_s[0]) & (t <= window_s[1])
    )
    if not sel.any():
        raise OutputError(
            f"time window {window_s} holds no samples (the log spans {t[0]:.3f} to {t[-1]:.3f} s)"
        )
    n_panels = 2 + len(elements) + 1
    ratios = [1.0, 1.0] + [1.0] * len(elements) + [0.8]
    fig = Figure(figsize=size_in, layout="constrained")
    axes = fig.subplots(n_panels, 1, sharex=True, gridspec_kw={"height_ratios": ratios})
    ts = t[sel]
    colors = ("tab:red", "tab:green", "tab:blue")
    for a, axis in enumerate("xyz"):
        axes[0].plot(
            ts,
            1e3 * (data.p_r_m[sel, a] - data.p_r_m[sel, a][0]),
            color=colors[a],
            lw=1.0,
            label=f"$p_{{r,{axis}}}$",
        )
        axes[1].plot(ts, data.f_N[sel, a], color=colors[a], lw=1.0, label=f"$f_{axis}$")
    axes[0].set_ylabel("position\n(from start) [mm]")
    axes[1].set_ylabel("force [N]")
    for ax in axes[:2]:  # a fixed corner: "best" searches every artist, slow on long logs
        ax.legend(loc="upper right", ncols=3, fontsize="small", framealpha=0.8)
    for ax, name in zip(axes[2:-1], elements, strict=True):
        value, band = data.elements[name]
        v, b = value[sel], band[sel]
        lo, hi = _limits(v, b, data.kv, name)
        ax.fill_between(ts, np.clip(v - b, lo, hi), np.clip(v + b, lo, hi), color="0.78", lw=0, label="band")
        ax.plot(ts, v, color="black", lw=1.0)
        ax.set_ylim(lo, hi)
        sub = name.split("_")[1]
        ax.set_ylabel(f"${name[0]}_{{{sub}}}$ [{element_unit(name)}]")
        if name.startswith("K_") and math.isfinite(data.kv):
            ax.axhline(data.kv, color="0.5", lw=0.6, ls="--")
            ax.axhline(0.0, color="0.5", lw=0.6)
    ax_e = axes[-1]
    e = data.e[sel]
    ax_e.semilogy(ts, np.where(e > 0, e, np.nan), color="black", lw=0.8)
    ax_e.axhline(1.0, color="tab:red", lw=0.8)
    ax_e.set_ylabel("$e_{k|\\kappa(k)}$")
    finite = e[np.isfinite(e) & (e > 0)]
    if finite.size:
        ax_e.set_ylim(
            max(1e-4, float(np.percentile(finite, 1)) / 3), max(10.0, float(np.percentile(finite, 99.5)) * 3)
        )
    ax_e.set_xlabel("time [s]")
    _draw_events(axes, data, ts)
    shown = [(lb, t0, t1) for lb, t0, t1 in data.segments if t1 >= ts[0] and t0 <= ts[-1]]
    for label, t0, t1 in shown if len(shown) <= MAX_LETTERS else ():
        mid = 0.5 * (max(t0, ts[0]) + min(t1, ts[-1]))
        if ts[0] <= mid <= ts[-1]:
            axes[0].annotate(
                label,
                (mid, 1.02),
                xycoords=("data", "axes fraction"),
                ha="center",
                va="bottom",
                fontweight="bold",
            )
    if data.title:
        fig.suptitle(data.title)
    return fig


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
        tmp.unlink(missing_ok=True)
        raise OutputError(f"{path}: cannot write the figure: {exc.strerror}") from None
    return path
