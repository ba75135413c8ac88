"""numba's caches of the package's kernels, kept in step with every source a kernel reads.

numba keys the cache of a kernel (``cache=True``) on its own file's time stamp
and size.  A kernel that inlines a function of another module
(``inline="always"``) or reads another module's constants keeps that
function's or constant's old machine code after the other module changed, and
would load it from the cache.  :func:`refresh` keys each module's caches on a
digest of its source and of the sources of every package module it imports,
directly or not, and empties the caches of a module whose digest changed
(numba then compiles its kernels again, once).  ``import omplgrasp`` calls it
before any kernel runs; nobody deletes caches by hand.

The digest is written next to the module's cache files
(``<module>.kernels-sha256`` in numba's cache folder for it); a folder numba
cannot write to holds no cache to refresh either.

:func:`cached` tells whether the cache holds a kernel (the first run's
second compiling process, :mod:`omplgrasp.warmup`, is started when it does
not), and :func:`defer_blas_check` spares a process numba's import of
scipy.linalg on its first kernel (no kernel of the package calls BLAS).
"""

from __future__ import annotations

import functools
import hashlib
import importlib.util
import os
import re
import sys
from pathlib import Path

from numba.core.caching import Cache

__all__ = ["cached", "defer_blas_check", "refresh"]


def refresh(package: str = "omplgrasp") -> list[str]:
    """Empty the numba caches of the modules whose sources, or imported sources, changed.

    Parameters
    ----------
    package : str
        The package whose loaded modules are looked at (``sys.modules``).

    Returns
    -------
    list of str
        The modules whose caches were emptied (none when every digest is the
        one recorded).
    """
    modules = {
        name: Path(file)
        for name, module in list(sys.modules.items())
        if (name == package or name.startswith(package + ".")) and (file := getattr(module, "__file__", None))
    }
    refreshed: list[str] = []
    graph: dict[str, set[str]] = {}  # each module's imports, read once
    for name in sorted(modules):
        caches = _caches(sys.modules[name])
        if not caches:
            continue
        digest = _digest(name, modules, graph)
        stamp = Path(caches[0].cache_path) / f"{name}.kernels-sha256"
        try:
            if stamp.read_text() == digest:
                continue
        except OSError:
            pass  # no digest yet: the caches may predate it
        for cache in caches:
            cache.flush()
        refreshed.append(name)
        _write(stamp, digest)
    return refreshed


def cached(kernel) -> bool:
    """Whether numba's cache holds a specialisation of ``kernel`` for its current source.

    numba's own test: the index file and its source stamp.

    Parameters
    ----------
    kernel : numba dispatcher
        A ``cache=True`` kernel.

    Returns
    -------
    bool
        Whether the cache holds it; True when it cannot tell (not a
        ``cache=True`` kernel, ``NUMBA_DISABLE_JIT``, an unreadable index):
        nothing to compile ahead then.
    """
    cache = getattr(kernel, "_cache", None)
    if not isinstance(cache, Cache):
        return True
    try:
        return bool(cache._cache_file._load_index())
    except Exception:  # an index numba itself could not read: it compiles anew, as without it
        return True


def defer_blas_check() -> bool:
    """Skip numba's check that scipy's BLAS loads, made when numba imports its array library.

    ``numba.np.arraymath``, imported by numba when the process runs its first
    kernel (compiled or from the cache), imports ``scipy.linalg`` to see
    whether ``np.dot`` may call BLAS: about 0.1 s of a warm start-up, for a
    package whose kernels call no BLAS.  This makes that import skip it
    (scipy is a dependency, so the answer is yes), when it happens: a process
    that runs no kernel does not import the library either.  numba still
    imports scipy's BLAS when it compiles a kernel that calls it (its own
    ``ensure_blas``, restored once the library is imported).

    Returns
    -------
    bool
        Whether the check is skipped (not when numba's array library was
        already imported).
    """
    if "numba.np.arraymath" in sys.modules:
        return False
    if not any(isinstance(finder, _NoBlasCheck) for finder in sys.meta_path):
        sys.meta_path.insert(0, _NoBlasCheck())
    return True


class _NoBlasCheck:
    """The import hook of :func:`defer_blas_check`: finds numba's array library once,
    its loader running the module with ``numba.np.linalg.ensure_blas`` a no-op."""

    def find_spec(self, name, path=None, target=None):
        if name != "numba.np.arraymath":
            return None
        sys.meta_path.remove(self)  # once; importlib's own finders below
        spec = importlib.util.find_spec(name)
        loader = getattr(spec, "loader", None)
        if loader is not None and hasattr(loader, "exec_module"):
            loader.exec_module = functools.partial(_exec_without_check, loader, loader.exec_module)
        return spec


def _exec_without_check(loader, run, module) -> None:
    from numba.np import linalg

    check = getattr(linalg, "ensure_blas", None)
    if check is not None:
        linalg.ensure_blas = _no_check
    try:
        run(module)
    finally:
        vars(loader).pop("exec_module", None)  # the loader's own method again
        if check is not None:
            linalg.ensure_blas = check
            if vars(module).get("ensure_blas") is _no_check:
                module.ensure_blas = check


def _no_check() -> None:
    """numba's BLAS check while its array library is imported (:func:`defer_blas_check`)."""


def _caches(module) -> list[Cache]:
    """The caches of the kernels ``module`` defines (``cache=True``)."""
    out = []
    for value in vars(module).values():
        cache = getattr(value, "_cache", None)
        py_func = getattr(value, "py_func", None)
        if isinstance(cache, Cache) and getattr(py_func, "__module__", None) == module.__name__:
            out.append(cache)
    return out


def _digest(name: str, modules: dict[str, Path], graph: dict[str, set[str]]) -> str:
    """sha256 of the sources of ``name`` and of every package module it imports, directly or not."""
    seen, todo = set(), [name]
    while todo:
        m = todo.pop()
        if m not in seen and m in modules:
            seen.add(m)
            if m not in graph:
                graph[m] = _imports(m, modules[m], modules)
            todo.extend(graph[m])
    h = hashlib.sha256()
    for m in sorted(seen):
        h.update(m.encode() + b"\0" + modules[m].read_bytes() + b"\0")
    return h.hexdigest()


_FROM = re.compile(r"^[ \t]*from[ \t]+(\.*)([\w.]*)[ \t]+import[ \t]+(\([^)]*\)|[^\n#;]*)", re.M)
_IMPORT = re.compile(r"^[ \t]*import[ \t]+([\w., \t]+)", re.M)


def _imports(name: str, path: Path, modules: dict[str, Path]) -> set[str]:
    """The package modules the source of ``name`` imports, anywhere in it (read
    line by line: a line of a docstring that looks like an import adds a module
    to the digest, which only makes it stricter)."""
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    text = path.read_text()
    found = {m.split(" as ")[0].strip() for line in _IMPORT.findall(text) for m in line.split(",")}
    for dots, module, names in _FROM.findall(text):
        base = module
        if dots:
            parts = package.split(".")
            base = ".".join(parts[: len(parts) - len(dots) + 1] + ([module] if module else []))
        taken = [n.split(" as ")[0].strip() for n in names.strip("()").split(",") if n.strip()]
        subs = {f"{base}.{n}" for n in taken} & modules.keys()
        found |= subs if len(subs) == len(taken) else {base, *subs}
    # its own packages are loaded before it, not read by its kernels
    return {m for m in found if m in modules and not name.startswith(m + ".")}


def _write(stamp: Path, digest: str) -> None:
    """Write the digest whole or not at all (another process may read it meanwhile)."""
    tmp = stamp.with_name(f"{stamp.name}.{os.getpid()}.tmp")
    try:
        stamp.parent.mkdir(parents=True, exist_ok=True)
        tmp.write_text(digest)
        os.replace(tmp, stamp)
    except OSError:  # a folder numba cannot write to either: no cache there to keep in step
        tmp.unlink(missing_ok=True)
