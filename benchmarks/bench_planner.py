"""Speed of the paper's planner.

1. Configuration evaluations per second: footprint test on the grid plus the
   control-point potentials, in the compiled batch kernels and inside the
   planner's search (neighbour evaluations counted by the planner).
2. Time to the first stable grasp on the shipped peg scenes (fields
   included), median over seeds after warm-up, against the classical
   two-phase pipeline (grasp enumeration + RRTConnect) measured in the same
   run: the ratio is what the figures are about.

    python benchmarks/bench_planner.py [--seeds 10]
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import numpy as np
from ompl import util as ou

from omplgrasp.config import load_config
from omplgrasp.plan import plan
from omplgrasp.problem import build_problem
from omplgrasp.warmup import warmup

ROOT = Path(__file__).resolve().parents[1]
SCENES = ["paper_fig3_over", "paper_fig3_far", "paper_fig3_other"]


def batch_throughput(n: int = 200_000) -> float:
    cfg = load_config(ROOT / "configs" / "paper_fig3_far.yaml")
    problem = build_problem(cfg)
    h, w = problem.scene.shape
    rng = np.random.default_rng(0)
    qs = np.column_stack(
        [
            rng.uniform(0, w - 1, n),
            rng.uniform(0, h - 1, n),
            rng.uniform(-np.pi, np.pi, n),
            rng.uniform(0, 60, n),
        ]
    )
    problem.collider.codes(qs[:10])
    problem.potential.values(qs[:10])
    t0 = time.perf_counter()
    problem.collider.codes(qs)
    problem.potential.values(qs)
    return n / (time.perf_counter() - t0)


def search_throughput(seconds: float = 2.0) -> float:
    """Neighbour evaluations per second of the search itself: a 320x320 scene
    whose target is walled in, so the search only expands (no grasp exists)."""
    import shapely

    from omplgrasp.config import parse_config

    ring = shapely.box(110, 110, 210, 210).difference(shapely.box(116, 116, 204, 204))
    # a one-cell slit: free space leaks in (no up-front proof of infeasibility), the gripper does not
    ring = ring.difference(shapely.box(159.5, 100, 160.5, 120))
    cfg = parse_config(
        {
            "scene": {
                "polygons": {
                    "shape": [320, 320],
                    "target": shapely.box(150, 140, 170, 180).wkt,
                    "obstacles": [ring.wkt, shapely.box(40, 230, 90, 240).wkt],
                }
            },
            "start": [40, 40, 0.0, 60],
            # the paper's search alone: without the best-grasp phase (which would try to join and
            # connect) and the navigation guide
            "planner": {
                "name": "potential_bfs",
                "time_limit": seconds,
                "params": {"best_grasp": False, "potential": "paper"},
            },
        }
    )
    r = plan(cfg)
    return r.stats["evaluations"] / (r.stats["time_s"] - r.stats["fields_s"])


def first_grasp(name: str, planner: str, seeds: int) -> list[float]:
    times = []
    for seed in range(1, seeds + 1):
        cfg = load_config(
            ROOT / "configs" / f"{name}.yaml",
            overrides={
                "planner.name": planner,
                "planner.seed": seed,
                "planner.time_limit": 10.0,
                "planner.params": {},
            },
        )
        r = plan(cfg)
        times.append(r.stats["first_grasp_s"] if r.stats["first_grasp_s"] is not None else float("inf"))
    return times


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seeds", type=int, default=10)
    args = ap.parse_args()
    ou.setLogLevel(ou.LOG_ERROR)
    print(f"warm-up (kernels compiled or loaded once per process): {warmup():.2f} s")
    print(
        f"batch kernels: {batch_throughput() / 1e3:.0f}k configuration evaluations/s (footprint + potential)"
    )
    print(f"search loop:   {search_throughput() / 1e3:.0f}k neighbour evaluations/s (motion checks included)")
    print(f"{'scene':18} {'potential_bfs s':>15} {'two-phase RRTConnect s':>23} {'ratio':>7}")
    for name in SCENES:
        ours = first_grasp(name, "potential_bfs", args.seeds)
        ref = first_grasp(name, "rrtconnect", args.seeds)
        mo, mr = statistics.median(ours), statistics.median(ref)
        print(f"{name:18} {mo:>15.3f} {mr:>23.3f} {mo / mr:>7.2f}")
    print("times: median time to the first stable grasp with a valid path, fields included")


if __name__ == "__main__":
    main()
