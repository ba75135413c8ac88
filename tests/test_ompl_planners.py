"""Every offered OMPL planner driven directly on ``problem.ss`` with the pre-grasp goal.

The stable-grasp goal that ``GraspProblem`` sets on ``problem.ss`` is an
``ob.GoalRegion``, which only some OMPL planners accept;
:meth:`GraspProblem.pregrasp_goal` is an ``ob.GoalStates`` that all of them
accept, and :meth:`GraspProblem.finish_path` appends the straight approach
and the closing.  Each planner gets a generous time on an easy scene and
stops at its first solution, so pass or fail does not depend on the clock.
PRM and PRM* are not offered (they hang in the wheel); that ``make_planner``
refuses them is tested in ``test_ompl_plugin.py``.  BFMT* with several goal
states can segfault in the wheel: it gets one here, and the crash runs in a
subprocess.
"""

from __future__ import annotations

import math
import signal
import subprocess
import sys
import textwrap

import numpy as np
import pytest
import shapely
from ompl import base as ob
from ompl import geometric as og

from omplgrasp.config import TranslationConfig, parse_config, planner_names
from omplgrasp.errors import PlanningError
from omplgrasp.gripper import Gripper
from omplgrasp.ompl import PathLengthObjective
from omplgrasp.plan import verify_path
from omplgrasp.planners import PLANNERS
from omplgrasp.problem import GraspProblem, build_problem
from omplgrasp.scene import Scene

#: The OMPL planners the project offers.
OMPL_PLANNERS = [name for name in planner_names() if name != "potential_bfs"]

#: Those that accept the default stable-grasp goal (an ``ob.GoalRegion``); the
#: others need a sampleable goal.
GOAL_REGION_PLANNERS = {"rrt", "rrtstar", "informedrrtstar", "sorrtstar", "kpiece1"}

#: Seconds each planner may take.  On the easy scene they need well under one,
#: LBKPIECE1 now and then 20 (at most 21 s in 42 runs).
GENEROUS_S = 120.0

START = (80.0, 25.0, 0.0, 40.0)

#: The easy scene: a 20x20 box and two blocks on a 160x160 grid, the small gripper.
TARGET = (70, 70, 90, 90)
OBSTACLES = [(120, 60, 128, 100), (30, 110, 42, 122)]
SHAPE = (160, 160)
GRIPPER = dict(finger_length=20, finger_thickness=4, palm_thickness=4, min_opening=0, max_opening=40)


def _gripper() -> Gripper:
    return Gripper(**GRIPPER)


@pytest.fixture
def problem():
    """A 20x20 box and two blocks on a 160x160 grid; the start above the box,
    the fingers pointing at it.  The pre-grasps lie 40 cells behind their
    grasps, in open space: LBKPIECE1's lazy trees seldom connect to the default
    20 cells, the fingertips at the box."""
    scene = Scene.from_polygons(shapely.box(*TARGET), [shapely.box(*o) for o in OBSTACLES], shape=SHAPE)
    p = GraspProblem(scene, _gripper(), start=START)
    p.approach = TranslationConfig(desired_distance=0.04, min_distance=0.02)
    return p


def _path_length_objective(p: GraspProblem, name: str):
    """The objective the two-phase pipeline gives planner ``name`` (the registry's:
    OMPL's path length, or a Python one for the informed samplers), satisfied by
    the first solution.  The problem's potential objective would do, but costs
    FMT* and BFMT* tens of seconds in Python."""
    kind = PLANNERS[name].objective
    objective = PathLengthObjective(p.si) if kind == "python" else ob.PathLengthOptimizationObjective(p.si)
    objective.setCostThreshold(ob.Cost(math.inf))
    return objective


def _first_solution(ss, seconds: float = GENEROUS_S):
    """Solve until the first exact solution, or ``seconds``."""
    timed = ob.timedPlannerTerminationCondition(seconds)
    exact = ob.exactSolnPlannerTerminationCondition(ss.getProblemDefinition())
    return ss.solve(ob.plannerOrTerminationCondition(timed, exact))


def _refused_motions(p: GraspProblem, path: np.ndarray) -> list[int]:
    """The indices of the motions of ``path`` that the problem's motion validator refuses."""
    return [i for i in range(len(path) - 1) if not p.si.checkMotion(p.state(path[i]), p.state(path[i + 1]))]


@pytest.mark.parametrize("name", OMPL_PLANNERS)
def test_ompl_planner_reaches_a_pregrasp_and_the_grasp(problem, name):
    p = problem
    k = 1 if name == "bfmt" else 8  # BFMT* with several goal states can segfault (see below)
    goal = p.pregrasp_goal(k=k)
    assert 1 <= goal.getStateCount() <= k
    p.ss.setGoal(goal)
    p.ss.setOptimizationObjective(_path_length_objective(p, name))
    p.ss.setPlanner(getattr(og, PLANNERS[name].cls_name)(p.si))

    status = _first_solution(p.ss)

    assert status.getStatus() == ob.PlannerStatus.EXACT_SOLUTION, str(status)
    path = p.grasp_space.path_to_array(p.ss.getSolutionPath())
    assert p.si.distance(p.state(path[0]), p.state(START)) <= 1e-9
    assert _refused_motions(p, path) == []
    assert goal.isSatisfied(p.state(path[-1]))

    full = p.finish_path()
    np.testing.assert_allclose(full[: len(path) - 1], path[:-1])
    pre, entry, grasp = full[-3:]
    assert p.si.distance(p.state(pre), p.state(path[-1])) <= 1e-6  # the pre-grasp reached
    assert _refused_motions(p, full) == []
    assert verify_path(p, full) == -1
    assert p.checker.check(grasp).stable
    # the straight approach along the grasp's approach axis at the pre-grasp's
    # opening, then the closing in place
    theta = grasp[2]
    np.testing.assert_allclose([pre[2], entry[2]], [theta, theta])
    np.testing.assert_allclose(entry[[0, 1]], grasp[[0, 1]])
    assert entry[3] == pre[3] >= grasp[3]
    step = entry[:2] - pre[:2]
    axis = np.array([-math.sin(theta), math.cos(theta)])
    assert float(step @ axis) >= 0.02 / p.scene.resolution_m - 1e-6
    assert abs(float(step[0] * axis[1] - step[1] * axis[0])) <= 1e-6


@pytest.mark.parametrize("name", OMPL_PLANNERS)
def test_default_stable_grasp_goal_is_accepted_or_refused(problem, name):
    """Which planners take the stable-grasp goal set on ``problem.ss`` (docs/LIBRARY.md,
    "Driving OMPL yourself").  The others refuse it at once; a short solve of the
    accepting ones says only that they took it, not whether they found a grasp."""
    p = problem
    p.ss.setPlanner(getattr(og, PLANNERS[name].cls_name)(p.si))
    try:
        status = p.ss.solve(ob.timedPlannerTerminationCondition(0.2)).getStatus()
    except RuntimeError as exc:  # BIT*: "only supports goals that can be cast to a sampleable goal region"
        assert name == "bitstar", exc
        status = ob.PlannerStatus.UNRECOGNIZED_GOAL_TYPE
    took = (ob.PlannerStatus.EXACT_SOLUTION, ob.PlannerStatus.APPROXIMATE_SOLUTION, ob.PlannerStatus.TIMEOUT)
    if name in GOAL_REGION_PLANNERS:
        assert status in took, str(status)
    else:
        assert status == ob.PlannerStatus.UNRECOGNIZED_GOAL_TYPE


def test_pregrasp_goal_without_a_stable_grasp_says_what_was_searched():
    # a 100x100 block: wider than the 40-cell opening in every direction
    scene = Scene.from_polygons(shapely.box(30, 30, 129, 129), shape=(160, 160))
    p = GraspProblem(scene, _gripper(), graspable_contour=False)
    searched = r"no stable grasp on the enumeration lattice \(12 orientations, spacing 1 cell"
    with pytest.raises(PlanningError, match=searched) as e:
        p.pregrasp_goal(orientations=12)
    assert "\n" not in str(e.value)


def test_pregrasp_goal_without_a_free_approach(problem):
    problem.approach = TranslationConfig(desired_distance=1.0, min_distance=1.0)  # 1000 cells: off the grid
    with pytest.raises(PlanningError, match="has a free straight approach of approach.min_distance = 1 m"):
        problem.pregrasp_goal(orientations=12)


@pytest.mark.parametrize("k", [0, -1, 2.5, True])
def test_pregrasp_goal_k_must_be_a_whole_number(problem, k):
    with pytest.raises(PlanningError, match="pregrasp_goal: k"):
        problem.pregrasp_goal(k)


def test_finish_path_needs_a_path_to_a_pregrasp(problem):
    p = problem
    with pytest.raises(PlanningError, match="no pre-grasp goal"):
        p.finish_path([START])
    goal = p.pregrasp_goal(k=3, orientations=12)
    assert goal.getStateCount() == 3
    with pytest.raises(PlanningError, match="not at a pre-grasp"):
        p.finish_path([START])
    with pytest.raises(PlanningError, match="no exact solution"):
        p.finish_path()
    pre = np.array(p.grasp_space.get_q(goal.getState(0)))
    full = p.finish_path([START, pre])
    assert len(full) == 4 and p.checker.check(full[-1]).stable


def test_build_problem_takes_the_configs_approach():
    cfg = parse_config(
        {
            "scene": {"polygons": {"shape": [160, 160], "target": [[70, 70], [90, 70], [90, 90], [70, 90]]}},
            "gripper": {"finger_length": 20, "finger_thickness": 4, "palm_thickness": 4, "max_opening": 40},
            "start": list(START),
            "approach": {"desired_distance": 0.04, "min_distance": 0.02},
        }
    )
    p = build_problem(cfg)
    assert p.approach == cfg.approach
    assert p.frame.frame == "image"


#: BFMT* with two goal states: the first just ahead of the start, the second
#: behind the box (in the other order it solves).  Likely cause: BFMT* puts
#: every goal state in its reverse heap but makes only the last one the root
#: of its reverse tree.
_BFMT_TWO_GOALS = """
import math, shapely
from ompl import base as ob, geometric as og
from omplgrasp.gripper import Gripper
from omplgrasp.ompl import pregrasp_goal
from omplgrasp.problem import GraspProblem
from omplgrasp.scene import Scene
scene = Scene.from_polygons(shapely.box(*{target}), [shapely.box(*o) for o in {obstacles}], shape={shape})
p = GraspProblem(scene, Gripper(**{gripper}), start={start})
p.ss.setGoal(pregrasp_goal(p.si, p.grasp_space, [(80.0, 40.0, 0.0, 25.0), (80.0, 120.0, math.pi, 25.0)]))
objective = ob.PathLengthOptimizationObjective(p.si)
objective.setCostThreshold(ob.Cost(math.inf))
p.ss.setOptimizationObjective(objective)
p.ss.setPlanner(og.BFMT(p.si))
print("status:", p.ss.solve(30.0), flush=True)
"""


def test_bfmt_with_two_goal_states_segfaults():
    """Why BFMT* gets one pre-grasp (docs/LIBRARY.md, "Driving OMPL yourself").  If this
    fails, the wheel was fixed: update docs/LIBRARY.md and give BFMT* several."""
    code = textwrap.dedent(_BFMT_TWO_GOALS).format(
        target=TARGET, obstacles=OBSTACLES, shape=SHAPE, gripper=GRIPPER, start=START
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert proc.returncode == -signal.SIGSEGV, (proc.returncode, proc.stdout[-500:], proc.stderr[-1000:])


def test_bfmt_pipeline_does_not_crash_the_process(tmp_path):
    """BFMT* of the wheel segfaults on a goal of several states (the far start of Fig. 3
    did, exit 139): the two-phase pipeline gives it the best pre-grasp alone."""
    import subprocess
    import sys
    from pathlib import Path

    config = Path(__file__).resolve().parents[1] / "configs" / "paper_fig3_far.yaml"
    # the config's parameters are potential_bfs's: dropped with the planner
    cmd = [sys.executable, "-m", "omplgrasp", "plan", str(config), "--set", "planner.name=bfmt"]
    cmd += ["--set", "planner.params={}"]
    proc = subprocess.run(
        [*cmd, "--json", str(tmp_path / "r.json"), "--quiet"], capture_output=True, text=True, timeout=300
    )
    assert proc.returncode == 0, (proc.returncode, proc.stderr[-1000:])
