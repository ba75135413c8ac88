"""The guided search (``potential: navigation`` and ``combined``) returns several
stable grasps: once it reaches the best grasp the navigation function reaches (the
stop rule), it gathers more the paper's way, by its local search around the grasps
kept (:meth:`GuidedSteps.gather <omplgrasp.planners.guided.GuidedSteps.gather>`,
at most :data:`~omplgrasp.planners.guided.GATHER_ROUNDS` rounds).  grasps[0] stays
the grasp the search ends at (or one within reach of the best reachable one), the
grasps are ranked as always, and every grasp's tree path is free by FCL.
``planner.stop: first`` still returns one grasp.
"""

from __future__ import annotations

import copy

import numpy as np
import pytest
from support import fcl_collisions
from test_fuzz import check_result
from test_nav_stall import BOX_256, check_reached, clutter, tolerance

from omplgrasp.config import parse_config
from omplgrasp.ompl.validity import verify_path
from omplgrasp.plan import run_problem
from omplgrasp.planners import guided
from omplgrasp.problem import build_problem


def plan(potential: str, stop: str | None = None):
    """The clutter scene at 256² planned guided by ``potential`` (``planner.stop`` as
    given, else the default ``converged``)."""
    raw = clutter(*BOX_256)
    params = {"potential": potential}
    raw["planner"] = {"name": "potential_bfs", "params": params, "time_limit": 20, "seed": 1}
    if stop is not None:
        raw["planner"]["stop"] = stop
    cfg = parse_config(copy.deepcopy(raw))
    problem = build_problem(cfg)
    return problem, run_problem(problem, cfg)


@pytest.mark.parametrize("potential", ["navigation", "combined"])
def test_the_guided_search_returns_several_grasps_the_best_as_without_gathering(monkeypatch, potential):
    searches: list = []
    gather = guided.GuidedSteps.gather

    def gathered(self, ptc):
        searches.append(self)
        return gather(self, ptc)

    monkeypatch.setattr(guided.GuidedSteps, "gather", gathered)
    problem, res = plan(potential)
    check_reached(problem, res)
    assert len(res.grasps) > 1, len(res.grasps)
    # ranked as always (quality.rank: focus keeps the planner's order, nearest the focus first)
    dist = [g.focus_distance for g in res.grasps]
    assert dist == sorted(dist)
    # every grasp the search kept: its tree path from the start is free on the grid and by FCL
    (search,) = searches
    assert len(search.grasps()) >= len(res.grasps)
    for found in search.grasps():
        path = search.tree.path(found.node)
        assert verify_path(problem, path) == -1
        assert fcl_collisions(problem, np.asarray(path), 0.25) == []
    # grasps[0] is the one the search ends at without the gathering, or within reach of the best
    monkeypatch.setattr(guided.GuidedSteps, "gather", lambda self, ptc: None)
    _, alone = plan(potential)
    assert len(alone.grasps) < len(res.grasps)
    best = res.stats["nav_best"] + tolerance(problem)
    assert np.allclose(res.grasps[0].q, alone.grasps[0].q) or res.grasps[0].focus_distance <= best
    assert res.grasps[0].focus_distance <= alone.grasps[0].focus_distance
    # the time to the first grasp is the search's, not the gathering's
    assert res.stats["first_grasp_s"] <= res.stats["time_s"]


@pytest.mark.parametrize("potential", ["navigation", "combined"])
def test_stop_first_returns_one_grasp(potential):
    problem, res = plan(potential, stop="first")
    assert res.solved, res.reason
    assert len(res.grasps) == 1
    check_result(problem, res)
    assert fcl_collisions(problem, np.asarray(res.path), 0.25) == []
