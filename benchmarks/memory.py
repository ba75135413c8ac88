"""Does a long-running process grow?  Resident memory over many plans and re-planned frames.

Plans the clutter scene of ``scaling.py`` (512^2, 20 obstacles, the default
gripper, the paper's planner, first grasp only) ``--plans`` times in this
process with :func:`omplgrasp.plan`, then gives a :class:`omplgrasp.Replanner`
``--frames`` frames in which one box slides across the workspace (so most
frames build a new problem).  Resident memory (``/proc/self/statm``) is read
after a garbage collection, after ``--warm`` plans (allocator pools and
caches filled) and after the last one; the growth between the two is what a
robot's planning process would accumulate.  The number of live
:class:`~omplgrasp.model.GraspModel` objects is printed too (0 or 1 when
nothing leaks).

    python benchmarks/memory.py [--plans 200] [--frames 200] [--size 512] [--warm 5]
"""

from __future__ import annotations

import argparse
import gc
import os
import time

TARGET_MIB = 40.0


def rss_mib() -> float:
    """This process's resident memory now (MiB), after a garbage collection."""
    gc.collect()
    with open("/proc/self/statm") as f:
        pages = int(f.read().split()[1])
    return pages * os.sysconf("SC_PAGE_SIZE") / 2**20


def live_models() -> int:
    from omplgrasp.model import GraspModel

    gc.collect()
    return sum(isinstance(o, GraspModel) for o in gc.get_objects())


def raw_config(size: int) -> dict:
    from omplgrasp.benchmark import clutter_scene

    raw = clutter_scene(1, 20, size=size)
    raw["planner"] = {
        "name": "potential_bfs",
        "time_limit": 10.0,
        "seed": 1,
        "params": {"first_grasp_only": True},
    }
    return raw


def plans(n: int, warm: int, size: int) -> tuple[float, float, float]:
    """RSS after ``warm`` plans, after ``n``, and the seconds they took."""
    import omplgrasp
    from omplgrasp.config import parse_config

    cfg = parse_config(raw_config(size))
    t0 = time.perf_counter()
    start = None
    for i in range(n):
        r = omplgrasp.plan(cfg)
        assert r.status == "exact_solution", r.status
        del r
        if i + 1 == warm:
            start = rss_mib()
    return start, rss_mib(), time.perf_counter() - t0


def frames(n: int, warm: int, size: int) -> tuple[float, float, float, int]:
    """RSS after ``warm`` frames and after ``n`` of a Replanner, the seconds, the frames searched."""
    import omplgrasp
    from omplgrasp.config import parse_config
    from omplgrasp.problem import build_scene

    raw = raw_config(size)
    scene = build_scene(parse_config(raw))
    rp = omplgrasp.Replanner(parse_config(raw))
    t0 = time.perf_counter()
    start, searched = None, 0
    row = slice(size // 2 - 6 - size // 4, size // 2 + 6 - size // 4)
    for i in range(n):
        obstacles = scene.obstacles.copy()
        x = 60 + (7 * i) % (size // 2 - 100)  # a 12-cell box sliding along a row, 7 cells a frame
        obstacles[row, x : x + 12] |= ~scene.target[row, x : x + 12]
        r = rp.plan(target=scene.target, obstacles=obstacles)
        searched += not r.stats["reused"]
        del r
        if i + 1 == warm:
            start = rss_mib()
    end = rss_mib()
    del rp
    return start, end, time.perf_counter() - t0, searched


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--plans", type=int, default=200)
    ap.add_argument("--frames", type=int, default=200)
    ap.add_argument("--size", type=int, default=512)
    ap.add_argument("--warm", type=int, default=5)
    args = ap.parse_args()
    from ompl import util as ou

    ou.setLogLevel(ou.LOG_ERROR)
    print(f"start: RSS {rss_mib():.0f} MiB")
    if args.plans > args.warm:
        a, b, t = plans(args.plans, args.warm, args.size)
        verdict = "ok" if b - a < TARGET_MIB else f"over the {TARGET_MIB:g} MiB target"
        print(
            f"plan() x {args.plans} at {args.size}^2 ({t:.1f} s): RSS {a:.0f} MiB after {args.warm}, "
            f"{b:.0f} MiB after {args.plans}: growth {b - a:+.1f} MiB ({verdict}); "
            f"live models {live_models()}"
        )
    if args.frames > args.warm:
        a, b, t, searched = frames(args.frames, args.warm, args.size)
        print(
            f"Replanner x {args.frames} frames at {args.size}^2 ({t:.1f} s, {searched} searched): RSS "
            f"{a:.0f} MiB after {args.warm}, {b:.0f} MiB after {args.frames}: growth {b - a:+.1f} MiB; "
            f"live models after it {live_models()}"
        )


if __name__ == "__main__":
    main()
