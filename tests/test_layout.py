"""The package's shape stays one a newcomer can read: small modules, short
functions with few parameters, and no import cycle between modules.

The limits are the redesign's: a module of at most 600 lines, a function of at
most 120 lines and 12 parameters (``self`` and ``cls`` not counted).  Imports
under ``if TYPE_CHECKING:`` and inside functions are not module dependencies.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "omplgrasp"
MAX_MODULE_LINES = 600
MAX_FUNCTION_LINES = 120
MAX_PARAMETERS = 12


def _modules() -> dict[str, Path]:
    out = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


def _imports(name: str, path: Path, modules: dict[str, Path]) -> set[str]:
    """The package modules ``name`` imports when it is imported."""
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found = set()
    for node in ast.parse(path.read_text()).body:
        body = [node]
        if isinstance(node, ast.If):
            body = [] if "TYPE_CHECKING" in ast.unparse(node.test) else node.body
        for stmt in body:
            if isinstance(stmt, ast.ImportFrom):
                base = stmt.module or ""
                if stmt.level:
                    parts = package.split(".")
                    parts = parts[: len(parts) - stmt.level + 1]
                    base = ".".join(parts + ([stmt.module] if stmt.module else []))
                subs = [f"{base}.{a.name}" for a in stmt.names if f"{base}.{a.name}" in modules]
                found.update(subs if len(subs) == len(stmt.names) else [base, *subs])
            elif isinstance(stmt, ast.Import):
                found.update(a.name for a in stmt.names)
    # a module's own package (imported before it anyway) is no dependency
    return {m for m in found if m in modules and m != name and not name.startswith(m + ".")}


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    out: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def test_no_module_is_over_the_line_limit():
    long = {n: len(p.read_text().splitlines()) for n, p in _modules().items()}
    assert {n: k for n, k in long.items() if k > MAX_MODULE_LINES} == {}


def test_no_function_is_too_long_or_takes_too_many_parameters():
    bad = []
    for name, path in _modules().items():
        for node in ast.walk(ast.parse(path.read_text())):
            if not isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                continue
            a = node.args
            params = [*a.posonlyargs, *a.args, *a.kwonlyargs]
            n = len(params) + bool(a.vararg) + bool(a.kwarg)
            if params and params[0].arg in ("self", "cls"):
                n -= 1
            lines = node.end_lineno - node.lineno + 1
            if lines > MAX_FUNCTION_LINES or n > MAX_PARAMETERS:
                bad.append(f"{name}.{node.name}: {lines} lines, {n} parameters")
    assert bad == []


def test_no_import_cycle():
    modules = _modules()
    graph = {name: _imports(name, path, modules) for name, path in modules.items()}
    assert _cycles(graph) == []


@pytest.mark.parametrize(
    "graph, cycles",
    [
        ({"a": {"b"}, "b": {"c"}, "c": set()}, []),
        ({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}, [["a", "b", "c"]]),
        ({"a": {"b"}, "b": {"a"}, "c": {"d"}, "d": {"c"}}, [["a", "b"], ["c", "d"]]),
    ],
)
def test_the_cycle_finder_finds_cycles(graph, cycles):
    assert sorted(_cycles(graph)) == cycles


def test_the_import_reader_sees_relative_and_typing_only_imports(tmp_path):
    pkg = tmp_path / "pkg"
    (pkg / "sub").mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "a.py").write_text(
        "from typing import TYPE_CHECKING\nfrom . import b\nfrom .sub.c import f\n"
        "if TYPE_CHECKING:\n    from .d import D\n"
    )
    (pkg / "sub" / "__init__.py").write_text("from ..a import x\n")
    for m in ("b", "d"):
        (pkg / f"{m}.py").write_text("")
    (pkg / "sub" / "c.py").write_text("def f(): from ..a import x\n")
    modules = {"pkg": pkg, "pkg.a": pkg / "a.py", "pkg.b": pkg / "b.py", "pkg.d": pkg / "d.py"}
    modules |= {"pkg.sub": pkg / "sub" / "__init__.py", "pkg.sub.c": pkg / "sub" / "c.py"}
    assert _imports("pkg.a", modules["pkg.a"], modules) == {"pkg.b", "pkg.sub.c"}
    assert _imports("pkg.sub", modules["pkg.sub"], modules) == {"pkg.a"}
    assert _imports("pkg.sub.c", modules["pkg.sub.c"], modules) == set()


def test_the_method_map_names_code_that_exists():
    """docs/METHOD.md maps the paper's sections to the code: every dotted name
    and every ``GraspSearch`` method it gives exists."""
    import importlib
    import re

    from omplgrasp.planners.search import GraspSearch

    text = (PACKAGE.parent / "docs" / "METHOD.md").read_text()
    names = set(re.findall(r"`(omplgrasp(?:\.[A-Za-z_]+)+)`", text))
    assert len(names) > 15
    missing = []
    for name in sorted(names):
        parts = name.split(".")
        for i in range(len(parts), 0, -1):
            try:
                obj = importlib.import_module(".".join(parts[:i]))
            except ImportError:
                continue
            break
        for attr in parts[i:]:
            obj = getattr(obj, attr, None)
        if obj is None:
            missing.append(name)
    missing += [m for m in re.findall(r"`GraspSearch\.([a-z_]+)`", text) if not hasattr(GraspSearch, m)]
    assert missing == []
