"""A small inline SVG strip chart of one log: force magnitude over time, its contact phases
shaded by kind, phase boundaries ticked along the top. A few kilobytes whatever the log's length."""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from typing import Any

__all__ = ["KIND_COLOURS", "MAX_POINTS", "strip_svg"]

KIND_COLOURS: Mapping[str, str] = {
    "rigid": "#e8a0a0",
    "soft": "#9fd49f",
    "mixed": "#f2c37a",
    "unknown": "#c8c8c8",
}
"""Fill of a contact phase's band by its kind (free motion is not shaded)."""
MAX_POINTS = 200
WIDTH = 240
HEIGHT = 40
BAR = 5
"""Height of the mixed-kind band above a mixed contact's soft and rigid pieces [px]."""


def _decimate(t: Sequence[float], f: Sequence[float], n: int) -> tuple[list[float], list[float]]:
    """At most about ``n`` points: the min and max of each of n/2 runs of consecutive points."""
    if len(t) <= n:
        return list(t), list(f)
    half = max(1, n // 2)
    step = len(t) / half
    ts: list[float] = []
    fs: list[float] = []
    for i in range(half):
        a, b = int(i * step), max(int(i * step) + 1, int((i + 1) * step))
        chunk = range(a, min(b, len(t)))
        lo = min(chunk, key=lambda k: f[k])
        hi = max(chunk, key=lambda k: f[k])
        for k in sorted({lo, hi}):
            ts.append(t[k])
            fs.append(f[k])
    return ts, fs


def _rect(x0: int, x1: int, y0: int, h: int, fill: str) -> str:
    return f'<rect x="{x0}" y="{y0}" width="{max(1, x1 - x0)}" height="{h}" fill="{fill}"/>'


def _bands(phases: Sequence[Mapping[str, Any]], x: Callable[[float], int], height: int) -> list[str]:
    """A band per contact phase; a mixed one with pieces: a thin band of its kind on top and
    each piece below in its own kind's colour."""
    out = []
    for p in phases:
        kind = str(p.get("kind", "free"))
        if kind == "free":
            continue
        xa, xb = x(float(p["t_start_s"])), x(float(p["t_end_s"]))
        fill = KIND_COLOURS.get(kind, KIND_COLOURS["unknown"])
        pieces = p.get("pieces") or []
        if kind != "mixed" or not pieces:
            out.append(_rect(xa, xb, 0, height, fill))
            continue
        out.append(_rect(xa, xb, 0, BAR, fill))
        for piece_kind, t_a, t_b in pieces:
            colour = KIND_COLOURS.get(str(piece_kind), KIND_COLOURS["unknown"])
            out.append(_rect(x(float(t_a)), x(float(t_b)), BAR, height - BAR, colour))
    return out


def strip_svg(
    time_s: Sequence[float],
    force_N: Sequence[float],
    phases: Sequence[Mapping[str, Any]],
    *,
    span_s: tuple[float, float] | None = None,
    width: int = WIDTH,
    height: int = HEIGHT,
) -> str:
    """``<svg>`` of |f| (time_s, force_N) over ``span_s`` (default: the points' own span),
    each contact phase ({"kind", "t_start_s", "t_end_s"}) a shaded band (a mixed one with its
    "pieces", [kind, t_start_s, t_end_s] each, shaded by their own kinds below a thin band of
    its kind), every phase start but the first a tick at the top. Coordinates in whole pixels
    of a width x height box."""
    t, f = _decimate(
        [float(x) for x in time_s],
        [float(x) if math.isfinite(float(x)) else 0.0 for x in force_N],
        MAX_POINTS,
    )
    t0, t1 = span_s if span_s is not None else ((t[0], t[-1]) if t else (0.0, 1.0))
    dt = (t1 - t0) or 1.0
    fmax = max([*f, 1e-9])

    def x(ts: float) -> int:
        return round(min(max((ts - t0) / dt, 0.0), 1.0) * width)

    def y(fs: float) -> int:
        return round(height - 1 - fs / fmax * (height - 6))

    parts = [
        f'<svg class="strip" width="{width}" height="{height}" viewBox="0 0 {width} {height}" '
        f'role="img" aria-label="force magnitude, max {fmax:.3g} N">',
        *_bands(phases, x, height),
    ]
    for p in list(phases)[1:]:
        xt = x(float(p["t_start_s"]))
        parts.append(f'<line x1="{xt}" y1="0" x2="{xt}" y2="6" stroke="#333"/>')
    points: list[str] = []
    for a, b in zip(t, f, strict=True):
        pt = f"{x(a)},{y(b)}"
        if not points or points[-1] != pt:
            points.append(pt)
    if points:
        parts.append(f'<polyline points="{" ".join(points)}" fill="none" stroke="#1f3b73" stroke-width="1"/>')
    parts.append("</svg>")
    return "".join(parts)
