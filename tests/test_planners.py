"""Every registered planner against the planner contract, and the paper's planner in depth.

* the contract: ``run_problem`` and the raw OMPL level (``ss.solve``, ``ss.clear``,
  ``ss.solve``) on three scenes, every returned path re-verified;
* the shipped paper configs, 10 seeds each, the paths cross-checked with FCL;
* determinism, time limits, exhausted searches, ``make_planner`` errors and the
  parameters of ``potential_bfs``.

Time limits are small; only ``test_time_limit_is_honoured`` looks at the clock
(with a generous margin).
"""

from __future__ import annotations

import glob
import math
import os

import numpy as np
import pytest
import shapely
import shapely.affinity
from ompl import base as ob
from ompl import geometric as og
from support import GRIPPER, checked_states, fcl_with_band

from omplgrasp.candidates import enumerate_grasps
from omplgrasp.config import load_config, parse_config
from omplgrasp.errors import PlanningError
from omplgrasp.gripper import Gripper
from omplgrasp.ompl import PathLengthObjective, pregrasp_goal
from omplgrasp.ompl.validity import FclCollider
from omplgrasp.plan import PlanResult, run_problem, verify_path
from omplgrasp.planners import PLANNERS, PotentialBestFirst, TwoPhasePlanner, make_planner
from omplgrasp.planners.potential_bfs import PARAMETERS as BFS_PARAMETERS
from omplgrasp.problem import GraspProblem, build_problem
from omplgrasp.scene import Scene
from omplgrasp.warmup import warmup

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


@pytest.fixture(scope="session", autouse=True)
def warm():
    return warmup()


# -- scenes ---------------------------------------------------------------------------

_BOX = "POLYGON((55 50, 75 50, 75 79, 55 79, 55 50))"
_OBSTACLES = [
    "POLYGON((90 55, 98 55, 98 75, 90 75, 90 55))",
    "POLYGON((20 95, 32 95, 32 107, 20 107, 20 95))",
]


def _polygon_config(obstacles):
    return parse_config(
        {
            "scene": {"polygons": {"target": _BOX, "obstacles": obstacles, "shape": [140, 140]}},
            "gripper": dict(GRIPPER),
            # above the box, the fingers pointing at it
            "start": [70, 112, math.pi, 60],
            "planner": {"orientations": 12, "goals": 20},
        }
    )


def _scene_config(name: str):
    if name == "box":
        return _polygon_config([])
    if name == "box_obstacles":
        return _polygon_config(_OBSTACLES)
    # a camera image: the centre peg of Fig. 3, the start over it
    cfg = load_config(os.path.join(ROOT, "configs", "paper_fig3_over.yaml"))
    return cfg.with_planner(cfg.planner.name, orientations=12, goals=20)


SCENES = ["box", "box_obstacles", "camera"]

#: planners that must solve the contract scenes (the KPIECE planners often do
#: not within the small time limits here: their tree grows in few projection cells)
RELIABLE = {
    "potential_bfs",
    "rrt",
    "rrtconnect",
    "rrtstar",
    "informedrrtstar",
    "sorrtstar",
    "bitstar",
    "fmt",
    "bfmt",
}


def _same_q(a, b, tol=1e-6) -> bool:
    d = np.asarray(a, float) - np.asarray(b, float)
    d[2] = math.remainder(d[2], 2 * math.pi)
    return bool(np.all(np.abs(d) <= tol))


def _check_path(problem: GraspProblem, path: np.ndarray, start, ends) -> None:
    """A verified path: from the start to one of ``ends``, every state on the grid
    and free, every motion valid (the grid at OMPL's resolution, then OMPL's checkMotion)."""
    path = np.asarray(path, float)
    assert path.ndim == 2 and path.shape[1] == 4 and len(path) >= 2
    assert _same_q(path[0], start)
    assert any(_same_q(path[-1], e) for e in ends)
    h, w = problem.scene.shape
    g = problem.gripper
    assert np.all((path[:, 0] >= 0) & (path[:, 0] <= w - 1) & (path[:, 1] >= 0) & (path[:, 1] <= h - 1))
    assert np.all((path[:, 3] >= g.min_opening - 1e-9) & (path[:, 3] <= g.max_opening + 1e-9))
    for q in path:
        assert problem.si.satisfiesBounds(problem.state(q))
        assert problem.collider.is_free(q), q
    assert verify_path(problem, path) == -1


def _approach_setup(problem: GraspProblem, name: str, pregrasps):
    """The raw OMPL level of the two-phase pipeline: the planner's registered
    objective and the pre-grasps as OMPL GoalStates."""
    ss = og.SimpleSetup(problem.si)
    ss.setStartState(problem.state(problem.start))
    ss.setGoal(pregrasp_goal(problem.si, problem.grasp_space, pregrasps))
    kind = PLANNERS[name].objective
    objective = {"python": PathLengthObjective, "cpp": ob.PathLengthOptimizationObjective}.get(kind)
    if objective is not None:
        obj = objective(problem.si)
        obj.setCostThreshold(ob.Cost(math.inf))  # the first solution satisfies
        ss.setOptimizationObjective(obj)
    return ss


def _first_solution(ss, seconds: float):
    timed = ob.timedPlannerTerminationCondition(seconds)
    exact = ob.exactSolnPlannerTerminationCondition(ss.getProblemDefinition())
    return ss.solve(ob.plannerOrTerminationCondition(timed, exact))


# -- 1. the contract ----------------------------------------------------------------------


@pytest.mark.parametrize("scene", SCENES)
@pytest.mark.parametrize("name", sorted(PLANNERS))
def test_planner_contract(name, scene):
    cfg = _scene_config(scene)
    params = {"max_grasps": 2} if name == "potential_bfs" else {}
    expected = name in RELIABLE
    cfg = cfg.with_planner(name, time_limit=1.5 if expected else 0.75, params=params)

    # the whole job: run_problem
    problem = build_problem(cfg)
    res = run_problem(problem, cfg)
    assert isinstance(res, PlanResult)
    assert res.status in ("exact_solution", "timeout", "exhausted", "infeasible")
    if expected:
        assert res.solved, (res.status, res.reason)
    if res.solved:
        for g in res.grasps:
            assert problem.checker.check(g.q).stable
        _check_path(problem, res.path, problem.start, [res.grasps[0].q])
    else:
        assert res.reason

    # the raw OMPL level: solve, clear, solve again
    problem = build_problem(cfg)
    if name == "potential_bfs":
        ss, ends = problem.ss, None  # the stable-grasp goal and the potential objective
    else:
        cands = enumerate_grasps(problem.checker, problem.fields.focus, orientations=12)[:20]
        ends = [c.pregrasp for c in cands]
        ss = _approach_setup(problem, name, ends)
    planner = make_planner(name, problem.si, {})
    ss.setPlanner(planner)
    for attempt in range(2):
        if attempt:
            ss.clear()
            assert not ss.haveSolutionPath()
        # it stops at the first exact solution: the limit only bounds a failure
        # (a loaded machine may need several times the usual second)
        status = _first_solution(ss, 10.0 if expected else 0.5)
        assert isinstance(status, ob.PlannerStatus)
        if expected:
            assert status.getStatus() == ob.PlannerStatus.EXACT_SOLUTION, str(status)
        if status.getStatus() == ob.PlannerStatus.EXACT_SOLUTION:
            assert ss.haveExactSolutionPath()
            path = problem.grasp_space.path_to_array(ss.getSolutionPath())
            if ends is None:
                assert problem.checker.check(path[-1]).stable
                _check_path(problem, path, problem.start, [path[-1]])
            else:
                _check_path(problem, path, problem.start, ends)


def test_registry_names_the_offered_planners():
    assert "potential_bfs" in PLANNERS
    for name, info in PLANNERS.items():
        assert info.objective in ("potential", "cpp", "python", "none")
        if name != "potential_bfs":
            assert hasattr(og, info.cls_name)
    # not offered: crash or hang in the wheel
    assert not {"prm", "prmstar", "aorrtc"} & set(PLANNERS)


def test_pipeline_is_an_ompl_planner(box_problem_cfg):
    cfg = box_problem_cfg.with_planner("rrtconnect", time_limit=2.0)
    problem = build_problem(cfg)
    res = run_problem(problem, cfg)
    assert res.solved
    planner = problem.ss.getPlanner()
    assert isinstance(planner, TwoPhasePlanner)
    assert planner.getName() == res.planner == "TwoPhase[RRTConnect]"
    own = planner.path()
    # the result leaves the planner's path for the straight approach from the pre-grasp (3 last
    # states); on the way it keeps the planner's positions and turns, its opening held steady
    kept = len(res.path) - 3
    assert 1 <= kept <= len(own)
    assert all(_same_q((*a[:3], 0), (*b[:3], 0)) for a, b in zip(own[:kept], res.path[:kept]))
    d, pre = res.path[:, 3], res.path[kept, 3]  # each opening: the planner's, the one before, the pre-grasp's
    assert all(d[i] in (own[i][3], d[i - 1], pre) for i in range(1, kept))
    assert _same_q(own[-1], res.path[-1])
    assert planner.stats()["candidates"] > 0


@pytest.fixture
def box_problem_cfg():
    return _scene_config("box_obstacles")


def test_run_problem_twice_on_one_problem(box_problem_cfg):
    cfg = box_problem_cfg
    problem = build_problem(cfg)
    first = run_problem(problem, cfg.with_planner("potential_bfs", params={"max_grasps": 1}))
    assert first.solved
    second = run_problem(problem, cfg.with_planner("rrt", time_limit=2.0))
    assert second.solved, (second.status, second.reason)
    _check_path(problem, second.path, problem.start, [second.grasps[0].q])
    assert problem.ss.getProblemDefinition().getSolutionCount() == 1


# -- 2. the paper's planner on the shipped configs ----------------------------------------------

PAPER_CONFIGS = sorted(
    os.path.basename(p)
    for p in glob.glob(os.path.join(ROOT, "configs", "paper_*.yaml"))
    if load_config(p).planner.name == "potential_bfs"
)
SEEDS = range(1, 11)
_PAPER_RUNS: dict = {}


def _paper_runs(config: str):
    """``[(problem, result), ...]`` for seeds 1..10 (cached per config).

    The shipped configs with ``max_grasps = 1``: the search stops at its first
    stable grasp (the shipped 5 s limit, but some configs would use all of it
    to collect up to 8 grasps on 10 seeds).
    """
    if config not in _PAPER_RUNS:
        cfg = load_config(os.path.join(ROOT, "configs", config))
        runs = []
        for seed in SEEDS:
            params = dict(cfg.planner.params, max_grasps=1)
            # the first grasp ends the run; the limit is far above the slowest seed (about 1.3 s)
            c = cfg.with_planner("potential_bfs", seed=seed, time_limit=30.0, params=params)
            problem = build_problem(c)
            runs.append((problem, run_problem(problem, c)))
        _PAPER_RUNS[config] = runs
    return _PAPER_RUNS[config]


def test_paper_configs_are_shipped():
    assert len(PAPER_CONFIGS) >= 6


@pytest.mark.parametrize("config", PAPER_CONFIGS)
def test_paper_config_finds_a_stable_grasp_for_every_seed(config):
    for seed, (problem, res) in zip(SEEDS, _paper_runs(config)):
        assert res.solved, (config, seed, res.status, res.reason)
        assert res.planner.startswith("PotentialBestFirst")
        for g in res.grasps:
            check = problem.checker.check(g.q)
            assert check.stable, (config, seed, g.q)
            assert problem.collider.is_free(g.q)
        assert _same_q(res.path[0], problem.start), (config, seed)
        assert np.allclose(res.path[-1], res.grasps[0].q), (config, seed)
        assert verify_path(problem, res.path) == -1, (config, seed)


@pytest.mark.parametrize("config", PAPER_CONFIGS)
def test_paper_config_paths_are_collision_free_by_fcl(config):
    runs = _paper_runs(config)
    problem0 = runs[0][0]
    fcl = fcl_with_band(problem0)
    exact = FclCollider.from_scene(problem0.scene, problem0.gripper)
    checked = near = 0
    for seed, (problem, res) in zip(SEEDS, runs):
        assert res.solved
        for q in checked_states(problem, res.path):
            checked += 1
            shifted = (q[0] + 1.0, q[1] + 1.0, q[2], q[3])
            assert fcl.is_free(shifted), (config, seed, tuple(q))
            near += not exact.is_free(q)
    assert checked >= 2 * len(SEEDS)
    # most checked states are clear of everything even for the unshrunk polygons
    assert near <= 0.25 * checked, (near, checked)


# -- 3. determinism -----------------------------------------------------------------------------


def _bfs_runs(cfg, seed: int, n: int):
    c = cfg.with_planner("potential_bfs", seed=seed, time_limit=10.0, params={"max_grasps": 3})
    out = []
    for _ in range(n):
        problem = build_problem(c)
        res = run_problem(problem, c)
        assert res.solved
        out.append((problem, res))
    return out


def test_same_seed_same_grasps_and_search(box_problem_cfg):
    trees = {}
    for seed in (1, 2, 3):
        runs = _bfs_runs(box_problem_cfg, seed, 2)
        (p1, r1), (p2, r2) = runs
        assert np.array_equal([g.q for g in r1.grasps], [g.q for g in r2.grasps])
        assert np.array_equal(r1.tree, r2.tree)
        for key in ("expansions", "validity_checks", "local_minima", "retractions"):
            assert r1.stats[key] == r2.stats[key], key
        trees[seed] = r1.tree
    # different seeds may differ (the random walks); here at least one pair does
    assert not (np.array_equal(trees[1], trees[2]) and np.array_equal(trees[2], trees[3]))


def test_same_seed_same_path(box_problem_cfg):
    runs = _bfs_runs(box_problem_cfg, 1, 4)
    first = runs[0][1].path
    for _, res in runs[1:]:
        assert res.path.shape == first.shape and np.array_equal(res.path, first)


# -- 4. time limits and exhausted searches --------------------------------------------------------


def _ring_problem() -> GraspProblem:
    """The target inside an obstacle ring no finger fits in; free space around the start.

    A one-cell slit in the ring lets the free space in (so no up-front test
    proves the target unreachable) but no part of the gripper through."""
    ring = shapely.Point(150, 150).buffer(24).difference(shapely.Point(150, 150).buffer(20))
    ring = ring.difference(shapely.box(149.5, 120, 150.5, 132))
    scene = Scene.from_polygons(shapely.box(144, 144, 156, 156), [ring], shape=(300, 300))
    gripper = Gripper(finger_length=16, finger_thickness=3, palm_thickness=4, min_opening=0, max_opening=30)
    return GraspProblem(scene, gripper, start=(60.0, 60.0, 0.0, 30.0))


def test_termination_condition_is_honoured():
    """The search stops as soon as its termination condition says so: counted
    calls, not the clock (the compiled loop returns between batches)."""
    problem = _ring_problem()
    assert not enumerate_grasps(problem.checker, problem.fields.focus, orientations=12)
    planner = make_planner("potential_bfs", problem.si, {})
    problem.ss.setPlanner(planner)
    calls = {"n": 0, "after": 0}

    def stop():
        calls["n"] += 1
        if calls["n"] > 20:
            calls["after"] += 1
            return True
        return False

    status = problem.ss.solve(ob.PlannerTerminationCondition(stop))
    assert status.getStatus() == ob.PlannerStatus.TIMEOUT
    assert calls["after"] <= 2  # it returned at once, without searching on
    assert planner.grasps() == [] and planner.stats()["expansions"] > 0


def test_time_limit_is_honoured():
    """TIMING (generous): a 0.2 s limit on a scene without any grasp returns in well under 1.2 s."""
    cfg = parse_config(
        {"scene": {"polygons": {"target": _BOX, "shape": [140, 140]}}, "start": [70, 112, 0, 60]}
    ).with_planner("potential_bfs", time_limit=0.2)
    # the same through run_problem: planner.time_limit bounds the whole run
    cfg = parse_config(
        {"scene": {"polygons": {"target": _BOX, "shape": [140, 140]}}, "start": [70, 112, 0, 60]}
    ).with_planner("potential_bfs", time_limit=0.2)
    res = run_problem(_ring_problem(), cfg)
    assert res.status == "timeout"
    assert res.stats["time_s"] < 0.2 + 1.0


def test_exhausted_search_is_infeasible():
    """A tiny pocket walled in on every side but for a one-cell slit (free space
    leaks out, the gripper does not): the search runs out of configurations."""
    frame = shapely.box(2, 2, 22, 22).difference(shapely.box(4, 4, 20, 20))
    frame = frame.difference(shapely.box(11.5, 1, 12.5, 5))
    scene = Scene.from_polygons(shapely.box(30, 30, 35, 35), [frame], shape=(40, 40))
    gripper = Gripper(finger_length=6, finger_thickness=1.5, palm_thickness=1.5, min_opening=0, max_opening=6)
    problem = GraspProblem(scene, gripper, start=(12.0, 12.0, 0.0, 6.0))
    # the target itself can be grasped, just not from inside the pocket
    assert enumerate_grasps(problem.checker, problem.fields.focus, orientations=12)
    planner = make_planner("potential_bfs", problem.si, {})
    problem.ss.setPlanner(planner)
    status = problem.ss.solve(ob.timedPlannerTerminationCondition(30.0))
    assert status.getStatus() == ob.PlannerStatus.INFEASIBLE
    assert planner.grasps() == []
    assert planner.stats()["solve_s"] < 10.0  # it stopped on its own, long before the limit
    cfg = parse_config(
        {"scene": {"polygons": {"target": _BOX, "shape": [140, 140]}}, "start": [70, 112, 0, 60]}
    ).with_planner("potential_bfs", time_limit=30.0)
    res = run_problem(GraspProblem(scene, gripper, start=(12.0, 12.0, 0.0, 6.0)), cfg)
    assert res.status == "exhausted" and not res.solved and "does not prove" in res.reason


def test_no_grasp_results_from_run_problem():
    problem = _ring_problem()
    base = parse_config(
        {"scene": {"polygons": {"target": _BOX, "shape": [140, 140]}}, "start": [70, 112, 0, 60]}
    )
    # without the best-grasp phase (whose lattice would end the search as exhausted) the clock stops it
    cfg = base.with_planner("potential_bfs", time_limit=0.3, params={"best_grasp": False})
    res = run_problem(problem, cfg)
    assert res.status == "timeout" and not res.solved and res.reason and len(res.path) == 0
    res = run_problem(_ring_problem(), base.with_planner("potential_bfs", time_limit=60.0))
    assert res.status == "exhausted" and res.reason.startswith("no stable grasp on a lattice over the whole")
    res = run_problem(_ring_problem(), base.with_planner("rrt", time_limit=2.0, orientations=12))
    assert res.status == "exhausted" and not res.solved and "no stable grasp" in res.reason


# -- 5. make_planner errors and typed setters ------------------------------------------------------


def test_unknown_planner_lists_the_valid_names(box_problem_cfg):
    problem = build_problem(box_problem_cfg)
    with pytest.raises(PlanningError) as err:
        make_planner("rrt_sharp", problem.si, {})
    msg = str(err.value)
    assert "rrt_sharp" in msg
    for name in PLANNERS:
        assert name in msg


@pytest.mark.parametrize("name", ["rrtstar", "potential_bfs"])
def test_unknown_parameter_lists_the_valid_parameters(box_problem_cfg, name):
    problem = build_problem(box_problem_cfg)
    with pytest.raises(PlanningError) as err:
        make_planner(name, problem.si, {"rnage": 5.0})
    msg = str(err.value)
    assert "rnage" in msg
    wanted = ["max_grasps", "coarse_step", "seed"] if name == "potential_bfs" else ["range", "goal_bias"]
    for pname in wanted:
        assert pname in msg


def test_typed_setters_are_applied(box_problem_cfg):
    problem = build_problem(box_problem_cfg)
    rrtstar = make_planner("rrtstar", problem.si, {"range": 5})
    assert isinstance(rrtstar, og.RRTstar)
    assert rrtstar.getRange() == 5.0
    assert rrtstar.getName() == "RRTstar[range=5]"
    conn = make_planner("rrtconnect", problem.si, {"range": 7.5})
    assert conn.getRange() == 7.5 and conn.getName() == "RRTConnect[range=7.5]"
    rrt = make_planner("rrt", problem.si, {"goal_bias": 0.2, "range": 3.0})
    assert rrt.getGoalBias() == pytest.approx(0.2) and rrt.getRange() == 3.0
    assert rrt.getName() == "RRT[goal_bias=0.2,range=3.0]"
    assert make_planner("rrt", problem.si, {}).getName() == "RRT"
    with pytest.raises(PlanningError, match="range"):
        make_planner("rrt", problem.si, {"range": "far"})
    with pytest.raises(PlanningError, match="range"):
        make_planner("rrt", problem.si, {"range": [1, 2]})


def test_ompl_planner_parameters_reach_the_pipeline(box_problem_cfg):
    cfg = box_problem_cfg.with_planner("rrtconnect", time_limit=2.0, params={"range": 7.5})
    problem = build_problem(cfg)
    res = run_problem(problem, cfg)
    assert res.planner == "TwoPhase[RRTConnect[range=7.5]]"
    assert res.solved


def test_valid_parameter_names_are_parameters(box_problem_cfg):
    from omplgrasp.planners import ompl_params

    problem = build_problem(box_problem_cfg)
    for name in PLANNERS:
        if name == "potential_bfs":
            continue
        assert "up" not in ompl_params(name), name
    with pytest.raises(PlanningError) as err:
        make_planner("rrt", problem.si, {"rnage": 1.0})
    assert ", up" not in str(err.value) and "up," not in str(err.value)


def test_parameter_names_have_no_split_acronyms():
    from omplgrasp.planners import ompl_params

    bad = {
        name: [p for p in ompl_params(name) if "_c_c" in p or "_f_m_t" in p]
        for name in PLANNERS
        if name != "potential_bfs"
    }
    assert not any(bad.values()), bad


# -- 6. potential_bfs parameters by name -------------------------------------------------------------


def test_potential_bfs_parameters_are_applied(box_problem_cfg):
    problem = build_problem(box_problem_cfg)
    given = {"coarse_step": 4.0, "fine_step": 1.0, "max_grasps": 1, "retraction_steps": 5, "seed": 7}
    planner = make_planner("potential_bfs", problem.si, given)
    assert isinstance(planner, PotentialBestFirst)
    assert planner.params() == given  # before setup: what was given
    problem.ss.setPlanner(planner)
    problem.ss.setup()
    resolved = planner.params()
    for key, value in given.items():
        assert resolved[key] == value, key
    assert set(resolved) >= set(BFS_PARAMETERS) - {"seed"}
    assert resolved["near_distance"] == 2 * 4.0  # derived from the coarse step
    assert resolved["far_distance"] == max(8.0, problem.gripper.finger_length)
    status = problem.ss.solve(ob.timedPlannerTerminationCondition(5.0))
    assert status.getStatus() == ob.PlannerStatus.EXACT_SOLUTION
    assert len(planner.grasps()) == 1  # max_grasps = 1 stops at the first
    assert planner.stats()["grasps_found"] == 1
    assert (
        planner.getName() == "PotentialBestFirst[coarse_step=4,fine_step=1,max_grasps=1,retraction_steps=5]"
    )


def test_potential_bfs_max_grasps_bounds_the_grasps(box_problem_cfg):
    counts = {}
    for k in (1, 3):
        problem = build_problem(box_problem_cfg)
        planner = make_planner("potential_bfs", problem.si, {"max_grasps": k})
        problem.ss.setPlanner(planner)
        problem.ss.solve(ob.timedPlannerTerminationCondition(10.0))
        counts[k] = len(planner.grasps())
    assert counts[1] == 1 and counts[3] == 3


def test_potential_bfs_coarse_step_is_a_multiple_of_the_fine_step(box_problem_cfg):
    problem = build_problem(box_problem_cfg)
    planner = make_planner("potential_bfs", problem.si, {"coarse_step": 4.4, "fine_step": 2.0})
    problem.ss.setPlanner(planner)
    problem.ss.setup()
    assert planner.params()["coarse_step"] == 4.0


@pytest.mark.parametrize(
    "params",
    [
        {"max_grasps": -1},
        {"max_grasps": 1.5},
        {"coarse_step": 0},
        {"fine_step": math.inf},
        {"shortcut": "yes"},
    ],
)
def test_potential_bfs_rejects_bad_values(box_problem_cfg, params):
    problem = build_problem(box_problem_cfg)
    (key,) = params
    with pytest.raises(PlanningError, match=f"planner.params.{key}"):
        make_planner("potential_bfs", problem.si, params)


def test_the_reference_has_the_parameter_table_of_the_papers_planner():
    """The configuration reference's table of ``potential_bfs``'s parameters is the one
    made of its parameter table, and that table is what the planner checks and defaults to."""
    from pathlib import Path

    from omplgrasp.planners import potential_bfs as pb

    reference = (Path(__file__).resolve().parents[1] / "docs" / "CONFIGURATION.md").read_text()
    assert pb.parameters_table() in reference, (
        "regenerate it: python -m omplgrasp.config.doc docs/CONFIGURATION.md"
    )
    for name, p in pb.TABLE.items():
        assert pb.PARAMETERS[name] == (p.type, p.help)
        if p.default is not None:
            assert pb.PotentialBestFirst.check_param(name, p.default) == p.default
        if p.low is not None and p.type is not bool:
            with pytest.raises(PlanningError):
                pb.PotentialBestFirst.check_param(name, p.type(p.high * 2 + 1))
