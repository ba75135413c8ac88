"""Pre-grasp, straight approach and retreat (DESIGN, "Robot frame")."""

import math

import numpy as np
import pytest
from support import BOX_CONFIG, dense_collisions

from omplgrasp.config import parse_config
from omplgrasp.errors import ConfigError
from omplgrasp.frames import RobotFrame
from omplgrasp.motion import motion_free, verify_path
from omplgrasp.plan import run_problem
from omplgrasp.problem import build_problem


def _free(problem, a, b) -> bool:
    t = problem.gripper.templates
    return bool(
        motion_free(t.u0, t.sg, t.v, t.nv, problem.collider.grid, np.asarray(a, float), np.asarray(b, float))[
            0
        ]
    )


@pytest.mark.parametrize("planner", ["potential_bfs", "rrtconnect"])
@pytest.mark.parametrize("scale", [0.001, 0.0005])
def test_path_ends_with_the_straight_approach_and_the_closing(planner, scale):
    raw = {
        **BOX_CONFIG,
        "camera": {"transform": [[0, -scale, 0.4], [-scale, 0, 0.1]]},  # turned and mirrored
        "approach": {"desired_distance": 0.015, "min_distance": 0.005},
        "retreat": {"desired_distance": 0.03, "min_distance": 0.02},
    }
    raw["planner"] = {**raw["planner"], "name": planner}
    cfg = parse_config(raw)
    problem = build_problem(cfg)
    result = run_problem(problem, cfg)
    assert result.solved
    doc = result.to_dict()
    frame = RobotFrame.of(cfg.camera, problem.scene.resolution_m)
    for g in doc["grasps"]:
        if g["pre_grasp"] is None:
            continue
        x, y, theta, d = g["q"]
        px, py, ptheta, pd = g["pre_grasp"]["q"]
        dist = g["pre_grasp_approach"]["desired_distance"]
        assert 0.005 - 1e-12 <= dist <= 0.015 + 1e-12
        assert g["pre_grasp_approach"]["direction"] == [1.0, 0.0, 0.0]
        assert g["pre_grasp_approach"]["min_distance"] <= dist
        assert g["post_grasp_retreat"] == {
            "direction": [-1.0, 0.0, 0.0],
            "desired_distance": 0.03,
            "min_distance": 0.02,
        }
        # on the approach axis, behind the centre by the distance (metres of the frame), opened
        assert ptheta == theta and pd >= d
        back = np.array([x - px, y - py])
        v = np.array([-math.sin(theta), math.cos(theta)])
        assert back[0] * v[1] - back[1] * v[0] == pytest.approx(0, abs=1e-9) and back @ v > 0
        assert np.linalg.norm(frame.linear @ back) == pytest.approx(dist)
        assert g["pre_grasp"]["width_m"] == pytest.approx(frame.width_m(g["pre_grasp"]["q"]))
        entry = (x, y, theta, pd)
        assert problem.collider.is_free(g["pre_grasp"]["q"])
        assert _free(problem, g["pre_grasp"]["q"], entry) and _free(problem, entry, g["q"])
    g0 = doc["grasps"][0]
    assert g0["pre_grasp"] is not None  # the box is open on every side
    path = np.array(doc["path"])
    x, y, theta, d = g0["q"]
    tail = np.array([g0["pre_grasp"]["q"], [x, y, theta, g0["pre_grasp"]["q"][3]], g0["q"]])
    assert np.allclose(path[-3:], tail)
    assert verify_path(problem, path) < 0 and len(dense_collisions(problem, path)) == 0


def test_a_grasp_with_no_room_behind_it_has_no_pre_grasp_records():
    # an approach longer than the grid: no grasp can have one
    raw = {
        **BOX_CONFIG,
        "approach": {"desired_distance": 0.5, "min_distance": 0.4},
    }  # 400 cells: off the grid
    cfg = parse_config(raw)
    result = run_problem(build_problem(cfg), cfg)
    assert result.solved
    doc = result.to_dict()
    assert all(g["pre_grasp"] is None and g["pre_grasp_approach"] is None for g in doc["grasps"])
    assert np.allclose(doc["path"][-1], doc["grasps"][0]["q"])  # the planner's path, as before


@pytest.mark.parametrize(
    "section, expected",
    [
        (
            {"approach": {"desired_distance": 0.01, "min_distance": 0.02}},
            "approach.min_distance: 0.02 m must be at most",
        ),
        ({"retreat": {"desired_distance": -1}}, "retreat.desired_distance: -1 must be >= 0"),
        ({"approach": {"distance": 1}}, "approach.distance: unknown key"),
        ({"retreat": []}, "retreat: must be a mapping"),
    ],
)
def test_bad_approach_sections_are_named(section, expected):
    with pytest.raises(ConfigError) as info:
        parse_config({**BOX_CONFIG, **section})
    assert expected in str(info.value)


@pytest.mark.parametrize("start", ["auto", {"near": [100, 100, 0.5]}])
def test_start_auto_is_a_free_start_and_is_reported(start):
    raw = {**BOX_CONFIG, "start": start}
    problem = build_problem(parse_config(raw))
    assert problem.start is not None and problem.collider.is_free(problem.start)
    assert problem.start[3] == problem.gripper.max_opening
    if isinstance(start, dict):  # near the home pose: within a few lattice steps of it
        assert math.hypot(problem.start[0] - 100, problem.start[1] - 100) < 15
    result = run_problem(problem, parse_config(raw))
    assert result.solved and result.to_dict()["start"] == list(problem.start)
    assert np.allclose(result.path[0], problem.start)


@pytest.mark.parametrize(
    "start, expected",
    [({"near": [1, 2]}, "start.near: [1, 2] must be [x, y, theta]"), ("nowhere", "start: 'nowhere' must be")],
)
def test_bad_automatic_starts_are_named(start, expected):
    with pytest.raises(ConfigError) as info:
        parse_config({**BOX_CONFIG, "start": start})
    assert expected in str(info.value)


def test_plan_takes_a_mapping():
    from omplgrasp.plan import plan

    assert plan(BOX_CONFIG).solved
