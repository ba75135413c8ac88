"""What the compiled kernels cost per call from Python, in the warm process: the
batch kernels on 100k poses, the per-state calls OMPL's checkers make, a path's
verification and the search loop.  Minimum of 7 repeats each (robust on a busy
machine); run it from two checkouts in turn to compare them.

    python benchmarks/kernel_calls.py [CHECKOUT]
"""

from __future__ import annotations

import sys
import timeit
from pathlib import Path

import numpy as np

ROOT = Path(sys.argv[1]).resolve() if len(sys.argv) > 1 else Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT), str(ROOT / "benchmarks")]


def best(fn, number: int = 1, repeat: int = 7) -> float:
    fn()
    return min(timeit.repeat(fn, number=number, repeat=repeat)) / number


def main() -> None:
    from ompl import util as ou

    ou.setLogLevel(ou.LOG_ERROR)
    import bench_planner

    from omplgrasp.config import load_config
    from omplgrasp.motion import verify_path
    from omplgrasp.problem import build_problem
    from omplgrasp.warmup import warmup

    warmup()
    p = build_problem(load_config(ROOT / "configs" / "paper_fig3_far.yaml"))
    h, w = p.scene.shape
    rng = np.random.default_rng(0)
    n = 100_000
    x, y = rng.uniform(0, w - 1, n), rng.uniform(0, h - 1, n)
    qs = np.column_stack([x, y, rng.uniform(-np.pi, np.pi, n), rng.uniform(0, 60, n)])
    q, q2 = (100.0, 120.0, 0.3, 40.0), (104.0, 121.0, 0.35, 40.0)
    s1, s2 = p.state(q), p.state(q2)
    path = np.array([[40.0 + i, 40.0 + 0.5 * i, 0.01 * i, 40.0] for i in range(60)])
    out = {
        "codes 100k ms": best(lambda: p.collider.codes(qs)) * 1e3,
        "values 100k ms": best(lambda: p.potential.values(qs)) * 1e3,
        "close_many 2k ms": best(lambda: p.checker.close_many(qs[:2000])) * 1e3,
        "isValid us": best(lambda: p.si.isValid(s1), 20000) * 1e6,
        "checkMotion us": best(lambda: p.si.checkMotion(s1, s2), 20000) * 1e6,
        "check us": best(lambda: p.checker.check(q), 5000) * 1e6,
        "value us": best(lambda: p.potential.value(q), 20000) * 1e6,
        "verify_path ms": best(lambda: verify_path(p, path), 20) * 1e3,
        "search kevals/s": max(bench_planner.search_throughput(1.0) for _ in range(3)) / 1e3,
    }
    print(f"{ROOT}: " + ", ".join(f"{k} {v:.2f}" for k, v in out.items()))


if __name__ == "__main__":
    main()
