"""Start-up: what a whole ``omplgrasp plan`` process costs against a process
that only imports the dependencies, measured in the same run.

Cases, each a fresh process, run in turn ``--repeats`` times (median seconds):

* ``imports``: ``python -c "import numpy, cv2, shapely, fcl, ompl"``, the reference;
* ``numba``: ``python -c "import numba"``;
* ``numba kernel``: import numba and call one tiny kernel from numba's cache
  (what a process that runs any cached numba kernel pays);
* ``kernel, no BLAS check``: the same after
  :func:`omplgrasp.kernelcache.defer_blas_check` (loaded alone, not the
  package), as ``import omplgrasp`` does: numba's start without its import of
  scipy.linalg, the floor of a process that runs a cached kernel;
* ``import omplgrasp``;
* ``plan``: ``python -m omplgrasp plan`` on a shipped cluttered config (the
  pegs of paper Fig. 3, start far away), first grasp only, ``--json`` and no
  picture; ``plan + png``: the same with ``--png``.

Each line gives the median wall time, its ratio to ``imports``, and the
median CPU time (user + system; on a busy machine the wall time grows, the
CPU time much less) and its ratio; the target is a ``plan`` within 3
times ``imports``.  For the plans, ``warmup_s`` (loading the compiled kernels,
from the result JSON) is shown too.  With ``--ref PATH`` (another checkout,
e.g. a ``git worktree`` of an older revision) the omplgrasp cases also run
from there, alternating with this checkout, and the ratio new / ref is printed.
Every case runs once unmeasured first (numba's cache is built then, and
Python's bytecode: the processes run without ``PYTHONDONTWRITEBYTECODE``, as
an installed package has its bytecode; ``--source`` keeps the variable, and
every omplgrasp module is then compiled from source in every process).

    python benchmarks/startup.py [--repeats 7] [--ref /tmp/startup-ref] [--config paper_fig3_far] [--source]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TARGET = 3.0
FIRST_GRASP = "planner.params.first_grasp_only=true"

KERNEL = """
import numba


@numba.njit(cache=True, nogil=True)
def total(a):
    s = 0.0
    for v in a:
        s += v
    return s
"""


# omplgrasp.kernelcache alone: it imports nothing of the package
NO_BLAS_CHECK = """import importlib.util, numpy
spec = importlib.util.spec_from_file_location("kernelcache", {module!r})
kernelcache = importlib.util.module_from_spec(spec)
spec.loader.exec_module(kernelcache)
kernelcache.defer_blas_check()
import startup_kernel
startup_kernel.total(numpy.ones(3))
"""


def timed(cmd: list[str], env: dict, cwd: Path) -> tuple[float, float]:
    """(wall s, CPU s) of a process running ``cmd``."""
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, env=env, cwd=cwd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    _, _, usage = os.wait4(proc.pid, 0)
    return time.perf_counter() - t0, usage.ru_utime + usage.ru_stime


def cases(tree: Path, tag: str, config: str, tmp: Path) -> list[tuple[str, list[str], Path | None]]:
    """(name, command, result JSON or None) of the omplgrasp cases run from ``tree``."""
    py = sys.executable
    plan = [py, "-m", "omplgrasp", "plan", str(tree / "configs" / f"{config}.yaml"), "--set", FIRST_GRASP]
    out = tmp / f"{tag}.json"
    return [
        (f"import omplgrasp{tag}", [py, "-c", "import omplgrasp"], None),
        (f"plan{tag}", [*plan, "--json", str(out), "--quiet"], out),
        (f"plan + png{tag}", [*plan, "--json", str(out), "--png", str(tmp / f"{tag}.png"), "--quiet"], out),
    ]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--ref", type=Path, help="another checkout to measure too (its omplgrasp cases)")
    ap.add_argument("--config", default="paper_fig3_far", help="a config of configs/ (default: %(default)s)")
    ap.add_argument("--source", action="store_true", help="keep PYTHONDONTWRITEBYTECODE (no bytecode)")
    args = ap.parse_args()

    with tempfile.TemporaryDirectory(prefix="omplgrasp-startup-") as tmp_name:
        tmp = Path(tmp_name)
        (tmp / "kernel").mkdir()
        (tmp / "kernel" / "startup_kernel.py").write_text(KERNEL)
        py = sys.executable
        drop = {"PYTHONPATH"} | (set() if args.source else {"PYTHONDONTWRITEBYTECODE"})
        base = {k: v for k, v in os.environ.items() if k not in drop}
        trees = [("", ROOT)] + ([(" (ref)", args.ref.resolve())] if args.ref else [])
        runs = [
            ("imports", [py, "-c", "import numpy, cv2, shapely, fcl, ompl"], None, base, ROOT),
            ("numba", [py, "-c", "import numba"], None, base, ROOT),
            (
                "numba kernel",
                [py, "-c", "import numpy, startup_kernel; startup_kernel.total(numpy.ones(3))"],
                None,
                {**base, "PYTHONPATH": str(tmp / "kernel")},
                ROOT,
            ),
            (
                "kernel, no BLAS check",
                [py, "-c", NO_BLAS_CHECK.format(module=str(ROOT / "omplgrasp" / "kernelcache.py"))],
                None,
                {**base, "PYTHONPATH": str(tmp / "kernel")},
                ROOT,
            ),
        ]
        for tag, tree in trees:
            env = {**base, "PYTHONPATH": str(tree)}
            runs += [(name, cmd, out, env, tree) for name, cmd, out in cases(tree, tag, args.config, tmp)]

        for _name, cmd, _out, env, cwd in runs:  # unmeasured: numba's cache is built here
            timed(cmd, env, cwd)
        seconds: dict[str, list[float]] = {name: [] for name, *_ in runs}
        cpus: dict[str, list[float]] = {name: [] for name, *_ in runs}
        warmups: dict[str, list[float]] = {name: [] for name, *_ in runs}
        for _ in range(args.repeats):
            for name, cmd, out, env, cwd in runs:
                if out is not None and out.exists():
                    out.unlink()
                wall, cpu = timed(cmd, env, cwd)
                seconds[name].append(wall)
                cpus[name].append(cpu)
                if out is not None:
                    if not out.exists():
                        sys.exit(f"startup: {name}: no result JSON written ({' '.join(cmd)})")
                    warmups[name].append(json.loads(out.read_text())["stats"].get("warmup_s", float("nan")))

    med = {name: statistics.median(v) for name, v in seconds.items()}
    cpu = {name: statistics.median(v) for name, v in cpus.items()}
    ref, cref = med["imports"], cpu["imports"]
    bytecode = "modules compiled from source" if args.source else "bytecode cached"
    print(f"config {args.config}, first grasp only; median of {args.repeats} fresh processes ({bytecode})")
    print(f"load average {' '.join(f'{v:.1f}' for v in os.getloadavg())} at the end")
    x = "x imports"
    print(f"| {'case':<24} | {'s':>6} | {x:>9} | {'CPU s':>6} | {x:>9} | {'warmup_s':>8} |")
    print(f"|{'-' * 26}|{'-' * 8}|{'-' * 11}|{'-' * 8}|{'-' * 11}|{'-' * 10}|")
    for name in seconds:
        w = f"{statistics.median(warmups[name]):.3f}" if warmups[name] else "-"
        print(
            f"| {name:<24} | {med[name]:6.3f} | {med[name] / ref:9.2f} "
            f"| {cpu[name]:6.3f} | {cpu[name] / cref:9.2f} | {w:>8} |"
        )
    if args.ref:
        for name in ("import omplgrasp", "plan", "plan + png"):
            print(f"{name}: new / ref = {med[name] / med[name + ' (ref)']:.2f}")
    ratio = med["plan"] / ref
    verdict = "met" if ratio <= TARGET else "missed"
    print(f"target: plan within {TARGET:g}x imports: {verdict} ({ratio:.2f}x; CPU {cpu['plan'] / cref:.2f}x)")
    floor = med["kernel, no BLAS check"] / ref
    print(f"floor while numba runs a kernel: kernel, no BLAS check = {floor:.2f}x imports")


if __name__ == "__main__":
    main()
