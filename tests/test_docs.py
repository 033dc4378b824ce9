"""The README and docs as a new user meets them: every generated page matches a fresh run of
the sample logs (``make docs``), the README's Python runs, every file they link to is in the
repository, CI runs the README's own commands, and the benchmark command printed works."""

from __future__ import annotations

import importlib.util
import os
import re
import subprocess
import sys
from pathlib import Path
from types import ModuleType

import pytest
from conftest import ROOT

README = ROOT / "README.md"
PAGES = [
    README,
    ROOT / "CHANGELOG.md",
    *sorted((ROOT / "docs").glob("*.md")),
    *sorted((ROOT / "docs" / "generated").glob("*.md")),
]


def _generator() -> ModuleType:
    spec = importlib.util.spec_from_file_location("docs_generate", ROOT / "docs" / "generate.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_generated_pages_are_up_to_date() -> None:
    gen = _generator()
    pages = gen.render(gen.facts())
    assert README in pages and len(pages) >= 4
    stale = [str(p.relative_to(ROOT)) for p in gen.stale(pages)]
    assert not stale, f"out of date (run make docs): {stale}"


def test_a_template_with_an_unknown_key_is_refused(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    gen = _generator()
    (tmp_path / "x.md").write_text("K is {{ no_such_fact }}\n")
    monkeypatch.setattr(gen, "TEMPLATES", tmp_path)
    with pytest.raises(SystemExit, match="unknown key"):
        gen.render({"kv": "700"})


def test_readme_numbers_are_those_of_a_fresh_run() -> None:
    """Independently of the generator: the README's segment starts are analyze's segments.csv."""
    from impercept.pipeline import analyze_log  # noqa: PLC0415

    analysis = analyze_log(ROOT / "sample_logs" / "weighing-machine.csv")
    text = README.read_text()
    starts = ", ".join(f"{s.t_start_s:.3f}" for s in analysis.segments[1:-1])
    assert f"starting at {starts} and {analysis.segments[-1].t_start_s:.3f} s" in text
    for seg in analysis.segments:
        assert seg.batch is not None
        assert (
            f"| {seg.label} | {seg.t_start_s:.3f} - {seg.t_end_s:.3f} | {seg.batch.theta_I[3, 2]:.1f} +- "
            in text
        )


def _shown(v: float) -> str:
    """As a config file writes it: 0.5, 60, 1e5."""
    power = f"{v:.0e}".replace("e+0", "e").replace("e+", "e")
    return power if abs(v) >= 1e3 and v == float(power) else f"{v:g}"


def test_parameter_tables_are_the_codes_defaults() -> None:
    """The pages that list constants list every field of their parameter object with its value."""
    import dataclasses  # noqa: PLC0415

    from impercept.params import RefineParams  # noqa: PLC0415
    from impercept.read.validate import Limits  # noqa: PLC0415
    from impercept.segment.phases import PhaseParams  # noqa: PLC0415

    for page, obj, cell in (
        ("segmentation.md", RefineParams(), "| {} | {} |"),
        ("bad-data.md", Limits(), "| `{}` | {} |"),
        ("phases.md", PhaseParams(), "| `{}` | {} |"),
    ):
        text = (ROOT / "docs" / page).read_text()
        fields = dataclasses.fields(obj)
        for f in fields:
            row = cell.format(f.name, _shown(getattr(obj, f.name)))
            if row not in text:  # fields described together: "| A, B | 2, 1 |"
                rows = [r.split(" | ") for r in text.splitlines() if r.startswith("| ")]
                shared = [r for r in rows if f.name in r[0].strip("| `").split(", ")]
                assert shared, f"docs/{page} lacks {row!r}"
                names, values = shared[0][0].strip("| `").split(", "), shared[0][1].split(", ")
                assert values[names.index(f.name)] == _shown(getattr(obj, f.name)), shared[0]


def test_readme_python_runs(tmp_path: Path) -> None:
    blocks = re.findall(r"```python\n(.*?)```", README.read_text(), flags=re.S)
    assert blocks, "the README shows library use"
    (tmp_path / "sample_logs").symlink_to(ROOT / "sample_logs")
    for code in blocks:
        out = subprocess.run(
            [sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, check=False,
            env={**os.environ, "PYTHONPATH": str(ROOT), "MPLBACKEND": "Agg"},
        )  # fmt: skip
        assert out.returncode == 0, out.stderr
        assert out.stdout.count("\n") >= 5  # a line per segment at least
    assert (tmp_path / "zoom.png").stat().st_size > 0


def _links(text: str) -> list[str]:
    return [m for m in re.findall(r"\]\(([^)#\s]+)\)", text) if not re.match(r"[a-z]+://", m)]


@pytest.mark.parametrize("page", PAGES, ids=lambda p: p.name)
def test_every_link_is_a_file_of_the_repository(page: Path) -> None:
    for link in _links(page.read_text()):
        assert (page.parent / link).exists(), f"{page.name} links to {link}, not in the repository"


def test_readme_cites_only_files_of_the_repository() -> None:
    text = README.read_text()
    cited = set(re.findall(r"`([\w./-]+\.(?:md|toml|py|csv|png))`", text)) | set(_links(text))
    for name in cited:  # a path, or a page: outputs such as impedance.png are not files here
        if ("/" in name or name.endswith(".md")) and not name.startswith(("results/", "OUTDIR")):
            assert (ROOT / name).exists(), name
    assert "ALGORITHM.md" not in text and "INTERFACE.md" not in text and "../shared" not in text


def test_readme_is_short_and_in_the_users_order() -> None:
    text = README.read_text()
    assert len(text.splitlines()) <= 170
    order = [
        "## What it does",
        "## Your own logs",
        "## What it writes",
        "## Parameters",
        "## Where to read more",
    ]
    at = [text.index(h) for h in order]
    assert at == sorted(at) and text.index("pytest -q") < at[0]


def test_ci_runs_the_readme_commands() -> None:
    readme = README.read_text()
    ci = (ROOT / ".ci" / "run").read_text().splitlines()
    setup, tests = re.findall(r"^    (.+)$", readme, flags=re.M)[:2]
    assert tests == ".venv/bin/python -m pytest -q" and tests in ci
    for step in setup.split(" && "):
        assert any(step in line for line in ci), step
    assert (ROOT / "LICENSE").read_text().startswith("MIT License")


def test_the_printed_benchmark_command_works() -> None:
    """docs/sample-logs.md prints ``.venv/bin/python -m bench.bench_segmentation``, run from the
    repository's root; its option parsing needs neither the suite nor ruptures."""
    for page in ("sample-logs.md", "performance.md"):
        assert "python -m bench.bench_segmentation" in (ROOT / "docs" / page).read_text()
    out = subprocess.run(
        [sys.executable, "-m", "bench.bench_segmentation", "--help"], cwd=ROOT, capture_output=True,
        text=True, check=False, env={**os.environ, "PYTHONPATH": str(ROOT)},
    )  # fmt: skip
    assert out.returncode == 0 and "--no-peer" in out.stdout, out.stderr


def test_the_first_command_says_what_the_readme_shows(tmp_path: Path) -> None:
    """The README's setup command's analyze step, run as written (in a fresh folder), prints the
    line the README shows."""
    (tmp_path / "sample_logs").symlink_to(ROOT / "sample_logs")
    shown = re.search(r"says so on stderr:\n\n    (.+)\n", README.read_text())
    assert shown is not None
    command = ["analyze", "sample_logs/weighing-machine.csv", "-o", "results"]
    out = subprocess.run(
        [sys.executable, "-m", "impercept.cli", *command], cwd=tmp_path, capture_output=True, text=True,
        check=False, env={**os.environ, "PYTHONPATH": str(ROOT)},
    )  # fmt: skip
    assert out.returncode == 0 and out.stderr == shown.group(1) + "\n", out.stderr
