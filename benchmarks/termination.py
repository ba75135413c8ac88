"""How soon ``solve`` returns once its termination condition says stop.

For clutter scenes of several sizes and stop times, the condition records
when it first returns true; the latency is the time from then until
``solve`` returns (the search's last batch, the path shortcut and handing the
path to OMPL).  The target is at most 50 ms; the ratio printed is the worst
latency over it.

    python benchmarks/termination.py [--sizes 256,512,1024] [--stops 0.05,0.2,1]
                                     [--planners potential_bfs,rrtconnect] [--seeds 3]

Runs that finish before the stop time (the condition never said stop) are
counted apart and left out of the latencies.
"""

from __future__ import annotations

import argparse
import statistics
import time

TARGET_S = 0.050


def latency(raw: dict, planner_name: str, stop_after: float) -> float | None:
    """Seconds from the condition's first "stop" to the return of ``solve``;
    None when ``solve`` returned before it said stop."""
    from ompl import base as ob

    from omplgrasp.config import parse_config
    from omplgrasp.planners import make_pipeline
    from omplgrasp.problem import build_problem

    cfg = parse_config(raw)
    problem = build_problem(cfg)
    planner = make_pipeline(planner_name, problem.si, {}, orientations=cfg.planner.orientations)
    problem.ss.setPlanner(planner)
    fired = {}
    t0 = time.perf_counter()

    def stop() -> bool:
        now = time.perf_counter()
        if now - t0 >= stop_after:
            fired.setdefault("t", now)
            return True
        return False

    problem.ss.solve(ob.PlannerTerminationCondition(stop))
    end = time.perf_counter()
    return end - fired["t"] if fired else None


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sizes", default="256,512,1024")
    ap.add_argument("--stops", default="0.05,0.2,1.0")
    ap.add_argument("--planners", default="potential_bfs,rrtconnect")
    ap.add_argument("--seeds", type=int, default=3)
    args = ap.parse_args()

    from ompl import util as ou
    from scaling import BASE, scene

    from omplgrasp.warmup import warmup

    ou.setLogLevel(ou.LOG_ERROR)
    warmup()
    worst = 0.0
    print(f"{'planner':>14} {'grid':>6} {'stop s':>7} {'stopped':>8} {'median ms':>10} {'max ms':>8}")
    for name in args.planners.split(","):
        for size in (int(v) for v in args.sizes.split(",")):
            for stop in (float(v) for v in args.stops.split(",")):
                runs = []
                for seed in range(1, args.seeds + 1):
                    raw = scene(size / BASE, 20, seed)
                    raw["planner"]["params"] = {"max_grasps": 10_000} if name == "potential_bfs" else {}
                    runs.append(latency(raw, name, stop))
                stopped = [r for r in runs if r is not None]
                worst = max([worst, *stopped])
                med = f"{1e3 * statistics.median(stopped):.1f}" if stopped else "-"
                top = f"{1e3 * max(stopped):.1f}" if stopped else "-"
                print(
                    f"{name:>14} {size:>6} {stop:>7.2f} {len(stopped):>5}/{len(runs):<2} {med:>10} {top:>8}"
                )
    verdict = "met" if worst <= TARGET_S else "MISSED"
    print(f"worst latency {1e3 * worst:.1f} ms = {worst / TARGET_S:.2f} x the 50 ms target: {verdict}")


if __name__ == "__main__":
    import os
    import sys

    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    main()
