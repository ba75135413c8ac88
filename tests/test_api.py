"""The public API is documented and typed.

Walks the names of ``omplgrasp.__all__`` (a module there, such as
``omplgrasp.planners``, by its own ``__all__``) and the ``__all__`` of the
library modules of :data:`MODULES`, and checks that every public function,
class and public method has a docstring and annotations on every parameter
(but ``self``/``cls``) and on its return.  Skipped: numba dispatchers (their
signatures are numba's), the ``__init__`` that ``dataclass`` generates, enum
members, and the camelCase overrides of OMPL's classes (``isValid``,
``stateCost``: OMPL names and calls them).

The modules of :data:`NUMPYDOC_MODULES` are held to more: every public name
they define (in ``__all__`` or not) is checked as above, and its docstring
is numpydoc-shaped: a one-line summary, and a ``Parameters`` section naming
every parameter (a class's section names those of its ``__init__``; a
dataclass may name its fields under ``Attributes`` instead).
"""

from __future__ import annotations

import dataclasses
import enum
import importlib
import inspect
import re
import types
import warnings
from collections.abc import Callable, Iterable, Iterator

import pytest

import omplgrasp

#: Library modules whose ``__all__`` is walked (besides ``omplgrasp.__all__``).
MODULES = (
    "scene",
    "imageio",
    "segment",
    "gripper",
    "fields",
    "grasp",
    "candidates",
    "render",
    "export",
    "frames",
    "approach",
    "pick",
    "quality",
    "motion",
    "model",
    "replan",
)

#: Modules whose every public name is checked, numpydoc sections included.
NUMPYDOC_MODULES = (
    *MODULES,
    "collision",
    "contact",
    "potential",
    "navigation",
    "feasibility",
    "errors",
    "warmup",
)

#: Known gaps of the public API, all in modules not yet done (``plan``,
#: ``config``, ``problem``, ``planners``): qualified name -> what is missing.
#: A listed callable may lack what its entry says, and nothing more.  Fix one
#: and remove (or shorten) its entry; until then the test warns that the entry
#: is stale, without failing (those modules are edited concurrently).
KNOWN_GAPS: dict[str, str] = {
    # omplgrasp.planners
    "omplgrasp.planners.check_params": "annotation of params",
    "omplgrasp.planners.potential_bfs.PotentialBestFirst.__init__": "annotation of si, return annotation",
    "omplgrasp.planners.potential_bfs.PotentialBestFirst.set_param": "annotation of value",
    "omplgrasp.planners.potential_bfs.PotentialBestFirst.setup": "docstring, return annotation",
    "omplgrasp.planners.potential_bfs.PotentialBestFirst.clear": "docstring, return annotation",
    "omplgrasp.planners.potential_bfs.PotentialBestFirst.solve": (
        "docstring, annotation of ptc, return annotation"
    ),
    "omplgrasp.planners.two_phase.TwoPhasePlanner.__init__": (
        "annotation of si, annotation of make_inner, return annotation"
    ),
    "omplgrasp.planners.two_phase.TwoPhasePlanner.clear": "docstring, return annotation",
    "omplgrasp.planners.two_phase.TwoPhasePlanner.solve": "docstring, annotation of ptc, return annotation",
}

#: The modules the known gaps may lie in.
NOT_YET_DONE = ("plan", "config", "problem", "planners")

_CAMEL = re.compile(r"^[a-z]+[A-Z]")


def _module_names(module: types.ModuleType) -> list[str]:
    """``module.__all__``, or the public names defined in the module itself."""
    names = getattr(module, "__all__", None)
    if names is not None:
        return list(names)
    return _defined_names(module)


def _defined_names(module: types.ModuleType) -> list[str]:
    """The public names of the functions and classes defined in ``module`` itself."""
    return [
        n
        for n, v in vars(module).items()
        if not n.startswith("_") and getattr(v, "__module__", None) == module.__name__
    ]


def _is_dispatcher(obj: object) -> bool:
    return type(obj).__name__ == "CPUDispatcher"


def _ompl_based(cls: type) -> bool:
    return any(getattr(b, "__module__", "").split(".")[0] == "ompl" for b in cls.__mro__[1:])


def _generated_init(cls: type) -> bool:
    """Whether ``cls`` is a dataclass whose ``__init__`` is the one ``dataclass`` wrote."""
    init = cls.__dict__.get("__init__")
    code = getattr(init, "__code__", None)
    return dataclasses.is_dataclass(cls) and code is not None and code.co_filename != inspect.getfile(cls)


def _class_doc(cls: type) -> str | None:
    doc = cls.__dict__.get("__doc__")
    if dataclasses.is_dataclass(cls) and doc and doc.startswith(f"{cls.__name__}("):
        return None  # the signature dataclass writes when there is no docstring
    return doc


def _members(cls: type) -> Iterator[tuple[str, Callable, str]]:
    """``(name, function, kind)`` of the public methods and properties defined in ``cls``."""
    for name, attr in vars(cls).items():
        if name.startswith("_") and name != "__init__":
            continue
        if name == "__init__" and _generated_init(cls):
            continue
        if isinstance(cls, enum.EnumMeta) and isinstance(attr, cls):
            continue
        if _CAMEL.match(name) and _ompl_based(cls):
            continue
        if isinstance(attr, property):
            if attr.fget is not None:
                yield name, attr.fget, "property"
        elif isinstance(attr, (staticmethod, classmethod)):
            yield name, attr.__func__, type(attr).__name__
        elif inspect.isfunction(attr):
            yield name, attr, "method"


def _walk(walks: list[tuple[types.ModuleType, Iterable[str]]]) -> Iterator[tuple[str, object, str]]:
    """``(qualified name, object, kind)`` of the callables reached from ``walks``."""
    seen: set[int] = set()
    while walks:
        module, names = walks.pop(0)
        for name in names:
            obj = getattr(module, name)
            if isinstance(obj, types.ModuleType):
                walks.append((obj, _module_names(obj)))
                continue
            if _is_dispatcher(obj) or id(obj) in seen:
                continue
            if inspect.isclass(obj):
                seen.add(id(obj))
                qual = f"{obj.__module__}.{obj.__qualname__}"
                yield qual, obj, "class"
                for mname, fn, kind in _members(obj):
                    yield f"{qual}.{mname}", fn, kind
            elif inspect.isfunction(inspect.unwrap(obj)):  # functools.cache wrappers too
                seen.add(id(obj))
                yield f"{obj.__module__}.{obj.__qualname__}", obj, "function"


def public_api() -> list[tuple[str, object, str]]:
    """Every public callable of ``omplgrasp.__all__`` and of the ``__all__`` of :data:`MODULES`."""
    walks = [(omplgrasp, omplgrasp.__all__)]
    walks += [(m, _module_names(m)) for m in (importlib.import_module(f"omplgrasp.{n}") for n in MODULES)]
    return list(_walk(walks))


def documented_modules_api() -> list[tuple[str, object, str]]:
    """Every public callable defined in the modules of :data:`NUMPYDOC_MODULES`."""
    mods = [importlib.import_module(f"omplgrasp.{n}") for n in NUMPYDOC_MODULES]
    return [(q, o, k) for q, o, k in _walk([(m, _defined_names(m)) for m in mods])]


def _parameters(fn: Callable, kind: str) -> list[inspect.Parameter]:
    params = list(inspect.signature(fn).parameters.values())
    if params and kind in ("method", "property", "classmethod") and params[0].name in ("self", "cls"):
        params = params[1:]
    return params


def gaps(obj: object, kind: str) -> list[str]:
    """What ``obj`` lacks: ``"docstring"``, ``"annotation of <param>"``, ``"return annotation"``."""
    if kind == "class":
        return [] if _class_doc(obj) else ["docstring"]
    fn = obj
    missing = []
    if not (fn.__doc__ and fn.__doc__.strip()) and fn.__name__ != "__init__":
        missing.append("docstring")  # __init__'s parameters are documented by its class
    for p in _parameters(fn, kind):
        if p.annotation is inspect.Parameter.empty:
            missing.append(f"annotation of {p.name}")
    if inspect.signature(fn).return_annotation is inspect.Signature.empty:
        missing.append("return annotation")
    return missing


_HEADER = re.compile(r"^(\w[\w ]*)\n-+$", re.M)
_ENTRY = re.compile(r"^(\*{0,2}\w+(?:\s*,\s*\*{0,2}\w+)*)\s*(?::.*)?$")


def _sections(doc: str) -> dict[str, list[str]]:
    """The numpydoc sections of a docstring: title -> its lines."""
    lines = inspect.cleandoc(doc).splitlines()
    out: dict[str, list[str]] = {}
    title = None
    for i, line in enumerate(lines):
        if i + 1 < len(lines) and line.strip() and set(lines[i + 1].strip()) == {"-"}:
            title = line.strip()
            out[title] = []
        elif title is not None and not set(line.strip()) == {"-"}:
            out[title].append(line)
    return out


def _named(doc: str, titles: tuple[str, ...]) -> set[str]:
    """The names the entries of the sections ``titles`` document (``a, b : type`` names two)."""
    names: set[str] = set()
    for title, lines in _sections(doc).items():
        if title not in titles:
            continue
        for line in lines:
            m = _ENTRY.match(line) if line and not line[0].isspace() else None
            if m:
                names.update(n.strip().lstrip("*") for n in m.group(1).split(","))
    return names


def numpydoc_gaps(obj: object, kind: str) -> list[str]:
    """How the docstring of ``obj`` falls short of numpydoc's shape (see the module docstring)."""
    if kind == "class":
        doc = _class_doc(obj) or ""
        if issubclass(obj, enum.Enum):
            return _summary_gaps(doc)
        if _generated_init(obj):
            wanted = [f.name for f in dataclasses.fields(obj) if f.init]
            titles = ("Parameters", "Attributes", "Other Parameters")
        elif "__init__" in obj.__dict__:
            wanted = [p.name for p in _parameters(obj.__init__, "method")]
            titles = ("Parameters", "Other Parameters")
        else:
            return _summary_gaps(doc)
        missing = sorted(set(wanted) - _named(doc, titles))
        return _summary_gaps(doc) + [f"parameter {n} undocumented" for n in missing]
    if obj.__name__ == "__init__":
        return []  # the class documents its parameters
    doc = obj.__doc__ or ""
    wanted = [p.name for p in _parameters(obj, kind)]
    missing = sorted(set(wanted) - _named(doc, ("Parameters", "Other Parameters")))
    return _summary_gaps(doc) + [f"parameter {n} undocumented" for n in missing]


def _summary_gaps(doc: str) -> list[str]:
    lines = inspect.cleandoc(doc).splitlines()
    if not lines or not lines[0].strip():
        return ["no summary line"]
    if len(lines) > 1 and lines[1].strip():
        return ["summary longer than one line"]
    return []


API = public_api()
DOCUMENTED = documented_modules_api()


def test_api_walk_finds_the_library() -> None:
    names = {q for q, _, _ in API}
    for expected in (
        "omplgrasp.plan.plan",
        "omplgrasp.scene.Scene.from_image",
        "omplgrasp.grasp.check_grasp",
        "omplgrasp.grasp.GraspChecker.close",
        "omplgrasp.fields.border_field",
        "omplgrasp.candidates.enumerate_grasps",
        "omplgrasp.planners.make_planner",
    ):
        assert expected in names
    assert not any(_is_dispatcher(o) for _, o, _ in API + DOCUMENTED)
    assert {q for q, _, _ in DOCUMENTED} >= {q for q, _, _ in API if q.split(".")[1] in NUMPYDOC_MODULES}


@pytest.mark.parametrize(("qualname", "obj", "kind"), API, ids=[q for q, _, _ in API])
def test_public_callable_is_documented_and_typed(qualname: str, obj: object, kind: str) -> None:
    missing = gaps(obj, kind)
    known = KNOWN_GAPS[qualname].split(", ") if qualname in KNOWN_GAPS else []
    new = [m for m in missing if m not in known]
    assert not new, f"{qualname} ({kind}) lacks: {', '.join(new)}"
    fixed = [k for k in known if k not in missing]
    if fixed:
        warnings.warn(f"KNOWN_GAPS[{qualname!r}]: fixed {', '.join(fixed)}; update the entry", stacklevel=1)


def test_known_gaps_are_in_modules_not_yet_done() -> None:
    names = {q for q, _, _ in API}
    for qualname in KNOWN_GAPS:
        assert qualname in names, f"{qualname} is not in the public API any more"
        assert qualname.split(".")[1] in NOT_YET_DONE, qualname


@pytest.mark.parametrize(("qualname", "obj", "kind"), DOCUMENTED, ids=[q for q, _, _ in DOCUMENTED])
def test_numpydoc_docstring(qualname: str, obj: object, kind: str) -> None:
    missing = gaps(obj, kind) + numpydoc_gaps(obj, kind)
    assert not missing, f"{qualname} ({kind}): {', '.join(missing)}"
