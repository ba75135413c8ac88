"""Friction in the stability test, and the quality of the grasps (DESIGN: "Grasp physics and quality")."""

import math

import numpy as np
import pytest
import shapely
from support import BOX_CONFIG

from omplgrasp.config import parse_config
from omplgrasp.errors import ConfigError
from omplgrasp.grasp import GraspChecker, Reason, close_fingers
from omplgrasp.gripper import Gripper
from omplgrasp.plan import plan
from omplgrasp.planners import make_planner
from omplgrasp.problem import build_problem
from omplgrasp.quality import QualityModel
from omplgrasp.scene import Scene

GRIPPER = Gripper(finger_length=30, finger_thickness=6, palm_thickness=8, min_opening=0, max_opening=50)


def _parallelogram():
    # Paper Fig. 1a: the two parallel sides' contact segments miss each other along the fingers.
    shape = shapely.Polygon([(30, 70), (40, 70), (70, 50), (60, 50)])
    scene = Scene.from_polygons(shape, shape=(120, 120))
    g = Gripper(finger_length=50, finger_thickness=6, palm_thickness=8, min_opening=0, max_opening=40)
    closed = close_fingers(scene, g, (50, 60, math.pi / 2, 36))
    assert closed.reason is Reason.NO_OVERLAP and closed.overlap < 0
    return scene, g, closed


@pytest.mark.parametrize("min_overlap", [0.0, 1.0])
def test_parallelogram_is_stable_exactly_from_the_friction_that_spans_its_gap(min_overlap):
    # The contact intervals miss by g = -overlap at opening d: stable iff overlap + mu d >= min_overlap.
    scene, g, closed = _parallelogram()
    gap, d = -closed.overlap, closed.q[3]
    mu = (min_overlap + gap) / d
    below = GraspChecker(scene, g, min_overlap=min_overlap, friction=0.95 * mu).check(closed.q)
    above = GraspChecker(scene, g, min_overlap=min_overlap, friction=1.05 * mu).check(closed.q)
    assert below.reason is Reason.NO_OVERLAP
    assert above.stable and above.overlap == pytest.approx(closed.overlap)


def _wedge(half_angle_deg: float) -> Scene:
    # A wedge that widens downwards, past the fingertips of a gripper at theta = 0 centred at (60, 60)
    # (v points down, the tips at y = 75): the fingers close on it with their tip edges.
    a = math.radians(half_angle_deg)
    top, bottom, cx = 55.0, 95.0, 60.0
    half_top, half_bottom = 4.0, 4.0 + (bottom - top) * math.tan(a)
    shape = shapely.Polygon(
        [(cx - half_top, top), (cx + half_top, top), (cx + half_bottom, bottom), (cx - half_bottom, bottom)]
    )
    return Scene.from_polygons(shape, shape=(140, 140))


@pytest.mark.parametrize("half_angle", [25.0, 35.0])
def test_wedge_held_at_the_fingertips_is_stable_iff_its_faces_lie_in_the_friction_cone(half_angle):
    scene = _wedge(half_angle)
    t = math.tan(math.radians(half_angle))
    # the fitted normals are good to a few degrees: test well inside and well outside the cone
    for mu, holds in ((0.0, False), (t - 0.15, False), (t + 0.2, True), (3.0, True)):
        check = close_fingers(scene, GRIPPER, (60, 60, 0.0, 48), friction=mu)
        if holds:
            assert check.stable, (mu, check.reason)
        else:
            assert check.reason is Reason.TIP_CONTACT, (mu, check.reason)


def test_disc_held_across_a_diameter_is_in_force_closure_for_any_friction():
    scene = Scene.from_polygons(shapely.Point(60, 60).buffer(15, 64), shape=(120, 120))
    for mu in (0.05, 0.3, 1.0):
        checker = GraspChecker(scene, GRIPPER, friction=mu)
        check = checker.close((60, 60, 0.3, 48))
        assert check.stable
        quality = QualityModel(checker).measure(check)
        assert quality.force_closure
        # a force along the fingers is held by friction alone: at most mu per unit of normal force;
        # at least the point contacts' mu / sqrt(2 + mu^2) (tests/test_quality.py)
        assert mu / math.sqrt(2 + mu**2) - 1e-9 <= quality.epsilon <= mu + 1e-9
    frictionless = GraspChecker(scene, GRIPPER)
    quality = QualityModel(frictionless).measure(frictionless.close((60, 60, 0.3, 48)))
    assert not quality.force_closure and quality.epsilon == 0.0


@pytest.mark.parametrize("mu", [0.2, 0.5, 1.0, 2.0])
def test_square_held_across_two_faces_has_epsilon_min_of_mu_and_one(mu):
    # Whole faces in contact: the weakest wrench is a pure force along the fingers, which only
    # friction resists (mu per unit normal force), or across them (1); torques are held by the
    # segments' ends (tests/test_quality.py derives epsilon = min(mu, 1)).
    scene = Scene.from_polygons(shapely.box(50, 50, 71, 71), shape=(120, 120))
    checker = GraspChecker(scene, GRIPPER, friction=mu)
    check = checker.close((60, 60, 0.0, 36))
    assert check.stable and check.overlap == pytest.approx(22.0)
    assert QualityModel(checker).measure(check).epsilon == pytest.approx(min(mu, 1.0), abs=1e-9)


def test_robust_is_high_for_a_wide_grasp_and_low_at_the_edge_of_stability():
    # theta = pi: the fingertips point up; the fingers hold a 20 x 22 box whole (palm 3 cells clear), or
    # by its last rows.
    box = Scene.from_polygons(shapely.box(50, 48, 70, 70), shape=(120, 120))
    checker = GraspChecker(box, GRIPPER)
    # (little rotation noise: a frictionless jaw turned by 0.07 rad meets this box at opposite corners only)
    model = QualityModel(checker, noise_xy=1.0, noise_theta=0.01, samples=64, seed=3)
    wide = checker.close((60, 60, math.pi, 36))
    edge = next(
        c for c in (checker.close((60, y, math.pi, 36)) for y in np.arange(87, 82, -0.25)) if c.stable
    )
    assert wide.stable and wide.overlap > 18 and edge.overlap <= 2.0
    assert model.robust(wide.q) >= 0.95
    assert model.robust(edge.q) <= 0.75


def test_robust_is_deterministic_for_a_seed():
    scene = Scene.from_polygons(shapely.box(50, 50, 71, 71), shape=(120, 120))
    checker = GraspChecker(scene, GRIPPER, friction=0.1)
    q = checker.close((62.3, 58.1, 0.4, 40)).q
    runs = [QualityModel(checker, noise_xy=3.0, noise_theta=0.2, seed=s).robust(q) for s in (5, 5, 6)]
    assert runs[0] == runs[1]
    assert 0 <= runs[2] <= 1


@pytest.mark.parametrize("friction", [0.0, 0.4])
@pytest.mark.parametrize("min_overlap", [0.0, 1.0, 8.0])
def test_every_grasp_the_planner_finds_passes_the_configured_test(min_overlap, friction):
    raw = {
        **BOX_CONFIG,
        "gripper": {**BOX_CONFIG["gripper"], "min_overlap": min_overlap, "friction": friction},
    }
    problem = build_problem(parse_config(raw))
    planner = make_planner("potential_bfs", problem.si, {"max_grasps": 6})
    problem.ss.setPlanner(planner)
    from ompl import base as ob

    problem.ss.solve(ob.timedPlannerTerminationCondition(5.0))
    found = planner.grasps()
    assert found
    for g in found:
        check = problem.checker.check(g.q)
        assert check.stable
        assert check.overlap + friction * g.q[3] >= min_overlap - 1e-9


def test_plan_ranks_by_the_configured_quality_and_ends_its_path_at_the_first():
    raw = {
        **BOX_CONFIG,
        "gripper": {**BOX_CONFIG["gripper"], "friction": 0.3},
        "quality": {"rank": "epsilon"},
    }
    result = plan(parse_config(raw))
    assert result.solved and len(result.grasps) > 1
    eps = [g.quality.epsilon for g in result.grasps]
    assert eps == sorted(eps, reverse=True)
    assert np.allclose(result.path[-1], result.grasps[0].q)
    record = result.to_dict()["grasps"][0]["quality"]
    assert set(record) == {"friction", "force_closure", "epsilon", "robust"}
    assert record["friction"] == 0.3 and record["force_closure"] is True
    assert result.to_dict()["gripper"]["friction"] == 0.3


def test_frictionless_records_say_no_force_closure():
    result = plan(parse_config(BOX_CONFIG))
    assert result.solved
    for g in result.grasps:
        assert g.quality.friction == 0 and not g.quality.force_closure and g.quality.epsilon == 0
        assert 0 <= g.quality.robust <= 1


@pytest.mark.parametrize(
    "section, expected",
    [
        ({"gripper": {"friction": -0.1}}, "gripper.friction: -0.1 must be >= 0"),
        ({"gripper": {"friction": "high"}}, "gripper.friction: 'high' must be a number"),
        ({"quality": {"rank": "best"}}, "quality.rank: 'best' must be one of focus, epsilon, robust"),
        ({"quality": {"samples": -1}}, "quality.samples: -1 must be"),
        ({"quality": {"noise": {"xy": -1}}}, "quality.noise.xy: -1 must be >= 0"),
        ({"quality": {"noise": {"z": 1}}}, "quality.noise.z: unknown key"),
        ({"quality": {"sample": 3}}, "quality.sample: unknown key; did you mean 'samples'?"),
        ({"quality": 3}, "quality: must be a mapping"),
    ],
)
def test_bad_quality_settings_are_named(section, expected):
    raw = {**BOX_CONFIG}
    for key, value in section.items():
        raw[key] = {**raw.get(key, {}), **value} if isinstance(value, dict) else value
    with pytest.raises(ConfigError) as info:
        parse_config(raw)
    assert expected in str(info.value)


def test_quality_noise_follows_the_units():
    raw = {**BOX_CONFIG, "quality": {"noise": {"xy": 0.002, "theta": 0.1}, "samples": 8, "rank": "robust"}}
    raw["scene"] = {**raw["scene"], "resolution_m": 0.001}
    cfg = parse_config(
        {
            **raw,
            "units": "m",
            "gripper": {k: v / 1000 for k, v in raw["gripper"].items()},
            "start": [
                raw["start"][0] / 1000,
                raw["start"][1] / 1000,
                raw["start"][2],
                raw["start"][3] / 1000,
            ],
        }
    )
    assert cfg.quality.noise_xy == pytest.approx(2.0) and cfg.quality.noise_theta == 0.1
    assert cfg.quality.samples == 8 and cfg.quality.rank == "robust"
