"""What pyproject.toml declares: every third-party import, the optional cluster extra, the version."""

from __future__ import annotations

import ast
import re
import subprocess
import sys
import tomllib
from importlib.metadata import packages_distributions, version
from pathlib import Path

from conftest import ROOT

import impercept

PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
OURS = {"impercept", "bench", "conftest", "mp_reference", "signals"} | {
    p.stem for p in (ROOT / "tests").glob("*.py")
}


def _name(requirement: str) -> str:
    """The normalised distribution name of a requirement string (PEP 503)."""
    m = re.match(r"\s*([A-Za-z0-9][A-Za-z0-9._-]*)", requirement)
    assert m, requirement
    return re.sub(r"[-_.]+", "-", m[1]).lower()


def _top_level_imports(folder: Path) -> dict[str, str]:
    """Every absolute import's top-level module in folder/**.py (lazy ones inside functions
    included) -> the first file that imports it."""
    found: dict[str, str] = {}
    for path in sorted(folder.rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names = [node.module]
            else:
                continue
            for name in names:
                found.setdefault(name.partition(".")[0], str(path.relative_to(ROOT)))
    return found


def _undeclared(folder: str, declared: set[str]) -> list[str]:
    dists = packages_distributions()
    missing = []
    for top, where in _top_level_imports(ROOT / folder).items():
        if top in sys.stdlib_module_names or top in OURS:
            continue
        names = {_name(d) for d in dists.get(top, [top])}
        if not names & declared:
            missing.append(f"{top} (imported by {where}; distribution {sorted(names)})")
    return missing


def test_every_third_party_import_of_impercept_is_a_dependency_or_an_extra() -> None:
    project = PYPROJECT["project"]
    required = {_name(r) for r in project["dependencies"]}
    extras = {_name(r) for reqs in project["optional-dependencies"].values() for r in reqs}
    assert _undeclared("impercept", required | extras) == []
    # the scan sees what it must (dask is imported inside a function), and dask is only the extra
    imports = _top_level_imports(ROOT / "impercept")
    assert {"numpy", "numba", "ruamel", "dask"} <= imports.keys()
    assert "dask" not in required
    assert {_name(r) for r in project["optional-dependencies"]["cluster"]} == {"dask"}


def test_every_third_party_import_of_tests_and_bench_is_declared() -> None:
    project = PYPROJECT["project"]
    declared = {_name(r) for r in project["dependencies"]}
    declared |= {_name(r) for reqs in project["optional-dependencies"].values() for r in reqs}
    assert _undeclared("tests", declared) == []
    assert _undeclared("bench", declared) == []


def test_the_version_comes_from_the_package_metadata() -> None:
    assert impercept.__version__ == version("impercept") == PYPROJECT["project"]["version"]


def test_scheduler_without_dask_names_the_extra(tmp_path: Path) -> None:
    """With dask unimportable (its modules blocked in sys.modules, as if never installed),
    --scheduler fails in one line naming the extra to install, without a traceback."""
    code = (
        "import sys\n"
        "sys.modules['dask'] = None\n"
        "sys.modules['dask.distributed'] = None\n"
        "from impercept.cli.main import cli\n"
        "cli(sys.argv[1:])\n"
    )
    log = ROOT / "sample_logs" / "weighing-machine.csv"
    out = subprocess.run(
        [sys.executable, "-c", code, "analyze", str(log), str(log), "-o", str(tmp_path / "out"),
         "--scheduler", "tcp://127.0.0.1:1"],
        capture_output=True, text=True, check=False, cwd=ROOT,
    )  # fmt: skip
    assert out.returncode != 0
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1, out.stderr
    assert "pip install 'impercept[cluster]'" in lines[0]
    assert "Traceback" not in out.stderr
    assert not (tmp_path / "out").exists()
