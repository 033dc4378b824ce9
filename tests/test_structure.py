"""The package's structure: no import cycle among impercept's modules, and no reader importing another.

Imports are read with ast (every ``import`` and ``from ... import``, at any depth, lazy ones
included, except under ``if TYPE_CHECKING:``, which never runs); importing ``a.b.c`` also runs
the ``__init__`` of ``a`` and ``a.b``, so those count as edges too, except for packages the
importing module is itself inside (their ``__init__`` has run already).
"""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "impercept"
FORMATS = "impercept.read.formats"


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _modules() -> dict[str, Path]:
    return {_module_name(p): p for p in sorted(PACKAGE.rglob("*.py"))}


def _is_type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING"
    )


def _runtime_nodes(tree: ast.AST) -> list[ast.AST]:
    """Every node of ``tree`` except the bodies of ``if TYPE_CHECKING:`` blocks."""
    out: list[ast.AST] = []
    todo = [tree]
    while todo:
        node = todo.pop()
        out.append(node)
        if isinstance(node, ast.If) and _is_type_checking(node.test):
            todo.extend(node.orelse)
            continue
        todo.extend(ast.iter_child_nodes(node))
    return out


def _imports(name: str, path: Path, known: set[str]) -> set[str]:
    """The impercept modules ``name`` (at ``path``) imports, resolved to modules that exist."""
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    is_package = path.name == "__init__.py"
    here = name.split(".") if is_package else name.split(".")[:-1]
    targets: set[str] = set()
    for node in _runtime_nodes(tree):
        if isinstance(node, ast.Import):
            targets.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = here[: len(here) - node.level + 1]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            targets.add(mod)
            targets.update(f"{mod}.{a.name}" for a in node.names)  # from pkg import submodule
    out: set[str] = set()
    own_packages = {".".join(name.split(".")[:i]) for i in range(1, len(name.split(".")) + 1)}
    for t in targets:
        if not t.startswith("impercept"):
            continue
        parts = t.split(".")
        for i in range(1, len(parts) + 1):  # the module and the packages it runs on the way
            m = ".".join(parts[:i])
            if m in known and m not in own_packages:
                out.add(m)
    out.discard(name)
    return out


def _graph() -> dict[str, set[str]]:
    mods = _modules()
    known = set(mods)
    return {name: _imports(name, path, known) for name, path in mods.items()}


def _cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One cycle of the graph (as a path that comes back to its start), or None."""
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(n: str) -> list[str] | None:
        state[n] = 1
        stack.append(n)
        for m in sorted(graph.get(n, ())):
            if state.get(m) == 1:
                return [*stack[stack.index(m) :], m]
            if m not in state:
                found = visit(m)
                if found:
                    return found
        stack.pop()
        state[n] = 2
        return None

    for n in sorted(graph):
        if n not in state:
            found = visit(n)
            if found:
                return found
    return None


def test_the_cycle_finder_finds_cycles() -> None:
    assert _cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert _cycle({"a": {"b"}, "b": {"c"}, "c": set()}) is None


def test_package_edges_count() -> None:
    graph = _graph()
    # a type-only import is no edge: impercept.report.mcap_out names pipeline.Analysis that way
    assert "impercept.pipeline" not in graph["impercept.report.mcap_out"]
    # the reader plug-ins import shared helpers of their own package without an edge to its __init__
    assert "impercept.read" not in graph["impercept.read.formats.csv_log"]
    # ... but a module outside a package that imports one of its modules runs its __init__
    assert "impercept.read" in graph["impercept.pipeline"]


def test_no_import_cycle() -> None:
    assert _cycle(_graph()) is None, " -> ".join(_cycle(_graph()) or [])


def test_no_reader_imports_another() -> None:
    graph = _graph()
    readers = [n for n in graph if n.startswith(FORMATS + ".")]
    assert len(readers) >= 4, readers
    for name in readers:
        others = sorted(m for m in graph[name] if m.startswith(FORMATS) and m != name)
        assert not others, f"{name} imports {others}"
