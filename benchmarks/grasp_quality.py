"""Grasp quality: the paper's planner against the best reachable grasp of the enumeration.

For every scene of a suite: the focus distance of the best grasp on the
enumeration lattice (a lower bound: it may be unreachable), of the best
*reachable* one (candidates in rank order, each pre-grasp planned to alone
with RRTConnect, until one is reached), and the median over seeds of the
best grasp ``potential_bfs`` returns; the ratio is planner / best reachable.

    python benchmarks/grasp_quality.py [configs/bench_suite.yaml] [--seeds 5]
"""

from __future__ import annotations

import argparse
import statistics
from pathlib import Path

from ompl import base as ob
from ompl import geometric as og
from ompl import util as ou

from omplgrasp.benchmark import load_suite
from omplgrasp.candidates import enumerate_grasps
from omplgrasp.config import parse_config
from omplgrasp.ompl.goal import pregrasp_goal
from omplgrasp.plan import plan
from omplgrasp.problem import build_problem

ROOT = Path(__file__).resolve().parents[1]


def best_reachable(raw: dict, tries: int = 40, seconds: float = 1.0):
    problem = build_problem(parse_config(raw))
    cands = enumerate_grasps(problem.checker, problem.fields.focus)
    if not cands:
        return None, None
    seen = set()
    for c in cands:
        key = tuple(round(v, 3) for v in c.pregrasp)
        if key in seen:
            continue
        seen.add(key)
        if len(seen) > tries:
            break
        ss = og.SimpleSetup(problem.si)
        ss.setStartState(problem.state(problem.start))
        ss.setGoal(pregrasp_goal(problem.si, problem.grasp_space, [c.pregrasp]))
        ss.setPlanner(og.RRTConnect(problem.si))
        ss.solve(ob.timedPlannerTerminationCondition(seconds))
        if ss.getProblemDefinition().hasExactSolution():
            return cands[0].focus_distance, c.focus_distance
    return cands[0].focus_distance, None


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("suite", nargs="?", default=str(ROOT / "configs" / "bench_suite.yaml"))
    ap.add_argument("--seeds", type=int, default=5)
    args = ap.parse_args()
    ou.setLogLevel(ou.LOG_ERROR)
    suite = load_suite(args.suite)
    print(f"{'scene':12} {'lattice best':>12} {'best reachable':>14} {'potential_bfs':>13} {'ratio':>6}")
    for scene in suite["scenes"]:
        raw = scene["raw"]
        lower, reach = best_reachable(raw)
        ours = []
        for seed in range(1, args.seeds + 1):
            r = dict(raw)
            r["planner"] = {"name": "potential_bfs", "time_limit": suite["time_limit"], "seed": seed}
            res = plan(parse_config(r))
            if res.grasps:
                ours.append(res.grasps[0].focus_distance)
        med = statistics.median(ours) if ours else None

        def f(v):
            return "-" if v is None else f"{v:g}"

        if med is None or reach is None:
            ratio = "-"
        elif reach == 0:
            ratio = "1.00" if med == 0 else "inf"
        else:
            ratio = f"{med / reach:.2f}"
        print(f"{scene['name']:12} {f(lower):>12} {f(reach):>14} {f(med):>13} {ratio:>6}")


if __name__ == "__main__":
    main()
