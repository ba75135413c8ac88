"""The first run after a fresh install: ``omplgrasp plan`` with no numba cache.

Each run is a fresh process with its own empty ``NUMBA_CACHE_DIR`` (numba's
cache as a new install has it: nothing compiled), planning a shipped config
(default: the pegs of paper Fig. 3, start far away).  Printed per run: the
process's wall time and its CPU time (user + system; on a busy machine the
wall time grows, the CPU time much less).  With ``--ref PATH`` (another
checkout, e.g. ``git archive`` of an older revision) its runs alternate with
this checkout's; with ``--serial`` so do runs of this checkout compiling in
one process (``OMPLGRASP_COMPILE_JOBS=1``; by default a first run with a CPU
idle compiles the motion kernels in a second process: :mod:`omplgrasp.warmup`),
and with ``--ahead`` this checkout's runs start the second process whatever
the load (``OMPLGRASP_COMPILE_JOBS=2``).
Each line shows the load average before the run.  With ``--kernels`` one more run of this checkout, in this
process, lists the kernels whose compilation took longest (numba's compile
events: seconds each, its callees' own compilation not counted).

    python benchmarks/first_compile.py [--runs 2] [--ref /tmp/ref] [--serial] [--ahead]
                                       [--config paper_fig3_far] [--kernels]
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TARGET = 30.0


def fresh_run(tree: Path, config: str, tmp: Path, extra: dict[str, str]) -> tuple[float, float]:
    """(wall s, CPU s, its children's included) of one ``omplgrasp plan`` from ``tree`` with an
    empty numba cache and ``extra`` in its environment."""
    cache = Path(tempfile.mkdtemp(prefix="numba-cache-", dir=tmp))
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "OMPLGRASP_COMPILE_JOBS")}
    env.update(PYTHONPATH=str(tree), NUMBA_CACHE_DIR=str(cache), **extra)
    cmd = [sys.executable, "-m", "omplgrasp", "plan", str(tree / "configs" / f"{config}.yaml")]
    cmd += ["--json", str(cache / "out.json"), "--quiet"]
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, env=env, cwd=tree, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - t0
    if os.waitstatus_to_exitcode(status) not in (0, 1) or not (cache / "out.json").exists():
        sys.exit(f"first_compile: {' '.join(cmd)} failed")
    return wall, usage.ru_utime + usage.ru_stime


def kernels(config: str, top: int = 15) -> None:
    """Compile in this process (an empty cache) and list the slowest kernels."""
    import numba.core.event as ev

    stack: list[list] = []
    own: dict[str, float] = {}

    class Compiles(ev.Listener):
        def on_start(self, event):
            f = event.data["dispatcher"].py_func
            stack.append([f"{f.__module__}.{f.__qualname__}", time.perf_counter(), 0.0])

        def on_end(self, event):
            name, t0, inner = stack.pop()
            dt = time.perf_counter() - t0
            own[name] = own.get(name, 0.0) + dt - inner
            if stack:
                stack[-1][2] += dt

    ev.register("numba:compile", Compiles())
    sys.path.insert(0, str(ROOT))  # this checkout's package, whatever is installed
    from omplgrasp.cli import main as cli

    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        cli(["plan", str(ROOT / "configs" / f"{config}.yaml"), "--json", f"{tmp}/out.json", "--quiet"])
        total = time.perf_counter() - t0
    print(f"in-process run {total:.1f} s, {len(own)} kernels compiled, {sum(own.values()):.1f} s compiling:")
    for name, s in sorted(own.items(), key=lambda kv: -kv[1])[:top]:
        print(f"  {s:6.2f} s  {name}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--runs", type=int, default=2)
    ap.add_argument("--ref", type=Path, help="another checkout to measure too")
    ap.add_argument("--serial", action="store_true", help="also this checkout compiling in one process")
    ap.add_argument("--ahead", action="store_true", help="this checkout: a second process whatever the load")
    ap.add_argument("--config", default="paper_fig3_far", help="a config of configs/ (default: %(default)s)")
    ap.add_argument("--kernels", action="store_true", help="then list the slowest kernels to compile")
    args = ap.parse_args()
    if args.kernels:
        os.environ["NUMBA_CACHE_DIR"] = tempfile.mkdtemp(prefix="numba-cache-")  # before numba loads
    trees = [("this checkout", ROOT, {"OMPLGRASP_COMPILE_JOBS": "2"} if args.ahead else {})]
    trees += [("serial", ROOT, {"OMPLGRASP_COMPILE_JOBS": "1"})] if args.serial else []
    trees += [("ref", args.ref.resolve(), {})] if args.ref else []
    got: dict[str, list[tuple[float, float]]] = {name: [] for name, *_ in trees}
    with tempfile.TemporaryDirectory(prefix="omplgrasp-first-") as tmp:
        for i in range(args.runs):
            for name, tree, extra in trees:
                load = os.getloadavg()[0]
                wall, cpu = fresh_run(tree, args.config, Path(tmp), extra)
                got[name].append((wall, cpu))
                print(
                    f"run {i + 1} {name:13}: wall {wall:6.1f} s, CPU {cpu:6.1f} s (load {load:.1f})",
                    flush=True,
                )
    for name, runs in got.items():
        wall = statistics.median(w for w, _ in runs)
        cpu = statistics.median(c for _, c in runs)
        print(f"{name:13}: median wall {wall:.1f} s, CPU {cpu:.1f} s (target: wall <= {TARGET:g} s)")
    if args.kernels:
        kernels(args.config)


if __name__ == "__main__":
    main()
