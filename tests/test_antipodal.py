"""The antipodal two-phase baseline: contact pairs sampled on the contour, the
grasps closed from them with the package's stability test, the approach
planned by an OMPL planner (``antipodal_<planner>``)."""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
import shapely.affinity
from ompl import base as ob
from support import GRIPPER

from omplgrasp.antipodal import (
    DEFAULT_SAMPLES,
    MIN_HALF_ANGLE,
    antipodal,
    cone_half_angle,
    contour_points,
    sample_antipodal,
    sample_pairs,
)
from omplgrasp.config import PlannerConfig, parse_config
from omplgrasp.errors import ConfigError, PlanningError
from omplgrasp.grasp import GraspChecker
from omplgrasp.gripper import Gripper
from omplgrasp.plan import run_problem, same_q, verify_path
from omplgrasp.planners import (
    PLANNERS,
    AntipodalCandidates,
    TwoPhasePlanner,
    check_params,
    make_pipeline,
    make_planner,
    pipeline_names,
    split_pipeline_name,
)
from omplgrasp.problem import GraspProblem, build_problem
from omplgrasp.scene import Scene


def _gripper(**changes) -> Gripper:
    return Gripper(**{**GRIPPER, **changes})


def _box_scene() -> Scene:
    return Scene.from_polygons(shapely.box(40, 40, 60, 69), shape=(120, 120))


def _disc_scene(radius: float = 15.0) -> Scene:
    return Scene.from_polygons(shapely.Point(60, 60).buffer(radius, 64), shape=(120, 120))


def _checker(scene: Scene, friction: float = 0.0) -> GraspChecker:
    return GraspChecker(scene, _gripper(), friction=friction)


def _focus(scene: Scene) -> np.ndarray:
    return GraspProblem(scene, _gripper()).fields.focus


def _pairs(scene: Scene, friction: float = 0.0, **kw):
    g = _gripper()
    kw = {"samples": 2000, "seed": 1, **kw}
    return sample_pairs(
        scene.target,
        half_angle=cone_half_angle(friction),
        min_width=g.min_opening,
        max_width=g.max_opening,
        **kw,
    )


# -- contact pairs ---------------------------------------------------------------------------


def test_contour_normals_point_into_the_target():
    scene = _box_scene()
    pts, nrm = contour_points(scene.target)
    rows, cols = np.nonzero(scene.target)
    assert len(pts) > 0 and np.allclose(np.hypot(*nrm.T), 1.0)
    left = pts[:, 0] == cols.min()
    top = pts[:, 1] == rows.min()
    middle = (pts[:, 1] > rows.min() + 8) & (pts[:, 1] < rows.max() - 8)
    assert np.allclose(nrm[left & middle], [1.0, 0.0], atol=1e-6)  # the left face: +x, into the box
    centre = (pts[:, 0] > cols.min() + 8) & (pts[:, 0] < cols.max() - 8)
    assert np.allclose(nrm[top & centre], [0.0, 1.0], atol=1e-6)  # the top face (small y): +y


def test_the_frictionless_cone_covers_the_error_of_the_normals():
    """MIN_HALF_ANGLE against the fitted normals of straight faces at 19 orientations."""
    errors = []
    for degrees in np.linspace(0, 90, 19):
        box = shapely.affinity.rotate(shapely.box(40, 40, 100, 80), degrees, origin=(70, 60))
        pts, nrm = contour_points(Scene.from_polygons(box, shape=(140, 140)).target)
        corners = np.array(box.exterior.coords[:-1])
        far = np.hypot(*(pts[:, None, :] - corners[None, :, :]).transpose(2, 0, 1)).min(axis=1) > 8
        a = math.radians(degrees)
        faces = np.array([[math.cos(a), math.sin(a)], [-math.sin(a), math.cos(a)]])
        errors.extend(np.arccos(np.clip(np.abs(nrm[far] @ faces.T).max(axis=1), -1, 1)))
    assert np.percentile(errors, 99) < MIN_HALF_ANGLE


def test_box_pairs_include_both_pairs_of_parallel_faces():
    scene = _box_scene()
    rows, cols = np.nonzero(scene.target)
    pairs = _pairs(scene)
    assert len(pairs) > 0 and pairs.complete and pairs.samples == 2000
    x = np.sort(np.column_stack([pairs.p1[:, 0], pairs.p2[:, 0]]), axis=1)
    y = np.sort(np.column_stack([pairs.p1[:, 1], pairs.p2[:, 1]]), axis=1)
    across = (x[:, 0] == cols.min()) & (x[:, 1] == cols.max()) & (y[:, 0] == y[:, 1])
    along = (y[:, 0] == rows.min()) & (y[:, 1] == rows.max()) & (x[:, 0] == x[:, 1])
    assert across.sum() >= 3 and along.sum() >= 3
    assert set(np.round(pairs.width[across], 6)) == {cols.max() - cols.min() + 1.0}
    assert set(np.round(pairs.width[along], 6)) == {rows.max() - rows.min() + 1.0}
    # every pair: within both cones, its width in the opening; each unordered pair once
    assert antipodal(pairs.p1, pairs.n1, pairs.p2, pairs.n2, MIN_HALF_ANGLE).all()
    assert (pairs.width <= GRIPPER["max_opening"]).all()
    keys = {tuple(sorted([tuple(a), tuple(b)])) for a, b in zip(pairs.p1, pairs.p2)}
    assert len(keys) == len(pairs)


def test_the_opening_bounds_the_pairs():
    scene = _box_scene()  # 21 x 30 cells
    g = _gripper()
    pairs = sample_pairs(
        scene.target, half_angle=MIN_HALF_ANGLE, min_width=0, max_width=25, samples=2000, seed=1
    )
    assert len(pairs) > 0 and (pairs.width <= 25).all()
    assert (np.abs(pairs.p1[:, 1] - pairs.p2[:, 1]) < 2).all()  # across the box only
    assert (
        len(sample_pairs(scene.target, half_angle=0.05, min_width=0, max_width=20, samples=500, seed=1)) == 0
    )
    assert g.max_opening == 60


@pytest.mark.parametrize("friction", [0.0, 0.3])
def test_every_sampled_grasp_passes_the_stability_test(friction):
    scene = _box_scene()
    checker = _checker(scene, friction)
    found = sample_antipodal(checker, _focus(scene), samples=1000, seed=2)
    assert found.complete and len(found.candidates) > 0
    for c in found.candidates:
        check = checker.check(c.q)
        assert check.stable, (c.q, check.reason)
        assert check.overlap + friction * c.q[3] >= checker.min_overlap - 1e-9
        assert checker.collider.is_free(c.q) and checker.collider.is_free(c.pregrasp)
        assert c.pregrasp[2] == c.q[2] and c.pregrasp[3] >= c.q[3]
    distances = [c.focus_distance for c in found.candidates]
    assert distances == sorted(distances)  # ranked as the lattice's: by focus distance
    # both pairs of faces are grasped, from either side
    axes = {round(math.remainder(c.q[2], math.pi), 2) for c in found.candidates}
    assert {0.0, round(math.pi / 2, 2)} <= {abs(a) for a in axes}
    assert {round(c.q[2], 2) for c in found.candidates} >= {
        0.0,
        round(math.pi / 2, 2),
        round(-math.pi / 2, 2),
    }


def test_disc_with_friction_pairs_pass_near_the_centre():
    radius, mu = 15.0, 0.3
    scene = _disc_scene(radius)
    half = cone_half_angle(mu)
    assert half == pytest.approx(math.atan(mu))
    pairs = _pairs(scene, mu)
    assert len(pairs) > 20
    # the chord of every kept pair passes within R sin(half-angle) of the centre (a cell for the grid)
    axis = pairs.p2 - pairs.p1
    rel = np.array([60.0, 60.0]) - pairs.p1
    off = np.abs(axis[:, 0] * rel[:, 1] - axis[:, 1] * rel[:, 0]) / np.hypot(*axis.T)
    assert (off <= radius * math.sin(half) + 1.0).all()
    angles = np.remainder(np.arctan2(axis[:, 1], axis[:, 0]), math.pi)
    assert np.ptp(angles) > 2.5  # chords in every direction
    # the cone test itself: a tangent chord fails even this wide cone, a diameter passes
    a = np.array([math.cos(0.3), math.sin(0.3)])
    t = np.array([-a[1], a[0]])
    for depth, ok in ((0.8, False), (0.5, False), (0.1, True)):
        chord = math.sqrt(1 - depth**2)
        p1, p2 = radius * (depth * t - chord * a), radius * (depth * t + chord * a)
        n1, n2 = -p1 / radius, -p2 / radius  # inward normals of the circle
        assert bool(antipodal(p1, n1, p2, n2, half)) is ok
    # grasps are found, and every one is stable under the configured test
    checker = _checker(scene, mu)
    found = sample_antipodal(checker, _focus(scene), samples=1000, seed=1)
    assert len(found.candidates) > 0
    assert all(checker.check(c.q).stable for c in found.candidates)


def test_same_seed_same_grasps():
    scene = _disc_scene()
    checker, focus = _checker(scene, 0.3), _focus(scene)

    def qs(seed):
        return [c.q for c in sample_antipodal(checker, focus, samples=400, seed=seed).candidates]

    assert qs(7) == qs(7)
    assert qs(7) != qs(8)
    a, b = _pairs(scene, 0.3, seed=3), _pairs(scene, 0.3, seed=3)
    assert np.array_equal(a.p1, b.p1) and np.array_equal(a.p2, b.p2)


def test_stop_cuts_the_sampling_short():
    scene = _box_scene()
    found = sample_antipodal(_checker(scene), _focus(scene), samples=1000, seed=1, stop=lambda: True)
    assert not found.complete and found.candidates == [] and found.pairs.samples == 0
    assert found.describe().startswith("0 of 1000 first contacts sampled")


# -- the pipeline ----------------------------------------------------------------------------

_BOX = "POLYGON((55 50, 75 50, 75 79, 55 79, 55 50))"
_OBSTACLES = [
    "POLYGON((90 55, 98 55, 98 75, 90 75, 90 55))",
    "POLYGON((20 95, 32 95, 32 107, 20 107, 20 95))",
]


def _scene_config(name="antipodal_rrtconnect", **planner):
    return parse_config(
        {
            "scene": {"polygons": {"target": _BOX, "obstacles": _OBSTACLES, "shape": [140, 140]}},
            "gripper": dict(GRIPPER),
            "start": [70, 112, math.pi, 60],
            "planner": {"name": name, "time_limit": 5.0, "seed": 1, **planner},
        }
    )


def test_plan_with_antipodal_rrtconnect_ends_at_a_stable_grasp():
    cfg = _scene_config(samples=500)
    problem = build_problem(cfg)
    res = run_problem(problem, cfg)
    assert res.solved, (res.status, res.reason)
    assert res.planner == "Antipodal[RRTConnect]"
    planner = problem.ss.getPlanner()
    assert isinstance(planner, TwoPhasePlanner) and isinstance(planner.generator, AntipodalCandidates)
    assert planner.generator.samples == 500 and planner.generator.seed == 1
    assert res.stats["candidates"] > 0 and res.stats["pairs"] > 0
    assert verify_path(problem, res.path) < 0
    assert same_q(res.path[0], problem.start) and same_q(res.path[-1], res.grasps[0].q)
    assert problem.checker.check(res.path[-1]).stable
    assert res.stats["first_grasp_s"] is not None and res.stats["first_grasp_s"] <= res.stats["time_s"]
    # the grasp reached is one of the sampled ones
    assert any(same_q(c.q, res.grasps[0].q) for c in planner.candidates())


def test_pipeline_seed_gives_the_same_candidates():
    cfg = _scene_config(samples=300)
    runs = []
    for _ in range(2):
        problem = build_problem(cfg)
        planner = make_pipeline("antipodal_rrtconnect", problem.si, {}, samples=300, seed=11)
        problem.ss.setPlanner(planner)
        problem.ss.solve(ob.timedPlannerTerminationCondition(5.0))
        runs.append([c.q for c in planner.candidates()])
    assert runs[0] and runs[0] == runs[1]


def test_target_wider_than_the_opening_is_exhausted_not_infeasible():
    # a nearly convex box wider than the opening: the up-front test says so
    wide = parse_config(
        {
            "scene": {
                "polygons": {
                    "target": "POLYGON((60 60, 140 60, 140 140, 60 140, 60 60))",
                    "shape": [200, 200],
                }
            },
            "gripper": dict(GRIPPER),
            "start": [100, 28, 0.0, 60],
            "planner": {"name": "antipodal_rrtconnect", "time_limit": 10.0},
        }
    )
    res = run_problem(build_problem(wide), wide)
    assert res.status == "exhausted" and not res.solved
    # a cross of arms wider than the opening (not nearly convex: the sampler itself runs)
    arm, half = 30, 45
    cross = shapely.box(70 - half, 70 - arm / 2, 70 + half, 70 + arm / 2).union(
        shapely.box(70 - arm / 2, 70 - half, 70 + arm / 2, 70 + half)
    )
    cfg = parse_config(
        {
            "scene": {"polygons": {"target": cross.wkt, "shape": [140, 140]}},
            "gripper": {"finger_length": 20, "finger_thickness": 4, "palm_thickness": 4, "max_opening": 20},
            "start": [15, 15, 0.0, 20],
            "planner": {"name": "antipodal_rrtconnect", "time_limit": 10.0, "samples": 1000},
        }
    )
    res = run_problem(build_problem(cfg), cfg)
    assert res.status == "exhausted" and res.reason_code == "samples_exhausted", (res.status, res.reason)
    assert res.reason.startswith("no stable grasp from the antipodal samples (1000 first contacts sampled")
    assert "does not prove" in res.reason  # the samples ran out: it ended on its own, not at the limit


def test_stop_during_sampling_is_a_timeout():
    cfg = _scene_config()
    problem = build_problem(cfg)
    res = run_problem(problem, cfg, termination=lambda: True)
    assert res.status == "timeout" and not res.solved


# -- names, parameters, config ---------------------------------------------------------------


def test_every_two_phase_planner_has_an_antipodal_name():
    names = pipeline_names()
    ompl = [n for n in PLANNERS if n != "potential_bfs"]
    assert {f"antipodal_{n}" for n in ompl} | set(PLANNERS) == set(names)
    assert "antipodal_potential_bfs" not in names


def test_antipodal_names_in_configs_and_pipelines():
    cfg = _scene_config("antipodal_rrtstar", samples=123, params={"range": 5.0})
    assert cfg.planner.name == "antipodal_rrtstar" and cfg.planner.samples == 123
    assert PlannerConfig().samples == DEFAULT_SAMPLES
    problem = build_problem(cfg)
    planner = make_pipeline(cfg.planner.name, problem.si, cfg.planner.params, samples=123)
    assert planner.getName() == "Antipodal[RRTstar[range=5.0]]"
    assert planner.generator == AntipodalCandidates(123, None)
    assert make_pipeline("rrtstar", problem.si, {}).getName() == "TwoPhase[RRTstar]"
    assert split_pipeline_name("Antipodal_RRTConnect") == ("rrtconnect", True)
    assert split_pipeline_name("rrtconnect") == ("rrtconnect", False)
    assert check_params("antipodal_rrtconnect", {"range": 5.0}) == []
    assert "unknown parameter of rrtconnect" in check_params("antipodal_rrtconnect", {"rnage": 5.0})[0]
    with pytest.raises(PlanningError, match="make_pipeline builds it"):
        make_planner("antipodal_rrtconnect", problem.si, {})
    with pytest.raises(PlanningError, match="is not a planner"):
        make_pipeline("antipodal_prm", problem.si, {})


@pytest.mark.parametrize(
    "planner, key",
    [
        ({"name": "antipodal_prm"}, "planner.name"),
        ({"name": "antipodal_potential_bfs"}, "planner.name"),
        ({"name": "antipodal_rrtconnect", "samples": 0}, "planner.samples"),
        ({"name": "antipodal_rrtconnect", "samples": 2.5}, "planner.samples"),
        ({"name": "antipodal_rrtconnect", "params": {"rnage": 1}}, "planner.params.rnage"),
    ],
)
def test_bad_antipodal_config_is_refused(planner, key):
    with pytest.raises(ConfigError) as err:
        parse_config({"scene": {"polygons": {"target": _BOX, "shape": [140, 140]}}, "planner": planner})
    assert key in str(err.value)
