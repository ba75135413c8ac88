"""Grasp quality: the paper's planner against the best reachable grasp of a finer lattice.

For every scene of a suite (and, with ``--extra``, two scenes made here: a
ragged polygon in clutter and scikit-image's horse silhouette with a small
gripper):

- ``lattice``: the focus distance of the best stable grasp of an exhaustive
  lattice finer than any the planner uses (144 orientations, 0.5-cell lines, 3
  openings; a lower bound: it may be unreachable);
- ``reach``: the best *reachable* one (candidates in rank order, each
  pre-grasp planned to alone with RRTConnect for 1 s, until one is reached);
- ``ours``: the median over seeds of the focus distance of ``grasps[0]`` of
  ``potential_bfs`` (its default potential, or ``--potential``), and whether it
  lies within the target's tolerance,
  ``max(3 cells, 10% of the target's equivalent radius)``, of ``reach``;
- the median over seeds of the median ``overlap`` and ``robust`` of the
  returned grasps, the time to the first grasp and the whole time.

    python benchmarks/grasp_quality.py [configs/bench_suite.yaml] [--seeds 3] [--extra]
        [--tree PATH] [--potential paper] [--set gripper.friction=0.3 ...]

``--tree PATH`` imports ``omplgrasp`` from another checkout (say, a
``git worktree`` of an older commit) to measure it the same way.
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def best_reachable(problem, tries: int = 40, seconds: float = 1.0):
    """``(best lattice focus distance, best reachable one)``; None where there is none."""
    from ompl import base as ob
    from ompl import geometric as og

    from omplgrasp.candidates import enumerate_lattice
    from omplgrasp.ompl.goal import pregrasp_goal

    focus = problem.fields.focus
    cands = enumerate_lattice(problem.checker, focus, orientations=144, spacing=0.5, openings=3).candidates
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


def extra_scenes(folder: Path) -> list[dict]:
    """A ragged polygon among clutter, and the horse silhouette with a small gripper."""
    import numpy as np

    rng = np.random.default_rng(7)
    angles = np.sort(rng.uniform(0, 2 * math.pi, 23))
    radii = rng.uniform(18, 34, len(angles))
    ragged = [[float(120 + r * math.cos(a)), float(120 + r * math.sin(a))] for a, r in zip(angles, radii)]
    obstacles = []
    while len(obstacles) < 14:
        x, y = rng.uniform(10, 230, 2)
        if math.hypot(x - 120, y - 120) < 55 or math.hypot(x - 20, y - 120) < 40:
            continue
        s = rng.uniform(5, 10)
        obstacles.append([[x - s, y - s], [x + s, y - s], [x + s, y + s], [x - s, y + s]])
    gripper = {"finger_length": 24, "finger_thickness": 5, "palm_thickness": 6, "max_opening": 44}
    scenes = [
        {
            "name": "ragged",
            "raw": {
                "scene": {"polygons": {"shape": [240, 240], "target": ragged, "obstacles": obstacles}},
                "gripper": gripper,
                "start": [22.0, 120.0, -math.pi / 2, 44.0],  # the fingertips point to +x
            },
        }
    ]
    try:
        import cv2
        from skimage import data
    except ImportError:
        return scenes
    horse = (~data.horse()).astype(np.uint8) * 255  # the horse is dark on white
    horse = cv2.resize(horse, (horse.shape[1] // 2, horse.shape[0] // 2), interpolation=cv2.INTER_NEAREST)
    h, w = horse.shape
    canvas = np.zeros((h + 80, w + 80), np.uint8)
    canvas[40 : 40 + h, 40 : 40 + w] = horse
    path = folder / "horse.png"
    cv2.imwrite(str(path), canvas)
    scenes.append(
        {
            "name": "horse",
            "raw": {
                "scene": {"target_mask": str(path), "target": {"select": "largest"}},
                "gripper": {
                    "finger_length": 16,
                    "finger_thickness": 4,
                    "palm_thickness": 5,
                    "max_opening": 30,
                },
                "start": [30.0, 30.0, -math.pi / 2, 30.0],
            },
        }
    )
    return scenes


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("suite", nargs="?", default=str(ROOT / "configs" / "bench_suite.yaml"))
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--extra", action="store_true", help="add the ragged polygon and the horse")
    ap.add_argument("--only", nargs="*", help="scene names to run")
    ap.add_argument("--tree", help="import omplgrasp from this checkout")
    ap.add_argument("--potential", help="planner.params.potential of the plans (default: the planner's)")
    ap.add_argument("--set", nargs="*", default=[], metavar="KEY=VALUE", help="overrides, e.g. a.b=1")
    args = ap.parse_args()
    if args.tree:
        sys.path.insert(0, str(Path(args.tree).resolve()))
    from ompl import util as ou

    import omplgrasp
    from omplgrasp.benchmark import load_suite
    from omplgrasp.config import parse_config
    from omplgrasp.plan import plan
    from omplgrasp.problem import build_problem

    print(f"omplgrasp from {Path(omplgrasp.__file__).parent}")
    ou.setLogLevel(ou.LOG_ERROR)
    suite = load_suite(args.suite)
    tmp = tempfile.TemporaryDirectory()
    scenes = list(suite["scenes"]) + (extra_scenes(Path(tmp.name)) if args.extra else [])
    if args.only:
        scenes = [s for s in scenes if s["name"] in args.only]
    head = (
        f"{'scene':11} {'lattice':>7} {'reach':>6} {'ours':>6} {'tol':>5} {'met':>4} "
        f"{'overlap':>7} {'robust':>6} {'first_s':>7} {'time_s':>6}  status"
    )
    print(head)

    def med(values):
        values = [v for v in values if v is not None]
        return statistics.median(values) if values else None

    def f(v, fmt="g"):
        return "-" if v is None else format(v, fmt)

    import copy

    import yaml

    from omplgrasp.config import set_key

    for scene in scenes:
        raw = copy.deepcopy(scene["raw"])
        for item in args.set:
            key, _, value = item.partition("=")
            set_key(raw, key, yaml.safe_load(value))
        problem = build_problem(parse_config(raw))
        area = int(problem.scene.target.sum())
        tol = max(3.0, 0.1 * math.sqrt(area / math.pi))
        lower, reach = best_reachable(problem)
        best, overlap, robust, first, took, statuses = [], [], [], [], [], []
        for seed in range(1, args.seeds + 1):
            r = dict(raw)
            r["planner"] = {"name": "potential_bfs", "time_limit": suite["time_limit"], "seed": seed}
            if args.potential:
                r["planner"]["params"] = {"potential": args.potential}
            res = plan(parse_config(r))
            statuses.append(res.status)
            took.append(res.stats["time_s"])
            if res.grasps:
                best.append(res.grasps[0].focus_distance)
                overlap.append(statistics.median(g.overlap for g in res.grasps))
                q = [getattr(g, "quality", None) for g in res.grasps]
                if all(x is not None and x.robust is not None for x in q):
                    robust.append(statistics.median(x.robust for x in q))
                first.append(res.stats["first_grasp_s"])
        ours = med(best)
        met = "-" if ours is None or reach is None else ("yes" if ours <= reach + tol else "no")
        print(
            f"{scene['name']:11} {f(lower):>7} {f(reach):>6} {f(ours):>6} {tol:5.1f} {met:>4} "
            f"{f(med(overlap), '.1f'):>7} {f(med(robust), '.2f'):>6} {f(med(first), '.3f'):>7} "
            f"{f(med(took), '.2f'):>6}  {','.join(sorted(set(statuses)))}",
            flush=True,
        )


if __name__ == "__main__":
    main()
