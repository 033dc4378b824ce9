"""A small inline SVG strip chart of one log: force magnitude over time, its contact phases
shaded by kind, phase boundaries ticked along the top. A few kilobytes whatever the log's length."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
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
    each contact phase ({"kind", "t_start_s", "t_end_s"}) a shaded band, every phase start but
    the first a tick at the top. Coordinates in whole pixels of a width x height box."""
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
        f'role="img" aria-label="force magnitude, max {fmax:.3g} N">'
    ]
    for p in phases:
        kind = str(p.get("kind", "free"))
        if kind == "free":
            continue
        xa, xb = x(float(p["t_start_s"])), x(float(p["t_end_s"]))
        fill = KIND_COLOURS.get(kind, "#ccc")
        parts.append(f'<rect x="{xa}" y="0" width="{max(1, xb - xa)}" height="{height}" fill="{fill}"/>')
    for p in list(phases)[1:]:
        xt = x(float(p["t_start_s"]))
        parts.append(f'<line x1="{xt}" y1="0" x2="{xt}" y2="6" stroke="#333"/>')
    if t:
        pts_list: list[str] = []
        for a, b in zip(t, f, strict=True):
            pt = f"{x(a)},{y(b)}"
            if not pts_list or pts_list[-1] != pt:
                pts_list.append(pt)
        pts = " ".join(pts_list)
        parts.append(f'<polyline points="{pts}" fill="none" stroke="#1f3b73" stroke-width="1"/>')
    parts.append("</svg>")
    return "".join(parts)
