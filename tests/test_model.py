"""One grid model per problem, and the grasp-planner protocol.

The model (:mod:`omplgrasp.model`) is built once by ``build_problem`` and is
the one every planner, the goal and ``plan()`` test grasps with; a planner
of the protocol (:mod:`omplgrasp.planners.base`) plugs into ``plan()`` by
its registry entry and capability flags alone.
"""

from __future__ import annotations

import ast
import copy
from pathlib import Path

import numpy as np
import pytest
from ompl import base as ob
from ompl import geometric as og
from support import BOX_CONFIG, SMALL_GRIPPER

import omplgrasp
from omplgrasp.candidates import enumerate_grasps
from omplgrasp.config import parse_config
from omplgrasp.errors import PlanningError
from omplgrasp.model import GraspModel, model_of
from omplgrasp.ompl.space import GraspSpace
from omplgrasp.plan import run_problem
from omplgrasp.planners import (
    PLANNERS,
    FoundGrasp,
    GraspPlanner,
    PotentialBestFirst,
    TwoPhasePlanner,
    grasp_planner,
    make_planner,
    pipeline_class,
    register_planner,
)
from omplgrasp.problem import build_problem

#: The box of BOX_CONFIG among four posts: a small cluttered scene.
CLUTTER = {
    "polygons": {
        "shape": [120, 120],
        "target": [[50, 50], [70, 50], [70, 70], [50, 70]],
        "obstacles": [
            [[28, 28], [34, 28], [34, 34], [28, 34]],
            [[86, 30], [92, 30], [92, 36], [86, 36]],
            [[26, 88], [32, 88], [32, 94], [26, 94]],
            [[88, 86], [94, 86], [94, 92], [88, 92]],
        ],
    }
}


def _counted(n: int):
    calls = iter(range(n))
    return lambda: next(calls, None) is None


def _config(min_overlap: float, name: str, params: dict | None = None):
    raw = copy.deepcopy(BOX_CONFIG)
    raw["scene"] = copy.deepcopy(CLUTTER)
    raw["gripper"] = {**SMALL_GRIPPER, "min_overlap": min_overlap}
    raw["planner"] = {"name": name, "seed": 1, "time_limit": 60.0, "params": params or {}}
    return parse_config(raw)


@pytest.mark.parametrize("min_overlap", [0, 1, 8])
@pytest.mark.parametrize(
    ("name", "params", "calls"), [("potential_bfs", {"max_grasps": 4}, 400), ("rrtconnect", {}, 20000)]
)
def test_every_planner_grasp_passes_the_configured_test_and_plan_keeps_them(min_overlap, name, params, calls):
    cfg = _config(min_overlap, name, params)
    problem = build_problem(cfg)
    res = run_problem(problem, cfg, termination=_counted(calls))
    planner = problem.ss.getPlanner()
    model = model_of(planner)
    assert model is problem.model and model.checker is problem.goal.checker
    assert model.checker.min_overlap == min_overlap
    found = planner.grasps()
    assert found, res.reason
    for g in found:
        check = model.checker.check(g.q)
        assert check.stable, g.q
        assert g.check.overlap >= min_overlap - 1e-9
    # plan() re-checks with the same test: it drops none of them
    assert res.solved
    assert len(res.grasps) == len(found)
    assert sorted(map(tuple, (g.q for g in res.grasps))) == sorted(tuple(g.q) for g in found)


def test_model_of_reaches_the_one_model_from_every_ompl_object():
    problem = build_problem(parse_config(copy.deepcopy(BOX_CONFIG)))
    assert isinstance(problem.model, GraspModel)
    planner = make_planner("potential_bfs", problem.si, {})
    for obj in (problem, problem.si, problem.ss, problem.validity, problem.objective, problem.goal, planner):
        assert model_of(obj) is problem.model
    assert problem.checker is problem.model.checker and problem.goal.checker is problem.model.checker
    assert problem.potential is problem.objective.potential is problem.model.potential


def test_model_of_a_bare_space_information_is_a_one_line_error():
    space = ob.RealVectorStateSpace(2)
    bounds = ob.RealVectorBounds(2)
    bounds.setLow(0.0)
    bounds.setHigh(1.0)
    space.setBounds(bounds)
    for obj in (ob.SpaceInformation(space), og.SimpleSetup(space)):
        with pytest.raises(PlanningError) as err:
            model_of(obj)
        msg = str(err.value)
        assert "\n" not in msg and "build the problem with omplgrasp.build_problem" in msg


def test_the_papers_planner_on_a_space_without_a_model_names_the_fix():
    """No silent default stability test: a space information without the model is refused."""
    problem = build_problem(parse_config(copy.deepcopy(BOX_CONFIG)))
    ss = og.SimpleSetup(problem.space)
    ss.setStateValidityChecker(lambda _s: True)
    ss.setStartState(problem.state(problem.start))
    ss.setGoal(problem.goal)
    ss.setPlanner(make_planner("potential_bfs", ss.getSpaceInformation(), {}))
    with pytest.raises(PlanningError, match="build_problem"):
        ss.solve(ob.PlannerTerminationCondition(_counted(10)))


def test_the_shipped_planners_say_what_they_offer_by_flags():
    assert pipeline_class("potential_bfs") is PotentialBestFirst
    assert pipeline_class("rrtconnect") is TwoPhasePlanner is pipeline_class("antipodal_rrtconnect")
    assert PotentialBestFirst.has_search_tree and PotentialBestFirst.needs_graspable_contour
    assert not PotentialBestFirst.two_phase and TwoPhasePlanner.two_phase
    assert not TwoPhasePlanner.has_search_tree and not TwoPhasePlanner.needs_graspable_contour
    problem = build_problem(parse_config(copy.deepcopy(BOX_CONFIG)))
    assert grasp_planner(og.RRTstar(problem.si)) is None
    bfs = make_planner("potential_bfs", problem.si, {})
    assert grasp_planner(bfs) is bfs


#: Modules that ask the protocol, never a planner's name or class.
PROTOCOL_USERS = ("plan.py", "pick.py", "problem.py", "benchmark/unit.py")


@pytest.mark.parametrize("module", PROTOCOL_USERS)
def test_the_pipeline_tests_no_planner_by_name_or_class(module):
    tree = ast.parse((Path(omplgrasp.__file__).parent / module).read_text())
    names = {n.id for n in ast.walk(tree) if isinstance(n, ast.Name)}
    names |= {a.name for n in ast.walk(tree) if isinstance(n, ast.ImportFrom) for a in n.names}
    assert not names & {"PotentialBestFirst", "TwoPhasePlanner"}
    literals = {n.value for n in ast.walk(tree) if isinstance(n, ast.Constant)}
    assert "potential_bfs" not in literals


def test_two_phase_does_not_import_the_papers_planner():
    tree = ast.parse((Path(omplgrasp.__file__).parent / "planners" / "two_phase.py").read_text())
    modules = {n.module for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)}
    assert "potential_bfs" not in modules and "base" in modules


class StraightApproach(GraspPlanner):
    """A planner of the protocol written outside the package: the first of the
    lattice's best ``tries`` grasps reached by two straight free motions,
    start -> pre-grasp -> grasp; its three states are its search tree."""

    PARAMETERS = {"tries": (int, "grasps tried, best first")}
    has_search_tree = True
    exhausted_code = "samples_exhausted"

    def __init__(self, si, params=None):
        super().__init__(si, "StraightApproach")
        self._si = si
        self._tries = int((params or {}).get("tries", 40))
        self.clear()

    def clear(self):
        super().clear()
        self._found: list[FoundGrasp] = []
        self._tree = np.zeros((0, 4))
        self._parents = np.zeros(0, np.int64)

    def solve(self, ptc):
        model = model_of(self)
        pis = self.getPlannerInputStates()
        pis.restart()
        q0 = GraspSpace.get_q(pis.nextStart())
        for cand in enumerate_grasps(model.checker, model.fields.focus, orientations=12)[: self._tries]:
            a, b, c = (GraspSpace.state(self._si, q) for q in (q0, cand.pregrasp, cand.q))
            if self._si.checkMotion(a, b) and self._si.checkMotion(b, c):
                self._tree = np.array([q0, cand.pregrasp, cand.q], float)
                self._parents = np.array([-1, 0, 1])
                potential = model.potential.value(cand.q)
                self._found = [FoundGrasp(cand.grasp, 2, potential, cand.focus_distance, 0.0)]
                path = GraspSpace.array_to_path(self._si, self._tree)
                self.getProblemDefinition().addSolutionPath(path, False, 0.0, self.getName())
                return ob.PlannerStatus(ob.PlannerStatus.EXACT_SOLUTION)
        return ob.PlannerStatus(ob.PlannerStatus.INFEASIBLE)

    def grasps(self):
        return list(self._found)

    def search_tree(self):
        return self._tree.copy(), self._parents.copy()

    def path_to(self, node):
        out = []
        while node >= 0:
            out.append(node)
            node = int(self._parents[node])
        return self._tree[out[::-1]].copy()

    def failure_reason(self, exhausted):
        return f"no straight approach to the best {self._tries} lattice grasps"


@pytest.fixture
def straight():
    register_planner("straight_approach", StraightApproach)
    try:
        yield "straight_approach"
    finally:
        del PLANNERS["straight_approach"]


def _straight_config(name: str, params: dict):
    raw = copy.deepcopy(BOX_CONFIG)
    raw["planner"] = {"name": name, "time_limit": 30.0, "params": params}
    return parse_config(raw)


def test_a_planner_of_its_own_plugs_into_plan_by_its_flags(straight):
    res = omplgrasp.plan(_straight_config(straight, {"tries": 40}))
    assert res.solved, res.reason
    assert res.planner == "StraightApproach"
    assert res.tree is not None and len(res.tree) == 3  # has_search_tree: plan() took its tree
    model = res.model
    assert model.checker.check(res.path[-1]).stable
    assert np.allclose(res.path[-1], res.grasps[0].q)


def test_a_planner_of_its_own_reports_its_own_failure(straight):
    res = omplgrasp.plan(_straight_config(straight, {"tries": 0}))
    assert res.status == "exhausted"
    assert res.reason_code == "samples_exhausted"  # its exhausted_code
    assert res.reason == "no straight approach to the best 0 lattice grasps"


def test_a_planner_of_its_own_has_its_parameters_checked(straight):
    from omplgrasp.errors import ConfigError

    with pytest.raises(ConfigError, match="planner.params.bogus: unknown parameter of straight_approach"):
        _straight_config(straight, {"bogus": 1})


def test_a_planner_of_its_own_gets_no_approach_units(straight):
    from omplgrasp.benchmark.unit import units_of

    suite = {
        "scenes": [{"name": "box", "raw": {}}],
        "experiments": ["end_to_end", "approach"],
        "planners": [straight, "rrtconnect"],
        "runs": 1,
        "time_limit": 1.0,
        "seed": 1,
    }
    kinds = sorted((u["planner"], u["experiment"]) for u in units_of(suite))
    assert kinds == [
        ("rrtconnect", "approach"),
        ("rrtconnect", "end_to_end"),
        (straight, "end_to_end"),
    ]


def test_register_planner_refuses_what_is_no_grasp_planner_or_a_taken_name():
    with pytest.raises(PlanningError, match="not a GraspPlanner"):
        register_planner("mine", og.RRT)
    with pytest.raises(PlanningError, match="taken"):
        register_planner("rrtconnect", StraightApproach)


def test_plan_png_draws_the_plans_own_scene(monkeypatch):
    """``plan --png`` renders with the scene the plan built (PlanResult.model), not a second one."""
    from omplgrasp import cli, problem

    cfg = parse_config(copy.deepcopy(BOX_CONFIG))
    res = omplgrasp.plan(cfg.with_planner("potential_bfs", params={"max_grasps": 1}))
    doc = res.to_dict()
    again = cli._picture(cfg, doc)  # without the result: the scene is read again

    def refuse(*_args, **_kwargs):
        raise AssertionError("the scene was built again")

    monkeypatch.setattr(problem, "build_scene", refuse)
    monkeypatch.setattr(problem, "build_gripper", refuse)
    assert cli._picture(cfg, doc, result=res) == again
