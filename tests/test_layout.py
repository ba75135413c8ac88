"""The package's shape stays one a newcomer can read: small modules, short
functions with few parameters, layers an import graph shows and no import
cycle between modules.

The limits are the redesign's: a module of at most 600 lines, a function of at
most 120 lines and 12 parameters (``self`` and ``cls`` not counted).  Every
import counts -- at module level, inside functions and under ``if
TYPE_CHECKING:`` -- but for the few in :data:`DEFERRED`: imports inside a
function that put off loading a heavy optional part (the pictures, the ROS
exports, the benchmark runner).  Third-party imports deferred the same way
(dask, rosbags, matplotlib) are outside the package's graph.
"""

from __future__ import annotations

import ast
import re
import subprocess
import sys
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "omplgrasp"
MAX_MODULE_LINES = 600
MAX_FUNCTION_LINES = 120
MAX_PARAMETERS = 12

#: Package modules that may be imported inside a function, and only there
#: (by the command line, which needs each for one command).
DEFERRED = {
    "omplgrasp.render": "the pictures: only for --png and the render and fields commands",
    "omplgrasp.export": "MoveIt and rosbag files: only for --moveit and --bag",
    "omplgrasp.benchmark": "the benchmark runner: only for the benchmark command",
}

#: The layers, bottom to top: a module imports from its own layer or a lower one.
#: A name stands for the module and, ending in ``.*``, for the package and its modules.
LAYERS = {
    "settings and errors": ["errors", "angles", "kernelcache", "settings.*"],
    "grid": [
        "segment", "imageio", "rectify", "raster", "fields", "scene", "footparts", "gripper", "collision",
        "contact", "motion", "navwave", "navcells", "navspace", "navigation", "potential", "frames",
    ],
    "grasps": ["grasp", "coverage", "candidates", "antipodal", "quality", "approach", "feasibility"],
    "model and OMPL": ["model", "ompl.*"],
    "planners": ["planners.*"],
    "config": ["config.*"],
    "problem": ["build", "problem", "warmup"],
    "API": ["plan", "result", "tracking", "replan", "pick"],
    "outputs": ["io", "draw", "fieldmaps", "render", "export", "resultdoc"],
    "app": ["cli", "__main__", "benchmark.*", ""],
}  # fmt: skip

#: Modules whose private names others still import, being renamed elsewhere
#: (issue 24: result codes as an IntEnum, the search's state).  A test says when
#: an entry is no longer needed.
PENDING_PRIVATE = {}


def _modules() -> dict[str, Path]:
    out = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


def _statements(tree: ast.AST):
    """Every import statement of a module with where it is: ``"module"``,
    ``"function"`` or ``"typing"`` (under ``if TYPE_CHECKING:``)."""

    def visit(node, where):
        for child in ast.iter_child_nodes(node):
            here = where
            if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda)):
                here = "function"
            elif (
                isinstance(node, ast.If) and child in node.body and "TYPE_CHECKING" in ast.unparse(node.test)
            ):
                here = "typing" if where == "module" else where
            if isinstance(child, (ast.Import, ast.ImportFrom)):
                yield child, here
            yield from visit(child, here)

    yield from visit(tree, "module")


def _targets(stmt, name: str, path: Path, modules) -> list[tuple[str, list[str]]]:
    """The package modules an import statement of ``name`` loads, each with the names it takes."""
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    if isinstance(stmt, ast.Import):
        return [(a.name, []) for a in stmt.names if a.name in modules]
    base = stmt.module or ""
    if stmt.level:
        parts = package.split(".")
        parts = parts[: len(parts) - stmt.level + 1]
        base = ".".join(parts + ([stmt.module] if stmt.module else []))
    out = [(f"{base}.{a.name}", []) for a in stmt.names if f"{base}.{a.name}" in modules]
    names = [a.name for a in stmt.names if f"{base}.{a.name}" not in modules]
    if names and base in modules:
        out.append((base, names))
    return out


def _deferred(target: str) -> bool:
    return any(target == d or target.startswith(d + ".") for d in DEFERRED)


def _edges(name: str, path: Path, modules) -> list[tuple[str, str, list[str]]]:
    """``(module, where, names)`` of every package module ``name`` imports
    (its own packages, imported before it anyway, left out)."""
    out = []
    for stmt, where in _statements(ast.parse(path.read_text())):
        for target, names in _targets(stmt, name, path, modules):
            if target != name and not name.startswith(target + "."):
                out.append((target, where, names))
    return out


def _imports(name: str, path: Path, modules: dict[str, Path]) -> set[str]:
    """The package modules ``name`` depends on: every import but a deferred one in a function."""
    return {t for t, where, _ in _edges(name, path, modules) if not (where == "function" and _deferred(t))}


def _graph(modules=None) -> dict[str, set[str]]:
    modules = modules or _modules()
    graph = {name: _imports(name, path, modules) for name, path in modules.items()}
    return graph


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
    """Not even through an import inside a function or one for typing."""
    assert _cycles(_graph()) == []


def test_the_pending_exemptions_are_still_needed():
    """An exemption whose import is gone fails here: take it out of the list."""
    modules = _modules()
    private = {t for t, *_ in _private_imports(modules)}
    assert sorted(set(PENDING_PRIVATE) - private) == []


def test_only_a_heavy_optional_part_is_imported_inside_a_function():
    """An import inside a function of a module the package loads anyway does
    nothing but hide a dependency (or a cycle): it belongs at the top."""
    modules = _modules()
    inside = [
        f"{name} -> {target}"
        for name, path in modules.items()
        for target, where, _ in _edges(name, path, modules)
        if where == "function" and not _deferred(target)
    ]
    assert inside == []
    assert all(d in modules for d in DEFERRED)


def _layer_of(name: str) -> int:
    short = name.removeprefix("omplgrasp").removeprefix(".")
    found = [
        i
        for i, members in enumerate(LAYERS.values())
        for m in members
        if short == m.removesuffix(".*") or (m.endswith(".*") and short.startswith(m[:-1]))
    ]
    assert len(found) == 1, f"{name}: in {len(found)} layers of LAYERS; put it in one"
    return found[0]


def test_the_layers_bottom_to_top():
    """The order a newcomer reads the package in, written once."""
    assert list(LAYERS) == [
        "settings and errors",
        "grid",
        "grasps",
        "model and OMPL",
        "planners",
        "config",
        "problem",
        "API",
        "outputs",
        "app",
    ]
    order = [_layer_of(f"omplgrasp.{m}") for m in ("errors", "scene", "grasp", "model", "planners")]
    order += [_layer_of(f"omplgrasp.{m}") for m in ("config", "problem", "plan", "render", "cli")]
    assert order == sorted(order) == list(range(10))


def test_no_module_imports_from_a_higher_layer():
    """Every module has a layer; none imports from a layer above its own, not
    even inside a function or for typing (but a :data:`DEFERRED` part)."""
    graph = _graph()
    layers = list(LAYERS)
    upward = [
        f"{name} ({layers[_layer_of(name)]}) -> {target} ({layers[_layer_of(target)]})"
        for name in sorted(graph)
        for target in sorted(graph[name])
        if _layer_of(target) > _layer_of(name)
    ]
    assert upward == []


def _private_imports(modules) -> list[tuple[str, str, str]]:
    """``(module imported, importer, name)`` of each private name one package module takes from another."""
    out = []
    for name, path in modules.items():
        for target, _, names in _edges(name, path, modules):
            out += [(target, name, n) for n in names if n.startswith("_") and not n.startswith("__")]
    return out


def test_no_module_imports_a_private_name_of_another():
    """What one module uses of another is public (a ``_`` name is the module's own)."""
    taken = [
        f"{by} takes {n} from {t}" for t, by, n in _private_imports(_modules()) if t not in PENDING_PRIVATE
    ]
    assert taken == []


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


def test_the_import_reader_sees_every_import(tmp_path):
    """Relative imports, imports for typing and imports inside functions all count."""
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
    (pkg / "sub" / "c.py").write_text("def f():\n    from ..b import _y\n")
    modules = {"pkg": pkg / "__init__.py", "pkg.sub": pkg / "sub" / "__init__.py"}
    modules |= {f"pkg.{m}": pkg / f"{m}.py" for m in ("a", "b", "d")}
    modules["pkg.sub.c"] = pkg / "sub" / "c.py"
    assert _imports("pkg.a", modules["pkg.a"], modules) == {"pkg.b", "pkg.sub.c", "pkg.d"}
    assert _imports("pkg.sub", modules["pkg.sub"], modules) == {"pkg.a"}
    assert _edges("pkg.sub.c", modules["pkg.sub.c"], modules) == [("pkg.b", "function", ["_y"])]
    assert _private_imports(modules) == [("pkg.b", "pkg.sub.c", "_y")]


#: Wrapping an angle by hand: a remainder of 2 pi, or ``math.remainder`` / ``fmod``.
HAND_WRAP = re.compile(r"remainder\(|fmod\(|%\s*\(?\s*(?:2(?:\.0)?\s*\*\s*(?:math|np)\.pi|TWO_PI|math\.tau)")


def test_angles_are_wrapped_in_one_place():
    """:mod:`omplgrasp.angles` holds the one convention (OMPL's ``[-pi, pi)``); no module rolls its own."""
    assert HAND_WRAP.search("theta = math.remainder(a, 2 * math.pi)")
    assert HAND_WRAP.search("(a + math.pi) % (2 * math.pi) - math.pi")
    found = [
        f"{name}:{i}"
        for name, path in _modules().items()
        if name != "omplgrasp.angles"
        for i, line in enumerate(path.read_text().splitlines(), 1)
        if HAND_WRAP.search(line)
    ]
    assert found == []


def test_importing_the_package_installs_no_signal_handler():
    """SIGINT and SIGTERM are the program's: only the console entry point
    (:func:`omplgrasp.cli.entry`) installs handlers, whatever ``argv`` says."""
    code = (
        "import signal, sys\n"
        "sys.argv[0] = 'omplgrasp'\n"
        "before = [signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)]\n"
        "import omplgrasp, omplgrasp.cli\n"
        "after = [signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)]\n"
        "print(before == after)\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=600)
    assert done.stdout.strip() == "True", done.stderr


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
