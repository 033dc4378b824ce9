"""Contact phases shaded on a drawn figure (``impercept plot --phases``), kept apart from
figure.py: the figure is drawn as usual, then each panel gets a band per contact phase."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

from impercept.report.strip_svg import KIND_COLOURS

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["shade_phases"]


def shade_phases(fig: Figure, phases: Sequence[Mapping[str, Any]]) -> Figure:
    """Shade each contact phase ({"kind", "t_start_s", "t_end_s"}, as report.json lists them)
    on every time panel of ``fig``, behind the curves, coloured by kind (a mixed contact by the
    kinds of its "pieces"); a key in the title's corner. Returns ``fig``."""
    from matplotlib.patches import Patch  # noqa: PLC0415 - matplotlib only when drawing

    contact = [p for p in phases if p.get("kind", "free") != "free"]
    for ax in fig.axes:  # the panels share the time axis
        lo, hi = ax.get_xlim()
        for p in contact:
            spans = p.get("pieces") if p["kind"] == "mixed" and p.get("pieces") else None
            for kind, t0, t1 in spans or [(p["kind"], p["t_start_s"], p["t_end_s"])]:
                colour = KIND_COLOURS.get(str(kind), KIND_COLOURS["unknown"])
                ax.axvspan(float(t0), float(t1), color=colour, alpha=0.45, lw=0, zorder=0)
        ax.set_xlim(lo, hi)
    kinds = sorted(
        {str(k) for p in contact for k, _, _ in (p.get("pieces") or [(p["kind"], 0, 0)])} - {"free"}
    )
    if kinds:
        handles = [
            Patch(color=KIND_COLOURS.get(k, "#cccccc"), alpha=0.45, label=f"{k} contact") for k in kinds
        ]
        fig.legend(handles=handles, loc="upper right", ncol=len(handles), fontsize="small", frameon=False)
    return fig
