"""The guided search (``potential: navigation`` and ``combined``) does not stall short
of the best grasp the navigation function reaches (issue 21).

Where the guided best-first search meets a local minimum of the guided potential
(its lattice steps are not the bitmap's cells), or joins a goal cell of a grasp
worse than the best reachable one, it descends the navigation function
(:meth:`NavigationGuide.descent <omplgrasp.planners.guide.NavigationGuide.descent>`,
every motion checked exactly and counted in ``validity_checks``) and joins the best
level's grasp.  Scenes built here: clutter around a box at 256² (the search joined
worse goal cells and ended 7 cells from the best reachable grasp), and a thick part
among debris at 512² (the search met 6-9 local minima and ended 9 cells from it).
Every returned path is free by FCL at every quarter cell of footprint travel.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
from shapely import affinity
from support import fcl_collisions
from test_fuzz import check_result

from omplgrasp.collision import GridCollider
from omplgrasp.config import parse_config
from omplgrasp.plan import run_problem
from omplgrasp.planners import guided
from omplgrasp.planners.guide import NavigationGuide
from omplgrasp.problem import build_problem

SMALL = {"finger_length": 20, "finger_thickness": 6, "palm_thickness": 6, "min_opening": 0, "max_opening": 50}
#: benchmarks/nav_scenes.py's "mid" gripper
MID = {"finger_length": 30, "finger_thickness": 6, "palm_thickness": 8, "min_opening": 0, "max_opening": 50}


def _square(x: float, y: float, s: float) -> list[list[float]]:
    return [[x - s, y - s], [x + s, y - s], [x + s, y + s], [x - s, y + s]]


def clutter(seed: int, size: int, n: int, part: tuple[float, float], gripper: dict) -> dict:
    """A box ``part`` (width, height) turned 20 degrees at the centre of a ``size``²
    scene, ``n`` squares of debris around it (none near it or the start), ``gripper``."""
    rng = np.random.default_rng(seed)
    c = size / 2
    w, h = part
    box = affinity.rotate(shapely.box(c - w / 2, c - h / 2, c + w / 2, c + h / 2), 20, origin=(c, c))
    obstacles = []
    margin = 4 if size > 256 else 0  # (benchmarks/nav_scenes.py's debris512 keeps them 4 farther)
    while len(obstacles) < n:
        x, y = rng.uniform(8, size - 8, 2)
        if math.hypot(x - c, y - c) < 44 + margin or math.hypot(x - c, y - 24) < 36 + margin:
            continue
        obstacles.append(_square(x, y, rng.uniform(3, 7)))
    target = [list(p) for p in box.exterior.coords[:-1]]
    return {
        "scene": {"polygons": {"shape": [size, size], "target": target, "obstacles": obstacles}},
        "gripper": gripper,
        "start": [c, 24.0, 0.0, 50.0],
    }


#: clutter at 256² where the guided search joined worse goal cells and stopped at 7
BOX_256 = (4, 256, 40, (30.0, 20.0), SMALL)
#: the thick part among debris at 512² (benchmarks/nav_scenes.py's debris512) where it stalled
DEBRIS_512 = (5, 512, 160, (44.0, 30.0), MID)


def plan_guided(scene: tuple, potential: str, seed: int = 1):
    raw = clutter(*scene)
    raw["planner"] = {
        "name": "potential_bfs",
        "params": {"potential": potential},
        "time_limit": 20,
        "seed": seed,
    }
    cfg = parse_config(raw)
    problem = build_problem(cfg)
    return problem, run_problem(problem, cfg)


def tolerance(problem) -> float:
    """The stop rule's tolerance: max(3 cells, 10% of the target's equivalent radius)."""
    return max(3.0, 0.1 * math.sqrt(float(problem.scene.target.sum()) / math.pi))


def check_reached(problem, res) -> None:
    """Solved, grasps[0] within the tolerance of the guide's best reachable grasp, the
    grasps stable and the path free on the grid and by FCL at fine steps."""
    assert res.solved, res.reason
    best = res.stats["nav_best"]
    assert best is not None
    assert res.stats.get("nav_reached") is True
    assert res.grasps[0].focus_distance <= best + tolerance(problem), (res.grasps[0].focus_distance, best)
    check_result(problem, res)
    assert fcl_collisions(problem, np.asarray(res.path), 0.25) == []


@pytest.mark.parametrize("potential", ["navigation", "combined"])
def test_after_a_worse_goal_the_guided_search_descends_to_the_best_reachable_grasp(potential):
    problem, res = plan_guided(BOX_256, potential)
    check_reached(problem, res)


@pytest.mark.parametrize("seed", [1, 2])
def test_a_stalled_guided_search_descends_from_its_local_minimum(monkeypatch, seed):
    """At 512² the guided best-first search stalls (its lattice steps against the
    bitmap's 2-cell cells): the descent from the local minimum joins the best grasp."""
    minima, descents = [], []
    on_minimum, descend = guided.GuidedSteps.on_minimum, guided.GuidedSteps.descend

    def counted_minimum(self, node):
        minima.append(node)
        return on_minimum(self, node)

    def counted_descend(self, *nodes):
        moved = descend(self, *nodes)
        descents.append((len(minima), moved, self.joined_grasp is not None))
        return moved

    monkeypatch.setattr(guided.GuidedSteps, "on_minimum", counted_minimum)
    monkeypatch.setattr(guided.GuidedSteps, "descend", counted_descend)
    problem, res = plan_guided(DEBRIS_512, "navigation", seed)
    assert minima, "the guided search met no local minimum: the scene no longer tests a stall"
    # a descent at a local minimum reached a goal cell of the best level and joined its grasp
    assert any(m > 0 and moved and joined for m, moved, joined in descents)
    check_reached(problem, res)


def test_the_descents_motion_tests_are_counted(monkeypatch):
    """Every motion test a descent makes (its cells' motions and the goal cell's grasp)
    is in the search's ``validity_checks``: counted against the collider's own count."""
    tally = {"on": False, "tests": 0}
    single, batch = GridCollider.motion_free, GridCollider.motions_free

    def motion_free(self, q1, q2):
        free, n = single(self, q1, q2)
        if tally["on"]:
            tally["tests"] += n
        return free, n

    def motions_free(self, q1s, q2s):
        if tally["on"]:  # what a batch would test, motion by motion
            tally["tests"] += sum(single(self, a, b)[1] for a, b in zip(q1s, q2s))
        return batch(self, q1s, q2s)

    seen = []
    descent = NavigationGuide.descent

    def counted_descent(self, q, test, join=None):
        counters = test.__self__.counters  # the search's (its motion test is a bound method)
        before, tests0 = counters.validity_checks, tally["tests"]
        tally["on"] = True
        try:
            out = descent(self, q, test, join)
        finally:
            tally["on"] = False
        seen.append((counters.validity_checks - before, tally["tests"] - tests0))
        return out

    monkeypatch.setattr(GridCollider, "motion_free", motion_free)
    monkeypatch.setattr(GridCollider, "motions_free", motions_free)
    monkeypatch.setattr(NavigationGuide, "descent", counted_descent)
    problem, res = plan_guided(DEBRIS_512, "combined")
    assert seen and sum(t for _, t in seen) > 0
    assert all(counted == tested for counted, tested in seen), seen
    assert res.stats["validity_checks"] >= sum(t for _, t in seen)
    check_reached(problem, res)
