"""The navigation guide seeded by ``quality.rank``: its goals' levels follow the rank
measure (focus distance breaking ties), so the descent leads to the best reachable
grasp by that measure, and its stop rule compares by it; ``focus`` (the default)
seeds by focus distance alone, as before.  Counted termination conditions (no clock).
"""

from __future__ import annotations

import copy

import numpy as np
from ompl import base as ob
from support import BOX_CONFIG

from omplgrasp.config import parse_config
from omplgrasp.navigation import build_navigation
from omplgrasp.plan import grasp_ranker, run_problem, verify_path
from omplgrasp.planners.context import SearchContext
from omplgrasp.planners.guide import RANK_TOL
from omplgrasp.planners.potential_bfs import navigation_of
from omplgrasp.problem import build_problem


def _counted(n: int):
    calls = iter(range(n))
    return ob.PlannerTerminationCondition(lambda: next(calls, None) is None)


#: Targets with friction on which the grasp nearest the focus point is not the one of
#: the largest ``epsilon``.
TRIANGLE = [[45, 72], [75, 72], [60, 48]]
ELL = [[45, 45], [75, 45], [75, 55], [55, 55], [55, 75], [45, 75]]


def _scene(rank: str, target=TRIANGLE) -> dict:
    raw = copy.deepcopy(BOX_CONFIG)
    raw["scene"]["polygons"]["target"] = target
    raw["gripper"] = {**raw["gripper"], "friction": 0.4}
    raw["start"] = [60, 15, 0.0, 40]
    raw["planner"] = {
        "name": "potential_bfs",
        "time_limit": 30,
        "seed": 1,
        "stop": "converged",
        "params": {"potential": "navigation"},
    }
    raw["quality"] = {"rank": rank}
    return raw


def _run(rank: str, target=TRIANGLE):
    cfg = parse_config(_scene(rank, target))
    problem = build_problem(cfg)
    return problem, run_problem(problem, cfg, termination=_counted(20000))


def _navigations(problem, cfg):
    """The guide's navigation function by focus distance, the same goals seeded by
    ``quality.rank``'s measure (the whole wave: no stop at the start), and the measure."""
    params = {"potential": "navigation"}
    nav = navigation_of(problem, params)  # by focus distance alone
    measure = grasp_ranker(problem, cfg)
    space = nav.space
    ranked = build_navigation(
        None,
        problem.gripper,
        nav.candidates,
        SearchContext.build(problem.si, params).motion_args,
        orientations=space.orientations,
        cell=space.cell,
        space=space,
        rank=lambda used: measure([nav.candidates[i].grasp for i in used]),
    )
    return nav, ranked, measure


def test_rank_epsilon_leads_the_guide_to_the_best_reachable_grasp_by_epsilon_and_stops_there():
    p_focus, focus = _run("focus", ELL)
    p_eps, eps = _run("epsilon", ELL)
    for problem, res in ((p_focus, focus), (p_eps, eps)):
        assert res.grasps and res.stats.get("nav_reached")  # the guide's stop rule ended both
        assert verify_path(problem, res.path) < 0  # every motion of the returned path is free
    # focus: within the tolerance of the nearest reachable grasp, as before
    assert focus.grasps[0].focus_distance <= focus.stats["nav_best"] + 3.0
    # epsilon: within RANK_TOL of the largest epsilon reachable on the bitmap -- another grasp
    _, ranked, _ = _navigations(p_eps, parse_config(_scene("epsilon", ELL)))
    best = -ranked.best_key(p_eps.start)
    assert best > 0 and eps.grasps[0].quality.epsilon >= (1 - RANK_TOL) * best
    assert eps.grasps[0].focus_distance > focus.grasps[0].focus_distance + 3.0
    assert eps.grasps[0].quality.epsilon > focus.grasps[0].quality.epsilon


def test_rank_epsilon_finds_a_grasp_of_much_larger_epsilon_where_the_nearest_closes_badly():
    p_focus, focus = _run("focus")
    p_eps, eps = _run("epsilon")
    for problem, res in ((p_focus, focus), (p_eps, eps)):
        assert res.grasps and res.stats.get("nav_best") is not None
        assert verify_path(problem, res.path) < 0
    assert eps.grasps[0].quality.epsilon > 1.5 * focus.grasps[0].quality.epsilon


def test_the_levels_follow_the_rank_keys_and_focus_seeds_as_before():
    cfg = parse_config(_scene("epsilon"))
    problem = build_problem(cfg)
    assert grasp_ranker(problem, parse_config(_scene("focus"))) is None
    nav, ranked, measure = _navigations(problem, cfg)
    assert nav.keys is None and nav.best_key(problem.start) is None
    # focus seeds: levels of (focus distance, overlap in whole cells, the larger first)
    seeds = np.unique([(c.focus_distance, -np.round(c.grasp.overlap)) for c in nav.candidates], axis=0)
    assert np.array_equal(nav.scores, seeds[:, 0]) and len(seeds) > len(np.unique(seeds[:, 0]))
    # the same goal cells, levels ordered by (key, focus distance)
    assert np.array_equal(ranked.goal_cells, nav.goal_cells)
    pairs = list(zip(ranked.keys.tolist(), ranked.scores.tolist()))
    assert pairs == sorted(set(pairs))
    # each goal cell's level is its best candidate's (key, focus distance), or a better one
    # whose wave reached it first; the best level is the best goal cell's
    keys = measure([c.grasp for c in nav.candidates])
    own = []
    for flat, goal in zip(ranked.goal_cells.tolist(), ranked.goal_ids.tolist()):
        best = min((keys[c], nav.candidates[c].focus_distance) for c in ranked.goal_candidates[goal])
        level = ranked.level.reshape(-1)[flat]
        assert (ranked.keys[level], ranked.scores[level]) <= best
        own.append(best)
    assert min(own) == (ranked.keys[0], ranked.scores[0])


def test_rank_robust_measures_each_grasp_once_a_run(monkeypatch):
    """The guide's ranker and the result share one quality model: no configuration's
    perturbed closings are made twice, and the result's ``robust`` is a fresh model's."""
    from omplgrasp.quality import QualityModel

    measured = []
    closings = QualityModel._measure_robust

    def counted(self, *q):
        measured.append(q)
        return closings(self, *q)

    monkeypatch.setattr(QualityModel, "_measure_robust", counted)
    problem, res = _run("robust", ELL)
    assert res.grasps and len(measured) > len(res.grasps)
    assert len(set(measured)) == len(measured)
    fresh = QualityModel.configured(problem.model.checker, parse_config(_scene("robust", ELL)).quality, 1)
    assert [g.quality.robust for g in res.grasps] == [fresh.robust(g.q) for g in res.grasps]
