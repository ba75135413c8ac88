"""Pre-grasp, straight approach and retreat (DESIGN, "Robot frame")."""

import math
from types import SimpleNamespace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from support import BOX_CONFIG, dense_collisions, write_yaml

from omplgrasp.cli import main
from omplgrasp.config import parse_config
from omplgrasp.errors import ConfigError
from omplgrasp.frames import RobotFrame
from omplgrasp.motion import motion_free
from omplgrasp.ompl.validity import verify_path
from omplgrasp.plan import run_problem
from omplgrasp.problem import START_POSITIONS, build_problem, find_start
from omplgrasp.replan import Replanner


def _free(problem, a, b) -> bool:
    c = problem.collider
    return bool(motion_free(c.foot, c.grid, np.asarray(a, float), np.asarray(b, float))[0])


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
        # in the end-effector link: along its tool axis z (robot.tool_axes [z, y])
        assert g["pre_grasp_approach"]["direction"] == [0.0, 0.0, 1.0]
        assert g["pre_grasp_approach"]["frame"] == "tool0"
        assert g["pre_grasp_approach"]["min_distance"] <= dist
        assert g["post_grasp_retreat"] == {
            "direction": [0.0, 0.0, -1.0],
            "frame": "tool0",
            "desired_distance": 0.03,
            "min_distance": 0.02,
        }
        # on the approach axis, behind the centre by the distance (metres of the frame), opened
        assert ptheta == theta and pd >= d
        back = np.array([x - px, y - py])
        v = np.array([-math.sin(theta), math.cos(theta)])
        assert back[0] * v[1] - back[1] * v[0] == pytest.approx(0, abs=1e-9) and back @ v > 0
        assert np.linalg.norm(np.subtract(frame.point(x, y), frame.point(px, py))) == pytest.approx(dist)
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


def _lattice_stub(h: int, w: int) -> SimpleNamespace:
    """Just what :func:`find_start` reads: a grid of ``h x w`` cells, all reached by the
    border field and all free, and a gripper fully open at 40 cells."""
    return SimpleNamespace(
        scene=SimpleNamespace(shape=(h, w)),
        fields=SimpleNamespace(border=np.zeros((h, w), np.int32)),
        collider=SimpleNamespace(codes=lambda poses, early: np.zeros(len(poses), np.uint8)),
        gripper=SimpleNamespace(max_opening=40.0, radius=30.0),
    )


def _start_lattice_on(h, w, corner):
    # the lattice reached row h (or column w) on ~37 % of sizes: an IndexError
    near = (w - 1.0, h - 1.0, 0.0) if corner else None
    x, y, _, d = find_start(_lattice_stub(h, w), near)
    assert 0 <= x <= w - 1 and 0 <= y <= h - 1 and d == 40.0
    if corner:  # the lattice reaches to within a step of the far corner
        step = max(1.0, math.sqrt(h * w / START_POSITIONS))
        assert w - 1 - x < step and h - 1 - y < step


SIZES = {"h": st.integers(2, 1200), "w": st.integers(2, 1200), "corner": st.booleans()}


@settings(max_examples=50, derandomize=True, deadline=None, database=None)
@given(**SIZES)
def test_the_start_lattice_lies_on_every_grid(h, w, corner):
    _start_lattice_on(h, w, corner)


@pytest.mark.slow
@settings(max_examples=200, derandomize=True, deadline=None, database=None)
@given(**SIZES)
def test_the_start_lattice_lies_on_every_grid_of_more_sizes(h, w, corner):
    _start_lattice_on(h, w, corner)


@pytest.mark.parametrize("start", ["auto", {"near": [300, 200, 0.0]}])
@pytest.mark.parametrize("extra", [[], ["--all"]], ids=["plan", "plan --all"])
def test_start_auto_on_a_grid_the_lattice_overran(tmp_path, capsys, start, extra):
    # 320 x 240: the lattice's last row was 239.7, rounded to row 240
    raw = {
        **BOX_CONFIG,
        "scene": {
            "polygons": {"shape": [240, 320], "target": [[150, 110], [170, 110], [170, 130], [150, 130]]}
        },
        "start": start,
    }
    cfg = write_yaml(tmp_path / "c.yaml", raw)
    code = main(["plan", str(cfg), "--json", str(tmp_path / "r.json"), "--quiet", *extra])
    assert code == 0, capsys.readouterr().err


def test_replanner_start_auto_on_a_grid_the_lattice_overran():
    target = np.zeros((240, 320), bool)
    target[110:131, 150:171] = True
    rp = Replanner({**BOX_CONFIG, "scene": {"target_mask": target}, "start": "auto"})
    assert rp.plan().solved and rp.plan(obstacles=np.zeros_like(target)).solved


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


def _opening_changes(path) -> int:
    d = np.asarray(path)[:, 3]
    return int(np.count_nonzero(np.abs(np.diff(d)) > 1e-9))


def test_steady_opening_keeps_the_transit_opening_where_it_is_free():
    from omplgrasp.approach import steady_opening

    problem = build_problem(parse_config(BOX_CONFIG))
    # a transit over the free floor below the box, its opening going back and forth
    path = np.array(
        [
            [60, 20, 0.0, 36],
            [40, 20, 0.0, 10],
            [30, 20, 0.0, 30],
            [45, 20, 0.0, 16],
            [60, 22, 0.0, 40],  # the pre-grasp, the approach's end, the grasp: kept
            [60, 24, 0.0, 40],
            [60, 24, 0.0, 30],
        ]
    )
    assert verify_path(problem, path) == -1
    steady = steady_opening(problem, path)
    assert verify_path(problem, steady) == -1
    assert np.array_equal(steady[:, :3], path[:, :3]) and np.array_equal(steady[-3:], path[-3:])
    assert (steady[:4, 3] == 36).all()  # the start's opening held up to the pre-grasp
    assert _opening_changes(path) == 5 and _opening_changes(steady) == 2


def test_steady_opening_keeps_the_opening_a_post_between_the_fingers_asks_for():
    from omplgrasp.approach import steady_opening

    # a 16-cell post below the box: the hand straddles it only opened wider than 16 cells
    post = [[[52, 36], [68, 36], [68, 42], [52, 42]]]
    raw = {
        **BOX_CONFIG,
        "scene": {"polygons": {**BOX_CONFIG["scene"]["polygons"], "obstacles": post}},
        "start": [60, 15, 0.0, 10],
    }
    problem = build_problem(parse_config(raw))
    path = np.array(
        [
            [60, 15, 0.0, 10],
            [60, 18, 0.0, 30],
            [60, 28, 0.0, 30],  # the post between the fingers
            [60, 18, 0.0, 30],
            [30, 18, 0.0, 12],  # the pre-grasp, the approach's end, the grasp
            [30, 20, 0.0, 12],
            [30, 20, 0.0, 8],
        ]
    )
    assert verify_path(problem, path) == -1
    q = path[2].copy()
    q[3] = 12
    assert not problem.collider.is_free(q)  # the pre-grasp's opening does not straddle the post
    steady = steady_opening(problem, path)
    assert verify_path(problem, steady) == -1
    assert steady[1, 3] == 10 and steady[2, 3] == 30  # opened only where the post asks for it


def test_a_path_ends_at_the_grasp_as_its_q_is_written():
    # OMPL keeps angles in [-pi, pi): a path whose last state is -pi reached a grasp whose q has +pi
    from types import SimpleNamespace

    from omplgrasp.plan import _path_to

    raw = {**BOX_CONFIG, "approach": {"desired_distance": 0.0, "min_distance": 0.0}}
    problem = build_problem(parse_config(raw))
    result = run_problem(problem, parse_config(raw))
    assert result.solved
    x, y, theta, d = result.grasps[0].q
    turned = (x, y, theta + 2 * math.pi, d)  # the same grasp, its angle written otherwise
    planner = SimpleNamespace(grasp_path=lambda found: None, has_search_tree=False)
    path = _path_to(problem, planner, np.asarray(result.path, float), turned, None, None)
    assert path is not None and tuple(path[-1]) == turned
    assert np.array_equal(path[:-1], np.asarray(result.path)[:-1])
