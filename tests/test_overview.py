"""OUTDIR/index.html (impercept/report/overview.py), parsed: every log present, every link
resolves, nothing fetched from elsewhere. The real browser check is tests/browser/ (make test-browser)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from html import escape
from html.parser import HTMLParser
from pathlib import Path
from urllib.parse import unquote, urlparse

import numpy as np
from conftest import ROOT

from impercept.report.overview import OverviewRow, overview_html, write_overview
from impercept.report.strip_svg import MAX_POINTS, strip_svg

CLI = [sys.executable, "-m", "impercept.cli"]


def run(*args: str | Path) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.run(
        [*CLI, *map(str, args)], cwd=ROOT, capture_output=True, text=True, check=False, env=env
    )


class Page(HTMLParser):
    """Rows (their first cell's data-v), every URL-bearing attribute, tags seen, the SVG points."""

    def __init__(self) -> None:
        super().__init__()
        self.rows: list[str] = []
        self.urls: list[tuple[str, str, str]] = []  # (tag, attribute, value)
        self.tags: set[str] = set()
        self.polylines: list[str] = []
        self._in_body = False
        self._row_open = False
        self.styles: list[str] = []
        self._in_style = False

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        a = dict(attrs)
        self.tags.add(tag)
        if tag == "tbody":
            self._in_body = True
        if tag == "tr" and self._in_body:
            self._row_open = True
        if tag == "td" and self._row_open:
            self.rows.append(a.get("data-v") or "")
            self._row_open = False
        for name in ("href", "src", "action", "srcset", "xlink:href", "data"):
            if a.get(name):
                self.urls.append((tag, name, str(a[name])))
        if tag == "polyline":
            self.polylines.append(a.get("points") or "")
        self._in_style = tag == "style"

    def handle_endtag(self, tag: str) -> None:
        if tag == "tbody":
            self._in_body = False
        if tag == "style":
            self._in_style = False

    def handle_data(self, data: str) -> None:
        if self._in_style:
            self.styles.append(data)


def parse(path: Path) -> Page:
    page = Page()
    page.feed(path.read_text(encoding="utf-8"))
    return page


def check_self_contained(page: Page, base: Path) -> None:
    assert "link" not in page.tags and "iframe" not in page.tags and "img" not in page.tags
    for tag, attr, value in page.urls:
        url = urlparse(value)
        assert not url.scheme and not url.netloc, (tag, attr, value)  # no http(s), file, data, //host
        target = base / unquote(url.path)
        assert target.is_file(), (tag, attr, value)
    css = "".join(page.styles)
    assert "url(" not in css and "@import" not in css


def test_batch_writes_an_index_with_every_log_and_links_that_resolve(tmp_path: Path) -> None:
    logs = tmp_path / "logs"
    (logs / "session b").mkdir(parents=True)
    for name in ("weighing-machine.csv", "mousepad-sponge.csv"):
        (logs / name).write_bytes((ROOT / "sample_logs" / name).read_bytes())
    (logs / "session b" / "wm copy.csv").write_bytes(
        (ROOT / "sample_logs" / "weighing-machine.csv").read_bytes()
    )
    (logs / "broken.csv").write_text("time_s,x_m\n0,1\n")
    out = tmp_path / "out"
    done = run("analyze", logs, "-o", out, "--no-figure")
    assert done.returncode == 1  # the broken log failed, the others were written
    index = out / "index.html"
    page = parse(index)
    folders = sorted(p.parent.relative_to(out).as_posix() for p in out.rglob("report.json"))
    assert len(folders) == 3
    assert sorted(page.rows) == sorted([*folders, "broken"])
    check_self_contained(page, out)
    hrefs = {v for _, a, v in page.urls if a == "href"}
    for folder in folders:  # each row links to its tables and its report (no figure: --no-figure)
        for name in ("segments.csv", "phases.csv", "estimates.csv", "report.json"):
            assert any(unquote(h) == f"{folder}/{name}" for h in hrefs), (folder, name)
    text = index.read_text()
    assert "mixed" in text and "failed" in text
    # impercept report rebuilds the same page from the folder alone
    before = index.read_text()
    index.unlink()
    again = run("report", out)
    assert again.returncode == 0, again.stderr
    assert index.read_text() == before


def test_report_of_a_folder_without_results_is_one_line_exit_1(tmp_path: Path) -> None:
    for target in (tmp_path / "missing", tmp_path):
        done = run("report", target)
        assert done.returncode == 1
        assert (
            done.stderr.count("\n") == 1
            and "impercept: error:" in done.stderr
            and "Traceback" not in done.stderr
        )
    assert not (tmp_path / "index.html").exists()


def _synthetic_rows(n: int) -> list[OverviewRow]:
    rng = np.random.default_rng(0)
    rows = []
    for i in range(n):
        t = np.linspace(0, 8, 200)
        f = np.clip(np.sin(t) * 5 + rng.normal(0, 0.1, 200), 0, None)
        phases = [{"kind": "free", "t_start_s": 0.0, "t_end_s": 1.0},
                  {"kind": ("soft", "rigid", "mixed")[i % 3], "t_start_s": 1.0, "t_end_s": 3.0},
                  {"kind": "free", "t_start_s": 3.0, "t_end_s": 8.0}]  # fmt: skip
        rows.append(OverviewRow(f"log-{i:04d}", "ok", samples=8000 + i, duration_s=8.0, segments=i % 7,
                                contacts=1, first_kind=phases[1]["kind"], first_k_env_N_per_m=300.0 + i,
                                first_k_env_band_N_per_m=5.0, strip=strip_svg(t, f, phases)))  # fmt: skip
    return rows


def test_a_thousand_rows_stay_small(tmp_path: Path) -> None:
    path = write_overview(tmp_path, _synthetic_rows(1000))
    page = parse(path)
    assert page.rows == [f"log-{i:04d}" for i in range(1000)]
    assert all(len(p.split()) <= MAX_POINTS for p in page.polylines)
    assert path.stat().st_size < 4_000 * 1000  # a few kB per row


def test_strip_svg_decimates_and_maps_time_to_pixels() -> None:
    t = np.arange(100_000) * 1e-3
    f = np.abs(np.sin(t))
    svg = strip_svg(t, f, [{"kind": "soft", "t_start_s": 25.0, "t_end_s": 75.0}], width=200)
    page = Page()
    page.feed(svg)
    assert len(page.polylines[0].split()) <= MAX_POINTS
    xs = [int(p.split(",")[0]) for p in page.polylines[0].split()]
    assert min(xs) == 0 and max(xs) == 200 and xs == sorted(xs)
    assert '<rect x="50" y="0" width="100"' in svg  # 25 .. 75 s of 0 .. 100 s on 200 px
    pieces = [["soft", 25.0, 50.0], ["rigid", 50.0, 75.0]]
    mixed = strip_svg(
        t, f, [{"kind": "mixed", "t_start_s": 25.0, "t_end_s": 75.0, "pieces": pieces}], width=200
    )
    assert '<rect x="50" y="0" width="100" height="5"' in mixed  # the mixed band on top
    assert '<rect x="50" y="5" width="50" height="35" fill="#9fd49f"/>' in mixed  # soft, then rigid
    assert '<rect x="100" y="5" width="50" height="35" fill="#e8a0a0"/>' in mixed
    assert overview_html([]).count("<tr") == 1  # the header row only


def test_a_logs_warnings_are_shown_as_their_messages(tmp_path: Path) -> None:
    """wiping-rim-5 holds its force for most of the log (a real recording): its row shows the
    warning's words as report.json has them, not the record around them."""
    out = tmp_path / "out"
    rim5 = ROOT / "tests" / "data" / "shared" / "real-demos" / "wiping-rim-5.csv"
    done = run("analyze", rim5, ROOT / "sample_logs" / "weighing-machine.csv", "-o", out, "--no-figure")
    assert done.returncode == 0, done.stderr
    report = json.loads((out / "wiping-rim-5" / "report.json").read_text())
    messages = [n["message"] for n in report["warnings"]]
    assert messages
    text = (out / "index.html").read_text()
    assert "{&#x27;code&#x27;" not in text and "{'code'" not in text
    assert all(escape(m[:60]) in text or m[:60] in text for m in messages)
