"""Regression tests for the pitfalls of the ``ompl`` 2.0.1 wheel that omplgrasp avoids.

Each test pins down the package's behaviour around one pitfall of
/work/shared/OMPL_NOTES.md (objective overrides, goal satisfaction, PRM hangs,
informed samplers, Python planners, motion-check resolution, the FCL
cross-check, state converters).  Whatever may crash or hang the interpreter
runs in a subprocess with a timeout; those subprocesses start when the
session's tests are collected (:func:`start_early`, called by conftest.py), so
that their start-up and waiting overlap the other modules' tests.
"""

from __future__ import annotations

import atexit
import json
import math
import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest
import shapely
from ompl import base as ob
from ompl import geometric as og

from omplgrasp.angles import wrap
from omplgrasp.candidates import enumerate_grasps
from omplgrasp.errors import PlanningError
from omplgrasp.gripper import Gripper
from omplgrasp.ompl import PathLengthObjective, PotentialObjective, pregrasp_goal
from omplgrasp.ompl.space import GraspSpace, interpolate, motion_distance, segment_lengths
from omplgrasp.ompl.validity import FclCollider
from omplgrasp.plan import verify_path
from omplgrasp.planners import PLANNERS, PotentialBestFirst, TwoPhasePlanner, make_planner
from omplgrasp.problem import GraspProblem
from omplgrasp.scene import Scene
from omplgrasp.warmup import warmup

# -- subprocesses (known crashes and hangs of the wheel) ---------------------------

#: a small problem in a subprocess: a 21x30 box on a 140x140 grid, the start
#: above it with the fingers pointing at it
_PRELUDE = """
import json, math, sys
import shapely
from ompl import base as ob, geometric as og
from omplgrasp.gripper import Gripper
from omplgrasp.problem import GraspProblem
from omplgrasp.scene import Scene
scene = Scene.from_polygons(shapely.box(55, 50, 75, 79), shape=(140, 140))
gripper = Gripper(finger_length=30, finger_thickness=6, palm_thickness=8, min_opening=0, max_opening=60)
problem = GraspProblem(scene, gripper, start=(70.0, 112.0, math.pi, 60.0))
"""

# A StateCostIntegralObjective subclass: is its stateCost override used?
_STATE_COST_INTEGRAL = """
calls = [0]
class Sci(ob.StateCostIntegralObjective):
    def __init__(self, si):
        super().__init__(si, False)
    def stateCost(self, state):
        calls[0] += 1
        return ob.Cost(100.0)
obj = Sci(problem.si)
path = problem.grasp_space.array_to_path(
    problem.si, [(70, 112, math.pi, 60), (80, 112, math.pi, 50), (80, 105, 3.0, 40)])
print(json.dumps({"cost": path.cost(obj).value(), "length": path.length(),
                  "average": obj.averageStateCost(10).value(), "calls": calls[0]}), flush=True)
"""

# PRM on this package's space, with (argv[1] == "python") or without a Python
# objective.  No Python validity checker here (OMPL's all-valid one), so that
# the hang does not depend on how the threads happen to meet.
_PRM = """
from omplgrasp.ompl import GraspSpace, PathLengthObjective, pregrasp_goal
space = GraspSpace((140, 140), gripper)
ss = og.SimpleSetup(space.space)
si = ss.getSpaceInformation()
ss.setStartState(space.state(si, (70.0, 112.0, math.pi, 60.0)))
ss.setGoal(pregrasp_goal(si, space, [(30.0, 30.0, 0.0, 40.0)]))
if sys.argv[1] == "python":
    ss.setOptimizationObjective(PathLengthObjective(si))
ss.setPlanner(og.PRM(si))
status = ss.solve(ob.timedPlannerTerminationCondition(0.5))
print(json.dumps({"status": str(status)}), flush=True)
"""

#: name -> (script, argv, seconds after its start that the subprocess gets; one
#: that should hang is declared hung when it has not returned by then)
_JOBS = {
    "state_cost_integral": (_STATE_COST_INTEGRAL, [], 60.0),
    "prm_python_objective": (_PRM, ["python"], 15.0),
    "prm_no_objective": (_PRM, ["none"], 60.0),
}


class _Sub:
    """A script (after ``_PRELUDE``) running in its own interpreter."""

    def __init__(self, name: str):
        script, argv, self.timeout = _JOBS[name]
        self.t0 = time.monotonic()
        code = textwrap.dedent(_PRELUDE) + textwrap.dedent(script)
        self.proc = subprocess.Popen(
            [sys.executable, "-c", code, *argv],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )

    def result(self):
        """``(returncode, stdout, stderr)``; raises ``subprocess.TimeoutExpired`` (after
        killing the process) when it has not ended ``timeout`` seconds after its start."""
        left = max(0.1, self.timeout - (time.monotonic() - self.t0))
        try:
            out, err = self.proc.communicate(timeout=left)
        except subprocess.TimeoutExpired:
            self.kill()
            raise
        return self.proc.returncode, out, err

    def kill(self):
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.communicate()


#: the running subprocesses, by name (:func:`start_early`)
_SUBS: dict[str, _Sub] = {}


def _kill_all() -> None:
    for sub in _SUBS.values():
        sub.kill()


def start_early() -> None:
    """Start the subprocesses (once); they are killed after this module's tests, or at exit."""
    if not _SUBS:
        _SUBS.update({name: _Sub(name) for name in _JOBS})
        atexit.register(_kill_all)


@pytest.fixture(scope="module", autouse=True)
def subprocesses():
    start_early()
    yield _SUBS
    _kill_all()


@pytest.fixture(scope="session", autouse=True)
def warm():
    return warmup()


# -- scenes -------------------------------------------------------------------------


def _gripper(**kw) -> Gripper:
    sizes = dict(finger_length=30, finger_thickness=6, palm_thickness=8, min_opening=0, max_opening=60)
    sizes.update(kw)
    return Gripper(**sizes)


START = (70.0, 112.0, math.pi, 60.0)


@pytest.fixture
def box_problem():
    """A 21x30 box on a 140x140 grid; the start above it, the fingers pointing at it."""
    scene = Scene.from_polygons(shapely.box(55, 50, 75, 79), shape=(140, 140))
    return GraspProblem(scene, _gripper(), start=START)


@pytest.fixture
def candidates(box_problem):
    return enumerate_grasps(box_problem.checker, box_problem.fields.focus, orientations=12)


def _goal_setup(problem, pregrasps, objective=None):
    """A SimpleSetup of the problem's space: the start, the pre-grasps as GoalStates."""
    ss = og.SimpleSetup(problem.si)
    ss.setStartState(problem.state(problem.start))
    ss.setGoal(pregrasp_goal(problem.si, problem.grasp_space, pregrasps))
    if objective is not None:
        objective.setCostThreshold(ob.Cost(math.inf))  # the first solution satisfies
        ss.setOptimizationObjective(objective)
    return ss


def _first_solution(ss, seconds: float):
    pdef = ss.getProblemDefinition()
    timed = ob.timedPlannerTerminationCondition(seconds)
    return ss.solve(ob.plannerOrTerminationCondition(timed, ob.exactSolnPlannerTerminationCondition(pdef)))


def _same_q(a, b, tol=1e-6) -> bool:
    d = np.asarray(a, float) - np.asarray(b, float)
    d[2] = math.remainder(d[2], 2 * math.pi)
    return bool(np.all(np.abs(d) <= tol))


def _trapezoid_integral(problem, q1, q2, step=1.0) -> float:
    """The integral of Vg along q1 -> q2, computed here independently of the objective."""
    length = problem.si.distance(problem.state(q1), problem.state(q2))
    if length == 0.0:
        return 0.0
    n = max(1, math.ceil(length / step))
    vg = np.array([problem.potential.value(q) for q in interpolate(q1, q2, n)])
    return float((vg[1:-1].sum() + 0.5 * (vg[0] + vg[-1])) / n * length)


# -- 1. the potential objective -----------------------------------------------------


class _CountingObjective(PotentialObjective):
    def __init__(self, *args, **kw):
        super().__init__(*args, **kw)
        self.state_calls = 0
        self.motion_calls = 0

    def stateCost(self, state):
        self.state_calls += 1
        return super().stateCost(state)

    def motionCost(self, s1, s2):
        self.motion_calls += 1
        return super().motionCost(s1, s2)


def test_potential_objective_overrides_are_called_by_ompl(box_problem):
    p = box_problem
    obj = _CountingObjective(p.si, p.grasp_space, p.potential)
    p.ss.setOptimizationObjective(obj)
    p.ss.setPlanner(og.RRTstar(p.si))
    iterations = iter(range(300))  # a counted budget: RRT* asks once an iteration
    status = p.ss.solve(ob.PlannerTerminationCondition(lambda: next(iterations, None) is None))
    # RRT* optimizes on to the end of its budget: a path to a stable grasp, or the one
    # nearest the goal, in what the problem definition holds
    kind = status.getStatus()
    assert kind in (ob.PlannerStatus.EXACT_SOLUTION, ob.PlannerStatus.APPROXIMATE_SOLUTION), str(status)
    assert p.ss.haveExactSolutionPath() == (kind == ob.PlannerStatus.EXACT_SOLUTION)
    assert verify_path(p, p.grasp_space.path_to_array(p.ss.getSolutionPath())) == -1
    assert obj.motion_calls > 0  # RRT* costs its motions through the Python override
    before = obj.state_calls
    # averageStateCost is C++ code that calls stateCost on sampled states
    avg = obj.averageStateCost(25).value()
    assert obj.state_calls - before == 25
    assert math.isfinite(avg) and avg > 0


def test_potential_objective_path_cost_is_the_integral_of_vg(box_problem):
    p = box_problem
    qs = [START, (80.0, 112.0, 3.0, 50.0), (84.0, 100.0, 2.6, 40.0), (84.0, 100.0, 2.6, 40.0)]
    path = p.grasp_space.array_to_path(p.si, qs)
    cost = path.cost(p.objective).value()  # OMPL's C++ sums motionCost over the path
    expected = sum(_trapezoid_integral(p, a, b) for a, b in zip(qs[:-1], qs[1:]))
    assert expected > 0
    assert cost == pytest.approx(expected, rel=1e-9)
    assert cost != pytest.approx(path.length())
    # a state's cost is Vg, a short motion's the trapezoid of its two end costs
    a, b = p.state(qs[0]), p.state((70.5, 112.0, math.pi, 60.0))
    assert p.objective.stateCost(a).value() == pytest.approx(p.potential.value(qs[0]))
    half = 0.5 * (p.objective.stateCost(a).value() + p.objective.stateCost(b).value())
    assert p.objective.motionCost(a, b).value() == pytest.approx(half * p.si.distance(a, b))
    assert p.objective.motionCost(a, a).value() == 0.0


def test_motion_distance_is_the_compound_distance_of_the_space(box_problem, rng):
    p = box_problem
    for _ in range(50):
        q1 = (*rng.uniform(0, 139, 2), rng.uniform(-math.pi, math.pi), rng.uniform(0, 60))
        q2 = (*rng.uniform(0, 139, 2), rng.uniform(-math.pi, math.pi), rng.uniform(0, 60))
        d = p.si.distance(p.state(q1), p.state(q2))
        assert motion_distance(p.grasp_space, q1, q2) == pytest.approx(d, rel=1e-9, abs=1e-9)


def test_state_cost_integral_objective_override_is_ignored(subprocesses):
    """Why PotentialObjective subclasses OptimizationObjective: in the wheel a
    ``stateCost`` override on ``StateCostIntegralObjective`` is never called, the
    cost of a path is its length.  If this fails, the wheel was fixed: update the notes."""
    rc, out, err = subprocesses["state_cost_integral"].result()
    assert rc == 0, err[-2000:]
    res = json.loads(out.strip().splitlines()[-1])
    assert res["calls"] == 0
    assert res["average"] == pytest.approx(1.0)
    assert res["cost"] == pytest.approx(res["length"])  # not 100 x the length


# -- 2. the stable-grasp goal --------------------------------------------------------


@pytest.fixture
def grasp_states(box_problem, candidates):
    """Stable grasps, their open pre-grasps and grasps slightly moved or opened."""
    stable = [c.q for c in candidates[:40]]
    others = [c.pregrasp for c in candidates[:40]]
    for x, y, th, d in stable:
        others += [(x, y, th, d + 3.0), (x + 2.0, y, th, d), (x, y, th + 0.3, d)]
    return stable, others


def test_stable_grasp_goal_satisfied_exactly_on_stable_grasps(box_problem, grasp_states):
    p = box_problem
    goal = p.goal
    assert 0.0 < goal.getThreshold() < 1.0  # distanceGoal < threshold exactly at stable grasps
    assert p.ss.getProblemDefinition().getGoal() is goal
    stable, others = grasp_states
    n_stable = 0
    for q in stable + others:
        s = p.state(q)
        is_stable = p.checker.check(q).stable
        n_stable += is_stable
        assert goal.isSatisfied(s) == is_stable
        dist = goal.distanceGoal(s)
        if is_stable:
            assert dist == 0.0
        else:
            assert dist >= 1.0
    assert n_stable >= len(stable)  # the candidates are stable
    assert n_stable < len(stable + others)


def test_stable_grasp_goal_satisfied_by_ompls_own_rule(box_problem, grasp_states):
    p = box_problem
    stable, others = grasp_states
    for q in stable:
        # the C++ GoalRegion implementation (it calls the Python distanceGoal)
        assert ob.GoalRegion.isSatisfied(p.goal, p.state(q)), q
    for q in others:
        if not p.checker.check(q).stable:
            assert not ob.GoalRegion.isSatisfied(p.goal, p.state(q))


# -- 3. PRM: no Python objective, OMPL's own goal ---------------------------------------


class _SpyPlanner(ob.Planner):
    """Records what the two-phase pipeline hands its approach planner; solves nothing."""

    seen: list = []

    def __init__(self, si):
        super().__init__(si, "Spy")

    def solve(self, ptc):
        pdef = self.getProblemDefinition()
        goal = pdef.getGoal()
        _SpyPlanner.seen.append(
            {
                "has_objective": pdef.hasOptimizationObjective(),
                "objective": pdef.getOptimizationObjective() if pdef.hasOptimizationObjective() else None,
                "goal": goal,
                "goal_states": goal.getStateCount() if isinstance(goal, ob.GoalStates) else None,
            }
        )
        return ob.PlannerStatus(ob.PlannerStatus.TIMEOUT)


@pytest.mark.parametrize("name", sorted(n for n in PLANNERS if n != "potential_bfs"))
def test_pipeline_hands_ompl_planners_goal_states_and_their_objective(box_problem, name):
    """The two-phase pipeline gives each OMPL planner OMPL's own ``GoalStates`` and
    the objective its registry entry names (a Python one only where OMPL's fails)."""
    kind = PLANNERS[name].objective
    assert kind in ("cpp", "python", "none")
    p = box_problem
    _SpyPlanner.seen = []
    pipeline = TwoPhasePlanner(p.si, lambda si: _SpyPlanner(si), objective=kind, orientations=12, goals=5)
    p.ss.setPlanner(pipeline)
    status = p.ss.solve(ob.timedPlannerTerminationCondition(2.0))
    assert status.getStatus() == ob.PlannerStatus.TIMEOUT
    (seen,) = _SpyPlanner.seen
    assert type(seen["goal"]) is ob.GoalStates  # a C++ goal, not a Python one
    assert seen["goal_states"] == 5
    if kind == "none":
        assert not seen["has_objective"]
    else:
        want = PathLengthObjective if kind == "python" else ob.PathLengthOptimizationObjective
        assert isinstance(seen["objective"], want)


@pytest.mark.parametrize("name", ["prm", "prmstar"])
def test_prm_is_not_offered(box_problem, name):
    # PRM and PRM* deadlock with a Python validity checker or objective (see below).
    assert name not in PLANNERS
    with pytest.raises(PlanningError, match="is not a planner"):
        make_planner(name, box_problem.si, {})


def test_prm_with_a_python_objective_hangs(subprocesses):
    """The documented hang: PRM with a Python OptimizationObjective (one GoalStates
    goal, OMPL's all-valid checker).  If the subprocess returns, the wheel no longer
    hangs: this test fails so that OMPL_NOTES.md and the registry can be updated."""
    sub = subprocesses["prm_python_objective"]
    try:
        rc, out, err = sub.result()
    except subprocess.TimeoutExpired:
        # ... while the same PRM without the objective returns (the hang is the objective's)
        rc, out, err = subprocesses["prm_no_objective"].result()
        assert rc == 0, err[-2000:]
        assert json.loads(out.strip().splitlines()[-1])["status"] == "Exact solution"
        return
    pytest.fail(f"PRM with a Python objective returned (rc {rc}): {out[-500:]} {err[-1000:]}")


# -- 4. informed samplers: a Python path-length objective ------------------------------------

INFORMED = ["bitstar", "informedrrtstar", "sorrtstar"]


@pytest.mark.parametrize("name", INFORMED)
def test_informed_planners_reject_ompls_path_length_objective(box_problem, candidates, name):
    assert PLANNERS[name].objective == "python"
    p = box_problem
    ss = _goal_setup(p, [c.pregrasp for c in candidates[:10]], ob.PathLengthOptimizationObjective(p.si))
    ss.setPlanner(make_planner(name, p.si, {}))
    with pytest.raises(RuntimeError, match="PathLengthDirectInfSampler"):
        _first_solution(ss, 1.0)


@pytest.mark.parametrize("name", INFORMED)
def test_informed_planners_work_with_the_python_path_length_objective(box_problem, candidates, name):
    p = box_problem
    pres = [c.pregrasp for c in candidates[:10]]
    ss = _goal_setup(p, pres, PathLengthObjective(p.si))
    ss.setPlanner(make_planner(name, p.si, {}))
    status = _first_solution(ss, 3.0)
    assert status.getStatus() == ob.PlannerStatus.EXACT_SOLUTION
    path = p.grasp_space.path_to_array(ss.getSolutionPath())
    assert verify_path(p, path) == -1
    assert any(_same_q(q, path[-1]) for q in pres)  # it ends on a pre-grasp


def test_python_path_length_objective_is_the_distance(box_problem):
    p = box_problem
    obj = PathLengthObjective(p.si)
    a, b = p.state(START), p.state((60.0, 100.0, 2.0, 30.0))
    assert obj.motionCost(a, b).value() == pytest.approx(p.si.distance(a, b))
    assert obj.stateCost(a).value() == 0.0


# -- 5. the Python planner contract ----------------------------------------------------------


def test_potential_bfs_solves_through_simple_setup_twice(box_problem):
    p = box_problem
    planner = make_planner("potential_bfs", p.si, {"max_grasps": 2})
    assert isinstance(planner, PotentialBestFirst)
    p.ss.setPlanner(planner)
    status = p.ss.solve(5.0)  # a float, through SimpleSetup
    assert status.getStatus() == ob.PlannerStatus.EXACT_SOLUTION
    assert p.ss.haveExactSolutionPath()
    assert p.ss.getSolutionPlannerName() == planner.getName()
    first = [g.q for g in planner.grasps()]
    expansions = planner.stats()["expansions"]
    assert 1 <= len(first) <= 2
    for q in first:
        assert p.checker.check(q).stable
    path = p.grasp_space.path_to_array(p.ss.getSolutionPath())
    assert verify_path(p, path) == -1
    assert p.goal.isSatisfied(p.ss.getSolutionPath().getState(len(path) - 1))

    p.ss.clear()
    assert not p.ss.haveSolutionPath()
    assert planner.grasps() == [] and planner.stats()["expansions"] == 0
    status = p.ss.solve(ob.timedPlannerTerminationCondition(5.0))
    assert status.getStatus() == ob.PlannerStatus.EXACT_SOLUTION
    assert [g.q for g in planner.grasps()] == first  # the same search again
    assert planner.stats()["expansions"] == expansions
    path = p.grasp_space.path_to_array(p.ss.getSolutionPath())
    assert verify_path(p, path) == -1


def test_potential_bfs_name_carries_its_parameters(box_problem):
    p = box_problem
    assert make_planner("potential_bfs", p.si, {}).getName() == "PotentialBestFirst"
    planner = make_planner("potential_bfs", p.si, {"max_grasps": 2, "coarse_step": 4.0})
    assert planner.getName() == "PotentialBestFirst[coarse_step=4,max_grasps=2]"
    p.ss.setPlanner(planner)
    p.ss.solve(5.0)
    assert p.ss.getSolutionPlannerName() == planner.getName()


def test_potential_bfs_search_tree_is_readable_without_planner_data(box_problem):
    # Overriding getPlannerData aborts the process: the planners must not.
    assert "getPlannerData" not in PotentialBestFirst.__dict__
    assert "getPlannerData" not in TwoPhasePlanner.__dict__
    p = box_problem
    planner = make_planner("potential_bfs", p.si, {"max_grasps": 1})
    p.ss.setPlanner(planner)
    p.ss.solve(5.0)
    states, parents = planner.search_tree()
    assert states.ndim == 2 and states.shape[1] == 4 and len(states) == len(parents) > 1
    assert parents[0] == -1
    assert np.all(parents[1:] >= 0) and np.all(parents[1:] < np.arange(1, len(parents)))
    assert np.allclose(states[0][[0, 1, 3]], np.array(START)[[0, 1, 3]])
    assert math.cos(states[0][2] - START[2]) == pytest.approx(1.0)
    g = planner.grasps()[0]
    branch = planner.path_to(g.node)
    assert np.array_equal(branch[0], states[0]) and np.array_equal(branch[-1], states[g.node])
    assert np.allclose(branch[-1], g.q)
    assert verify_path(p, branch) == -1


# -- 6. the motion-check resolution -------------------------------------------------------------


def test_validity_resolution_is_in_force_after_setup(box_problem):
    p = box_problem
    g = p.gripper
    step = 1.0 / 3.0  # OMPL's subdivisions move no footprint point more than a cell
    h, w = p.scene.shape
    assert p.si.getStateValidityCheckingResolution() == pytest.approx(step / math.hypot(w - 1, h - 1))
    d_range = g.max_opening - g.min_opening
    seg = segment_lengths(p.si)
    assert seg == pytest.approx([step, step / g.radius, min(d_range, 2 * step)])
    # OMPL's own motion subdivision uses it: pure moves of each degree of freedom
    sp = p.space
    assert sp.validSegmentCount(p.state(START), p.state((80.0, 112.0, math.pi, 60.0))) == math.ceil(10 / step)
    rot = sp.validSegmentCount(p.state(START), p.state((70.0, 112.0, math.pi - 0.5, 60.0)))
    assert rot == math.ceil(0.5 / (step / g.radius))
    opening = sp.validSegmentCount(p.state(START), p.state((70.0, 112.0, math.pi, 50.0)))
    assert opening == math.ceil(10 / min(d_range, 2 * step))


@pytest.fixture
def wall_problem():
    """A one-cell-thick wall (column x = 100) across a 200x200 grid; a thin gripper."""
    scene = Scene.from_polygons(
        shapely.box(20, 20, 30, 30), [shapely.box(99.6, -1, 100.4, 200)], shape=(200, 200)
    )
    assert scene.obstacles[:, 100].all() and scene.obstacles.sum() == 200
    gripper = Gripper(finger_length=10, finger_thickness=2, palm_thickness=2, min_opening=0, max_opening=10)
    return GraspProblem(scene, gripper)


def test_motion_through_a_one_cell_wall_is_rejected(wall_problem):
    p = wall_problem
    a, b = (90.0, 100.0, 0.0, 6.0), (110.0, 100.0, 0.0, 6.0)
    assert p.collider.is_free(a) and p.collider.is_free(b)
    assert not p.si.checkMotion(p.state(a), p.state(b))
    assert verify_path(p, np.array([a, b])) == 0
    beside = (80.0, 120.0, 0.5, 3.0)  # a motion that stays on one side is fine
    assert p.si.checkMotion(p.state(a), p.state(beside))
    assert verify_path(p, np.array([a, beside])) == -1

    rng = np.random.default_rng(3)
    pairs = 0
    while pairs < 40:
        q1 = (rng.uniform(75, 99), rng.uniform(20, 180), rng.uniform(-math.pi, math.pi), rng.uniform(0, 10))
        q2 = (rng.uniform(101, 125), rng.uniform(20, 180), rng.uniform(-math.pi, math.pi), rng.uniform(0, 10))
        if not (p.collider.is_free(q1) and p.collider.is_free(q2)):
            continue
        pairs += 1
        assert not p.si.checkMotion(p.state(q1), p.state(q2)), (q1, q2)
        assert not p.si.checkMotion(p.state(q2), p.state(q1)), (q2, q1)
        assert verify_path(p, np.array([q1, q2])) == 0


# -- 7. the grid checker against FCL --------------------------------------------------------------


def test_grid_and_fcl_checkers_agree_up_to_the_boundary_band():
    target = shapely.Polygon([(60, 50), (90, 55), (95, 85), (70, 95), (55, 75)])
    obstacles = [
        shapely.box(115, 30, 125, 70),
        shapely.Point(35, 125).buffer(10),
        shapely.Polygon([(100, 110), (135, 105), (120, 135)]),
        shapely.box(20, 25, 24, 75),
    ]
    scene = Scene.from_polygons(target, obstacles, shape=(160, 160))
    gripper = Gripper(finger_length=16, finger_thickness=3, palm_thickness=4, min_opening=0, max_opening=30)
    p = GraspProblem(scene, gripper)
    fcl = FclCollider.from_scene(scene, gripper)
    rng = np.random.default_rng(2)
    n = 3000
    qs = np.column_stack(
        [
            rng.uniform(0, 159, n),
            rng.uniform(0, 159, n),
            rng.uniform(-math.pi, math.pi, n),
            rng.uniform(0, 30, n),
        ]
    )
    grid = np.array([p.validity.isValid(p.state(q)) for q in qs])
    exact = np.array([fcl.is_free(q) for q in qs])
    assert 0.1 < grid.mean() < 0.9  # both answers are common
    agree = (grid == exact).mean()
    assert agree >= 0.995, f"agreement {agree:.4f}"
    # A grid collision is a real overlap: only the other way round do they differ ...
    assert not np.any(exact & ~grid)
    # ... and then the footprint is within about a cell of an occupied cell or the border.
    occupied = np.argwhere(scene.target | scene.obstacles)[:, ::-1].astype(float)
    centres = shapely.MultiPoint(occupied)
    h, w = scene.shape
    border = shapely.box(-1, -1, w, h).exterior
    for q in qs[grid != exact]:
        outline = gripper.shapely_footprint(q).boundary
        assert min(outline.distance(centres), outline.distance(border)) <= 1.5, q


# -- 8. state converters -------------------------------------------------------------------------


def test_set_state_get_q_round_trip_wraps_theta(box_problem, rng):
    p = box_problem
    s = p.si.allocState()
    for theta in [0.0, 1.0, math.pi, -math.pi, 3 * math.pi / 2, -7.0, 10.0, 2 * math.pi]:
        q = (12.5, 30.25, theta, 17.0)
        GraspSpace.set_state(s, q)
        x, y, th, d = GraspSpace.get_q(s)
        assert (x, y, d) == (12.5, 30.25, 17.0)
        assert -math.pi <= th < math.pi
        assert th == pytest.approx(float(wrap(theta)))
        assert math.cos(th - theta) == pytest.approx(1.0) and math.sin(th - theta) == pytest.approx(
            0.0, abs=1e-12
        )
    for _ in range(100):
        q = (rng.uniform(0, 139), rng.uniform(0, 139), rng.uniform(-math.pi, math.pi), rng.uniform(0, 60))
        assert GraspSpace.get_q(p.state(q)) == pytest.approx(q, abs=1e-12)


def test_path_array_round_trip(box_problem, rng):
    p = box_problem
    qs = np.column_stack(
        [
            rng.uniform(0, 139, 7),
            rng.uniform(0, 139, 7),
            rng.uniform(-math.pi, math.pi, 7),
            rng.uniform(0, 60, 7),
        ]
    )
    path = p.grasp_space.array_to_path(p.si, qs)
    assert isinstance(path, og.PathGeometric)
    assert path.getStateCount() == 7
    back = p.grasp_space.path_to_array(path)
    assert back.shape == (7, 4)
    assert np.allclose(back, qs, atol=1e-12)
    again = p.grasp_space.path_to_array(p.grasp_space.array_to_path(p.si, back))
    assert np.array_equal(again, back)
    empty = p.grasp_space.path_to_array(og.PathGeometric(p.si))
    assert empty.shape == (0, 4)
