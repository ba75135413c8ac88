"""The library refuses bad arguments with typed errors and stops when told."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from omplgrasp.collision import Footprint
from omplgrasp.config import load_config
from omplgrasp.errors import PlanningError
from omplgrasp.ompl.validity import verify_path
from omplgrasp.planners import make_planner
from omplgrasp.problem import build_problem

CONFIGS = Path(__file__).resolve().parents[1] / "configs"


@pytest.fixture(scope="module")
def problem():
    return build_problem(load_config(CONFIGS / "paper_fig3_far.yaml"))


@pytest.mark.parametrize(
    "start", [(math.nan, 100, 0, 30), (100, math.inf, 0, 30), (100, 100, 0), ("a", 1, 2, 3), None, 5]
)
def test_a_start_that_is_not_four_finite_numbers_is_a_planning_error(problem, start):
    with pytest.raises(PlanningError, match=r"^start: .* (four|4)") as info:
        problem.set_start(start)
    assert "\n" not in str(info.value)


def test_non_finite_configurations_are_off_the_grid(problem):
    assert problem.collider.code((math.nan, 100, 0, 30)) == Footprint.OUT_OF_BOUNDS
    codes = problem.collider.codes(np.array([[math.nan, 1, 0, 1], [100, 100, 0, math.inf], problem.start]))
    assert codes.tolist() == [Footprint.OUT_OF_BOUNDS, Footprint.OUT_OF_BOUNDS, Footprint.FREE]


def test_a_non_finite_start_given_to_ompl_is_an_invalid_start(problem):
    from ompl import base as ob

    p = build_problem(load_config(CONFIGS / "paper_fig3_far.yaml"))
    state = p.si.allocState()
    p.grasp_space.set_state(state, (math.nan, 100.0, 0.0, 30.0))
    p.ss.clearStartStates()
    p.ss.setStartState(state)
    p.ss.setPlanner(make_planner("potential_bfs", p.si, {}))
    status = p.ss.solve(ob.PlannerTerminationCondition(lambda: False))
    assert status.getStatus() == ob.PlannerStatus.INVALID_START


@pytest.mark.parametrize("params", [[1, 2], "max_grasps=3", 3])
def test_planner_params_that_are_not_a_mapping_are_a_planning_error(problem, params):
    with pytest.raises(PlanningError, match="planner.params"):
        make_planner("potential_bfs", problem.si, params)


def test_the_graspable_contour_lattice_stops_when_told():
    """Stopped before it is done, the wrench's lattice narrows nothing: the whole contour attracts."""
    cfg = load_config(CONFIGS / "paper_fig4_coarse.yaml")
    full = build_problem(cfg)
    cut = build_problem(cfg, stop=lambda: True)
    border = cut.scene.target & ~cut.scene.excluded
    assert ((full.fields.border == 0) != border).any()  # the lattice narrowed the contour
    reached = cut.fields.border == 0
    assert reached.sum() > (full.fields.border == 0).sum()


def test_a_huge_time_limit_set_through_the_library_is_held_at_the_bound():
    """OMPL's timer overflows near 9.2e9 s (it then stops at once); the library holds the limit at 1e6 s."""
    from omplgrasp.plan import plan

    cfg = load_config(CONFIGS / "paper_fig3_over.yaml")
    res = plan(cfg.with_planner("potential_bfs", time_limit=1e10, params={"max_grasps": 1}))
    assert res.solved, res.reason


@pytest.mark.parametrize("min_overlap", [0.0, 1.0, 8.0])
def test_the_papers_planner_keeps_the_configured_stability_test(min_overlap):
    """Every grasp the planner reports passes the configured ``gripper.min_overlap``,
    and ``plan()`` drops none of them on its re-check."""
    from omplgrasp.plan import run_problem

    cfg = load_config(CONFIGS / "paper_fig3_far.yaml", overrides={"gripper.min_overlap": min_overlap})
    problem = build_problem(cfg)
    calls = iter(range(60))
    res = run_problem(problem, cfg, termination=lambda: next(calls, None) is None)
    found = problem.ss.getPlanner().grasps()
    assert found and res.solved
    assert all(problem.checker.check(g.q).stable for g in found)
    assert all(g.overlap >= min_overlap - 1e-9 for g in res.grasps)
    assert len(res.grasps) == len(found)


def test_a_limit_spent_building_the_problem_says_so():
    from omplgrasp.plan import plan

    cfg = load_config(CONFIGS / "paper_fig3_far.yaml").with_planner("potential_bfs", time_limit=1e-9)
    res = plan(cfg)
    assert res.status == "timeout" and not res.grasps
    assert "while the problem was built" in res.reason and "planner.time_limit" in res.reason


def test_a_path_with_a_non_finite_state_is_not_free(problem):
    q = list(problem.start)
    for bad in ([math.nan, q[1], q[2], q[3]], [math.nan] * 4, [math.inf, q[1], q[2], q[3]]):
        assert verify_path(problem, np.array([q, bad])) == 0
        assert verify_path(problem, np.array([q, q, bad])) == 1
    assert verify_path(problem, np.array([[math.nan] * 4, q])) == 0
    with pytest.raises(ValueError, match=r"\(N, 4\)"):
        verify_path(problem, np.zeros((3, 3)))


def test_plan_takes_a_path_and_refuses_what_is_not_a_config():
    from omplgrasp.errors import ConfigError
    from omplgrasp.plan import plan

    res = plan(CONFIGS / "paper_fig3_over.yaml")
    assert res.solved
    for bad in (5, [1]):
        with pytest.raises(ConfigError, match="not a config"):
            plan(bad)
    with pytest.raises(ConfigError, match="scene: needs one of scene.image"):
        plan()  # no config and no keywords
    for bad in (None, {"scene": {}}, 5):
        with pytest.raises(PlanningError, match="not a Config"):
            build_problem(bad)
    # a mapping is a config's sections, checked as a YAML config is
    with pytest.raises(ConfigError, match="scene: needs one of scene.image"):
        plan({"scene": {}})


@pytest.mark.parametrize("args", [(None,), ({"scene": {}},), (CONFIGS / "paper_fig2.yaml", {1: 2})])
def test_load_config_refuses_what_is_not_a_path_or_a_key(args):
    from omplgrasp.errors import ConfigError

    with pytest.raises(ConfigError, match="not"):
        load_config(*args)


def test_library_example_runs_and_reports_poses():
    """examples/library_api.py, as a newcomer runs it: both plans solved, poses printed."""
    import subprocess
    import sys

    root = Path(__file__).resolve().parents[1]
    proc = subprocess.run(
        [sys.executable, str(root / "examples" / "library_api.py")],
        cwd=root,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "status exact_solution" in proc.stdout and "robot (table frame)" in proc.stdout
    assert "from an array: exact_solution" in proc.stdout


def test_warmup_outside_plan_prints_nothing_of_ompl():
    """A script that loads the kernels itself (a stack's start-up) sees no OMPL info lines."""
    import subprocess
    import sys

    code = "from omplgrasp.warmup import warmup; warmup()"
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    lines = [x for x in (proc.stdout + proc.stderr).splitlines() if "nanobind" not in x and "leaked" not in x]
    assert not [x for x in lines if x.startswith(("Info:", "Warning:", "Debug:"))], lines
