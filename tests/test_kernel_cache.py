"""numba's caches follow every source a kernel reads (:mod:`omplgrasp.kernelcache`).

A package of two modules: ``a.f`` inlines ``b.g``.  Changing ``b`` alone leaves
``a``'s cache looking valid to numba; :func:`omplgrasp.kernelcache.refresh`
empties it, so the next call runs the new ``g``.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

MODULE = Path(__file__).resolve().parents[1] / "omplgrasp" / "kernelcache.py"

A = """import numba
from .b import g


@numba.njit(cache=True)
def f(x):
    return g(x)
"""

B = """import numba


@numba.njit(cache=True, inline="always")
def g(x):
    return x + {step}
"""

# kernelcache alone (it imports nothing of omplgrasp): a process that loads it needs no package
RUN = """import importlib.util, sys
sys.path.insert(0, {root!r})
spec = importlib.util.spec_from_file_location("kernelcache", {module!r})
kernelcache = importlib.util.module_from_spec(spec)
spec.loader.exec_module(kernelcache)
import kpkg.a
print(kernelcache.refresh("kpkg") if {refresh} else [])
print(kpkg.a.f(1.0), kpkg.a.f.stats.cache_hits.most_common(1))
"""


def _run(root, refresh: bool = True) -> tuple[list, float, bool]:
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}  # the caches beside the sources
    done = subprocess.run(
        [sys.executable, "-c", RUN.format(root=str(root), module=str(MODULE), refresh=refresh)],
        capture_output=True,
        text=True,
        timeout=600,
        env=env,
    )
    assert done.returncode == 0, done.stderr
    flushed, line = done.stdout.strip().splitlines()
    value, hits = line.split(" ", 1)
    return eval(flushed), float(value), hits != "[]"


def test_a_change_to_an_inlined_source_refreshes_the_cache(tmp_path):
    pkg = tmp_path / "kpkg"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "a.py").write_text(A)
    (pkg / "b.py").write_text(B.format(step="1.0"))

    assert _run(tmp_path) == (["kpkg.a", "kpkg.b"], 2.0, False)  # no digest yet; compiled
    assert _run(tmp_path) == ([], 2.0, True)  # unchanged: loaded from the cache

    (pkg / "b.py").write_text(B.format(step="20.0"))
    assert _run(tmp_path, refresh=False)[1:] == (2.0, True)  # numba alone: a's old code
    assert _run(tmp_path) == (["kpkg.a", "kpkg.b"], 21.0, False)  # refreshed: compiled anew
    assert _run(tmp_path) == ([], 21.0, True)


def test_importing_the_package_leaves_its_caches_in_step():
    """``import omplgrasp`` refreshes before any kernel runs: a second look finds nothing to do."""
    code = "from omplgrasp import kernelcache\nprint(kernelcache.refresh())\n"
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=600)
    assert done.stdout.strip() == "[]", done.stderr


def test_numba_starts_without_scipy_linalg_and_still_calls_blas():
    """:func:`omplgrasp.kernelcache.defer_blas_check`: the package's kernels run without numba
    importing scipy.linalg; a kernel calling ``np.dot`` still compiles and imports it."""
    code = (
        "import sys\nimport numpy as np\nimport numba\nimport omplgrasp\n"
        "from omplgrasp.warmup import warmup\nwarmup()\n"
        "from numba.np import arraymath, linalg\n"
        "restored = arraymath.ensure_blas is linalg.ensure_blas\n"
        "print('scipy.linalg' in sys.modules, restored, arraymath._HAVE_BLAS)\n"
        "dot = numba.njit(lambda a, b: np.dot(a, b))\n"
        "print(dot(np.ones(3), np.arange(3.0)), 'scipy.linalg' in sys.modules)\n"
    )
    assert _printed(code) == ["False", "True", "True", "3.0", "True"]


def test_the_warm_up_loads_the_guides_kernels_only_for_a_guided_config():
    """A config with the paper's potential does not pay for loading the navigation guide's
    kernels; the default potential (``combined``) has them loaded before the clock starts."""
    code = (
        "from omplgrasp import navwave\n"
        "from omplgrasp.config import parse_config\n"
        "from omplgrasp.warmup import guided_config, warmup\n"
        "raw = {'scene': {'polygons': {'shape': [60, 60], 'target': [[20, 20], [30, 20], [30, 30]]}},\n"
        "       'gripper': {'finger_length': 10, 'finger_thickness': 2, 'palm_thickness': 2,\n"
        "                   'max_opening': 20}, 'start': 'auto', 'planner': {'name': 'potential_bfs'}}\n"
        "paper = {**raw, 'planner': {'name': 'potential_bfs', 'params': {'potential': 'paper'}}}\n"
        "print(guided_config(parse_config(raw)), guided_config(parse_config(paper)))\n"
        "warmup(guided_config(parse_config(paper)))\n"
        "print(len(navwave._flood.signatures))\n"
        "warmup(guided_config(parse_config(raw)))\n"
        "print(len(navwave._flood.signatures) > 0)\n"
    )
    assert _printed(code) == ["True", "False", "0", "True"]


def _printed(code: str) -> list[str]:
    """The words a fresh process running ``code`` prints (it must end well)."""
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-3000:]
    return done.stdout.split()


def test_which_configs_the_warm_up_calls_guided():
    from omplgrasp.config import parse_config
    from omplgrasp.warmup import guided_config

    raw = {
        "scene": {"polygons": {"shape": [60, 60], "target": [[20, 20], [30, 20], [30, 30]]}},
        "gripper": {"finger_length": 10, "finger_thickness": 2, "palm_thickness": 2, "max_opening": 20},
        "start": "auto",
    }

    def guided(planner: dict) -> bool:
        return guided_config(parse_config({**raw, "planner": planner}))

    assert guided({"name": "potential_bfs"})  # the default potential, combined
    assert guided({"name": "potential_bfs", "params": {"potential": "navigation"}})
    assert not guided({"name": "potential_bfs", "params": {"potential": "paper"}})
    assert not guided({"name": "rrtconnect"})
    assert not guided({"name": "antipodal_rrtconnect"})
