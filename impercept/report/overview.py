"""OUTDIR/index.html: every log of a results folder on one page, one row each.

A row: the log's name, a strip chart (force magnitude over time, contact phases shaded by kind,
phase boundaries ticked; strip_svg.py), status and warnings, counts, the first contact's kind
and k_env, and links to the log's figure, tables and report. Sortable (click a column's
header) and filterable (text box, status menu) by a few lines of inline JavaScript. One
self-contained file: no network, no external resources, usable from a file browser.

Rows come from each result folder's report.json (phases and force strip as analyze writes
them; older folders without phases show their counts only) and from summary.csv's failed
logs, which have no folder.
"""

from __future__ import annotations

import csv
import dataclasses
import html
import json
import math
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any
from urllib.parse import quote

from impercept.errors import OutputError
from impercept.notes import warnings_of
from impercept.report.atomic import atomic_write_text
from impercept.report.strip_svg import KIND_COLOURS, strip_svg

__all__ = ["INDEX_NAME", "LINKED_FILES", "OverviewRow", "overview_html", "overview_rows", "write_overview"]

INDEX_NAME = "index.html"
LINKED_FILES = (
    ("figure", "impedance.png"),
    ("segments", "segments.csv"),
    ("phases", "phases.csv"),
    ("estimates", "estimates.csv"),
    ("report", "report.json"),
)
"""(link text, file) of each result folder's files a row links to, where they exist."""


@dataclasses.dataclass(frozen=True)
class OverviewRow:
    """One log on the page."""

    name: str
    """The result folder, relative to OUTDIR ('/'-separated), or the log's name if it failed."""
    status: str
    error: str = ""
    warnings: tuple[str, ...] = ()
    source: str = ""
    samples: int | None = None
    duration_s: float | None = None
    segments: int | None = None
    detections: int | None = None
    contacts: int | None = None
    first_kind: str = ""
    first_k_env_N_per_m: float | None = None
    first_k_env_band_N_per_m: float | None = None
    strip: str = ""
    links: tuple[tuple[str, str], ...] = ()
    """(text, href relative to OUTDIR) of the files that exist."""


def _float(v: Any) -> float | None:
    if isinstance(v, int | float):
        return float(v)
    if v in ("inf", "Infinity"):
        return math.inf
    return None


def _row_from_report(outdir: Path, folder: Path, status: str) -> OverviewRow:
    rel = folder.relative_to(outdir).as_posix()
    try:
        doc = json.loads((folder / "report.json").read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        return OverviewRow(rel, "failed", error=f"{folder / 'report.json'}: unreadable ({exc})")
    counts = doc.get("counts", {})
    span = doc.get("time_span_s") or [0.0, 0.0]
    phases = [p for p in doc.get("phases", []) if isinstance(p, Mapping)]
    contacts = [p for p in phases if p.get("kind") != "free"]
    first = contacts[0] if contacts else {}
    warnings = [n.message for n in warnings_of(doc)]  # report.json "warnings" (impercept.notes)
    strip_data = doc.get("force_strip") or {}
    strip = ""
    if strip_data.get("time_s"):
        strip = strip_svg(strip_data["time_s"], strip_data["force_N"], phases, span_s=(span[0], span[1]))
    links = tuple(
        (text, f"{quote(rel)}/{quote(name)}") for text, name in LINKED_FILES if (folder / name).is_file()
    )
    return OverviewRow(
        name=rel,
        status=status,
        warnings=tuple(warnings),
        source=str(doc.get("source", "")),
        samples=counts.get("samples"),
        duration_s=float(span[1] - span[0]),
        segments=counts.get("segments"),
        detections=counts.get("detections"),
        contacts=len(contacts) if "phases" in doc else None,
        first_kind=str(first.get("kind", "")),
        first_k_env_N_per_m=_float(first.get("k_env_N_per_m")),
        first_k_env_band_N_per_m=_float(first.get("k_env_band_N_per_m")),
        strip=strip,
        links=links,
    )


def _summary_status(outdir: Path) -> dict[str, tuple[str, str, str]]:
    """log -> (status, error, source) from OUTDIR/summary.csv, where there is one."""
    path = outdir / "summary.csv"
    out: dict[str, tuple[str, str, str]] = {}
    if not path.is_file():
        return out
    with path.open(newline="", encoding="utf-8") as fh:
        for row in csv.DictReader(fh):
            out.setdefault(
                row.get("log", ""), (row.get("status", ""), row.get("error", ""), row.get("source", ""))
            )
    return out


def _result_folders(outdir: Path) -> list[Path]:
    """Folders under OUTDIR holding a report.json, skipping hidden ones (partial writes)."""
    found = []
    for report in sorted(outdir.rglob("report.json")):
        rel = report.parent.relative_to(outdir)
        if report.parent == outdir or any(part.startswith(".") for part in rel.parts):
            continue
        found.append(report.parent)
    return found


def overview_rows(outdir: Path) -> list[OverviewRow]:
    """Every result folder under OUTDIR, then summary.csv's failed logs, in name order."""
    status = _summary_status(outdir)
    rows = []
    seen = set()
    for folder in _result_folders(outdir):
        rel = folder.relative_to(outdir).as_posix()
        seen.add(rel)
        st = status.get(rel, ("ok", "", ""))[0] or "ok"
        rows.append(_row_from_report(outdir, folder, "ok" if st == "failed" else st))
    for name, (st, err, src) in status.items():
        if st == "failed" and name not in seen:
            rows.append(OverviewRow(name, "failed", error=err, source=src))
    return sorted(rows, key=lambda r: r.name)


def _cell(value: Any, text: str | None = None, cls: str = "") -> str:
    """A <td> whose data-v (sort key) is ``value`` and whose text is ``text`` (default: value)."""
    if value is None:
        v, shown = "", ""
    elif isinstance(value, float):
        v = "inf" if math.isinf(value) else repr(value)
        shown = "inf" if math.isinf(value) else f"{value:.4g}"
    else:
        v, shown = str(value), str(value)
    shown = shown if text is None else text
    attr = f' class="{cls}"' if cls else ""
    return f'<td{attr} data-v="{html.escape(v)}">{shown}</td>'


def _k_env(row: OverviewRow) -> str:
    k, band = row.first_k_env_N_per_m, row.first_k_env_band_N_per_m
    if k is None:
        return ""
    if math.isinf(k):
        return "rigid"
    return f"{k:.4g} &plusmn; {band:.2g}" if band is not None and math.isfinite(band) else f"{k:.4g}"


INLINE_STRIPS = 100
"""The first rows' strip charts are inline SVG in the page as written; further rows carry theirs
in a data-strip attribute that the page's script turns into the same inline SVG when the row
scrolls into view: an attribute is one string to the HTML parser, while a thousand SVG trees
of 200 points each cost the browser most of a second before the page shows."""


def _tr(row: OverviewRow, lazy: bool = False) -> str:
    warn = "; ".join(row.warnings)
    query = " ".join([row.name, row.status, row.first_kind, warn, row.error]).lower()
    links = " ".join(f'<a href="{html.escape(href)}">{text}</a>' for text, href in row.links)
    name_link = next((href for text, href in row.links if text == "report"), "")
    name = html.escape(row.name)
    name_html = f'<a href="{html.escape(name_link)}">{name}</a>' if name_link else name
    status_title = html.escape(row.error or warn)
    warn_html = f'<span title="{html.escape(warn)}">{html.escape(warn)}</span>' if warn else ""
    return "".join(
        [
            f'<tr data-q="{html.escape(query)}" data-status="{html.escape(row.status)}">',
            _cell(row.name, name_html, "name"),
            f'<td class="strip-cell" data-strip="{html.escape(row.strip)}"></td>'
            if lazy and row.strip
            else f'<td class="strip-cell">{row.strip}</td>',
            _cell(
                row.status,
                f'<span class="st {html.escape(row.status)}" title="{status_title}">'
                f"{html.escape(row.status)}</span>",
            ),
            _cell(len(row.warnings), warn_html, "warn"),
            _cell(row.duration_s),
            _cell(row.samples),
            _cell(row.segments),
            _cell(row.contacts),
            _cell(row.first_kind),
            _cell(row.first_k_env_N_per_m, _k_env(row)),
            f'<td class="links">{links}{html.escape(row.error)}</td>',
            "</tr>",
        ]
    )


HEADERS = (
    ("log", "text", 14),
    ("force |f| over time, contacts shaded", "", 250),
    ("status", "text", 5),
    ("warnings", "num", 14),
    ("duration [s]", "num", 6),
    ("samples", "num", 6),
    ("segments", "num", 6),
    ("contacts", "num", 6),
    ("first contact", "text", 7),
    ("first contact k_env [N/m]", "num", 9),
    ("files", "", 22),
)
"""(header, sort type ('' not sortable), width: in px above 100, else in em): fixed widths let
the browser lay every row out on its own (see ROW_STYLE), not from all of them."""


def _columns() -> str:
    """The columns' widths as a CSS grid template (the last column takes what is left)."""
    widths = [f"{w}{'px' if w > 100 else 'em'}" for _, _, w in HEADERS]
    widths[-1] = f"minmax({widths[-1]},1fr)"
    return " ".join(widths)


ROW_STYLE = (
    "#logs thead,#logs tbody{display:block}"
    f"#logs tr{{display:grid;grid-template-columns:{_columns()}}}"
    "#logs tbody tr{content-visibility:auto;contain-intrinsic-size:auto 45px}"
)
"""Each row a grid of the columns' fixed widths, rendered only near the screen: a table row
cannot skip its layout (CSS containment does not apply to table parts), so a thousand-row table
costs the browser its layout all at once before the page shows; rows laid out as grids with
``content-visibility: auto`` each skip theirs until scrolled to (the 1,000-row page's
DOMContentLoaded fell from about 750 to about 220 ms in tests/browser/check_overview.py's
timing). The elements stay a table's (tbody.rows, cells) for the script and for parsers."""

STYLE = """
body{font:13px system-ui,sans-serif;margin:1em;color:#222}
h1{font-size:1.3em;margin:.2em 0}
table{border-collapse:collapse;width:100%;min-width:1300px}
th,td{padding:2px 6px;border-bottom:1px solid #e4e4e4;text-align:left;vertical-align:middle}
th[data-type]{cursor:pointer;user-select:none;background:#f4f4f4}
th[data-type]:hover{background:#e8e8f4}
th.asc::after{content:" \\25B2"}th.desc::after{content:" \\25BC"}
td{overflow:hidden;text-overflow:ellipsis}
td.warn{font-size:11px;color:#8a5a00;white-space:nowrap}
td.strip-cell{padding:1px 4px;width:240px;height:40px}
.st{padding:0 4px;border-radius:3px}
.st.ok{background:#dff0d8}.st.skipped{background:#e8eef8}.st.failed{background:#f2dede}
.legend span{display:inline-block;padding:0 6px;margin-right:6px;border-radius:3px}
#controls{margin:.5em 0}
"""

SCRIPT = """
(function(){
var tbody=document.querySelector('#logs tbody');
var rows=Array.prototype.slice.call(tbody.rows);
var heads=document.querySelectorAll('#logs th');
function key(r,i,type){var v=r.cells[i].getAttribute('data-v');
 if(type==='num'){if(v===''||v===null)return Infinity;if(v==='inf')return 1e308;return parseFloat(v);}
 return (v||'').toLowerCase();}
function sortBy(i,dir){var type=heads[i].getAttribute('data-type');
 rows.sort(function(a,b){var x=key(a,i,type),y=key(b,i,type);return x<y?-dir:x>y?dir:0;});
 var frag=document.createDocumentFragment();rows.forEach(function(r){frag.appendChild(r);});
 tbody.appendChild(frag);
 for(var j=0;j<heads.length;j++){heads[j].classList.remove('asc','desc');}
 heads[i].classList.add(dir>0?'asc':'desc');}
for(var i=0;i<heads.length;i++){(function(i){if(!heads[i].getAttribute('data-type'))return;
 heads[i].addEventListener('click',function(){sortBy(i,heads[i].classList.contains('asc')?-1:1);});})(i);}
var q=document.getElementById('filter'),st=document.getElementById('status');
var shown=document.getElementById('shown');
function filter(){var s=q.value.toLowerCase().trim(),want=st.value,n=0;
 rows.forEach(function(r){var ok=(!s||r.getAttribute('data-q').indexOf(s)>=0)&&
  (!want||r.getAttribute('data-status')===want);r.style.display=ok?'':'none';if(ok)n++;});
 shown.textContent=n;}
q.addEventListener('input',filter);st.addEventListener('change',filter);
function draw(td){td.innerHTML=td.getAttribute('data-strip');td.removeAttribute('data-strip');}
var lazy=Array.prototype.slice.call(document.querySelectorAll('td[data-strip]'));
if('IntersectionObserver' in window){var io=new IntersectionObserver(function(es){es.forEach(function(e){
 if(e.isIntersecting){draw(e.target);io.unobserve(e.target);}});},{rootMargin:'600px'});
 lazy.forEach(function(td){io.observe(td);});}else{lazy.forEach(draw);}
window.imperceptOverview={sortBy:sortBy,filter:filter,rows:function(){return rows;}};
})();
"""


def overview_html(rows: Sequence[OverviewRow], title: str = "impercept results") -> str:
    """The whole page as one string."""
    statuses = sorted({r.status for r in rows})
    options = "".join(f'<option value="{html.escape(s)}">{html.escape(s)}</option>' for s in statuses)
    legend = "".join(
        f'<span style="background:{colour}">{kind}</span>' for kind, colour in KIND_COLOURS.items()
    )
    heads = "".join(
        f'<th data-type="{t}">{html.escape(h)}</th>' if t else f"<th>{html.escape(h)}</th>"
        for h, t, _ in HEADERS
    )
    body = "\n".join(_tr(r, i >= INLINE_STRIPS) for i, r in enumerate(rows))
    counts = {s: sum(r.status == s for r in rows) for s in statuses}
    tally = ", ".join(f"{n} {s}" for s, n in counts.items())
    return (
        '<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8">'
        f"<title>{html.escape(title)}</title><style>{STYLE}{ROW_STYLE}</style></head><body>\n"
        f"<h1>{html.escape(title)}</h1>\n"
        f"<p>{len(rows)} logs ({html.escape(tally)}). Contact phases shaded by kind: "
        f'<span class="legend">{legend}</span> ticks: phase boundaries. Click a column to sort.</p>\n'
        '<div id="controls"><input id="filter" type="search" size="40" '
        'placeholder="filter: name, status, kind, warning"> '
        '<select id="status"><option value="">any status</option>'
        f'{options}</select> <span id="shown">{len(rows)}</span> shown</div>\n'
        f'<table id="logs"><thead><tr>{heads}</tr></thead>'
        f"<tbody>\n{body}\n</tbody></table>\n"
        f"<script>{SCRIPT}</script>\n</body></html>\n"
    )


def write_overview(outdir: Path, rows: Iterable[OverviewRow] | None = None) -> Path:
    """Write OUTDIR/index.html whole (through a temporary file) from ``rows`` (default: what
    OUTDIR holds). Returns its path."""
    outdir = Path(outdir)
    if not outdir.is_dir():
        raise OutputError(f"{outdir}: not a results folder (no such directory); run impercept analyze first")
    listed = list(rows) if rows is not None else overview_rows(outdir)
    path = outdir / INDEX_NAME
    atomic_write_text(path, overview_html(listed, title=f"impercept results: {outdir.name}"))
    return path
