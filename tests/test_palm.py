"""``gripper.palm_thickness: 0``: no palm in the plane (a top-down pick), the
footprint is the two fingers alone."""

import copy
import json

import numpy as np
import pytest
import shapely
from support import (
    BOX_CONFIG,
    assert_one_line,
    dense_collisions,
    dense_states,
    fcl_with_band,
    run_cli,
    write_box_config,
)

from omplgrasp.collision import GridCollider
from omplgrasp.config import parse_config
from omplgrasp.gripper import Gripper
from omplgrasp.motion import motion_free
from omplgrasp.ompl.validity import FclCollider
from omplgrasp.plan import run_problem, verify_path
from omplgrasp.problem import build_problem
from omplgrasp.render import render_result
from omplgrasp.scene import Scene

#: fingers 20 x 4, opening 0 .. 40; at ``Q`` they cover x 46..50 and 70..74, y 50..70,
#: and a palm would cover x 36..84, y 50 - palm .. 50
SIZES = dict(finger_length=20, finger_thickness=4, min_opening=0, max_opening=40)
Q = (60.0, 60.0, 0.0, 20.0)
#: a thin bar between the fingers' bases, where a palm would be (cells y 46, 47)
BAR = shapely.box(55, 46, 65, 47)


@pytest.fixture(scope="module")
def bar_scene():
    return Scene.from_polygons(shapely.box(100, 100, 110, 110), [BAR], shape=(120, 120))


def test_without_a_palm_the_footprint_is_the_two_fingers():
    g = Gripper(palm_thickness=0, **SIZES)
    f1, f2, palm = g.polygons(Q)
    assert palm.shape == (0, 2)
    assert len(g.outlines(Q)) == 2 and len(g.templates.nv) == 2
    assert g.shapely_footprint(Q).geom_type == "MultiPolygon"
    assert shapely.Polygon(f1).bounds == (46, 50, 50, 70) and shapely.Polygon(f2).bounds == (70, 50, 74, 70)
    cells = g.footprint_cells(Q)
    assert cells[:, 1].min() == 50 and len(cells) == 2 * 5 * 21


@pytest.mark.parametrize("palm, free", [(0, True), (8, False)])
def test_an_obstacle_where_the_palm_would_be(bar_scene, palm, free):
    g = Gripper(palm_thickness=palm, **SIZES)
    grid = GridCollider(bar_scene, g)
    assert grid.is_free(Q) == free
    assert FclCollider.from_scene(bar_scene, g).is_free(Q) == free
    # straight down over the bar, the fingers on either side of it
    above = np.array([60.0, 20.0, 0.0, 20.0])
    assert grid.is_free(above)
    assert motion_free(grid.foot, grid.grid, above, np.asarray(Q))[0] == free
    assert grid.motion_free(above, Q) == motion_free(grid.foot, grid.grid, above, np.asarray(Q))


def test_negative_palm_is_refused():
    from omplgrasp.errors import GripperError

    with pytest.raises(GripperError, match="palm_thickness: -1 must be a number of cells >= 0"):
        Gripper(palm_thickness=-1, **SIZES)


def _bar_config(palm: float) -> dict:
    raw = copy.deepcopy(BOX_CONFIG)  # a 20-cell box at 50..70, the fingers 20 x 4
    raw["scene"]["polygons"]["obstacles"] = [[[54, 44], [66, 44], [66, 46], [54, 46]]]
    raw["gripper"] = {**raw["gripper"], "palm_thickness": palm}
    raw["planner"]["params"] = {"max_grasps": 3}
    return raw


def test_plan_without_a_palm_is_collision_free():
    cfg = parse_config(_bar_config(0))
    problem = build_problem(cfg)
    calls = iter(range(400))
    res = run_problem(problem, cfg, termination=lambda: next(calls, None) is None)
    assert res.solved, (res.status, res.reason)
    for g in res.grasps:
        assert problem.checker.check(g.q).stable and problem.collider.is_free(g.q)
        assert g.palm == ()
    path = np.asarray(res.path)
    assert verify_path(problem, path) == -1
    assert len(dense_collisions(problem, path, 0.5)) == 0
    fcl = fcl_with_band(problem)
    for q in dense_states(problem, path, 0.5):
        assert fcl.is_free((q[0] + 1.0, q[1] + 1.0, q[2], q[3])), tuple(q)
    # the best grasp holds the box where a palm of 8 cells would lie on the bar
    with_palm = GridCollider(problem.scene, Gripper(palm_thickness=8, **SIZES))
    assert not with_palm.is_free(res.grasps[0].q)
    doc = res.to_dict()
    assert doc["gripper"]["palm_thickness"] == 0 and all(g["palm"] == [] for g in doc["grasps"])
    image = render_result(problem.scene, problem.gripper, doc)
    assert image.ndim == 3 and image.any()


def test_command_line_accepts_palm_0(tmp_path):
    cfg = write_box_config(tmp_path, {"gripper": {"palm_thickness": 0}})
    proc = run_cli("plan", str(cfg), "--json", "r.json", "--png", "r.png", "--quiet", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    doc = json.loads((tmp_path / "r.json").read_text())
    assert doc["grasps"] and all(g["palm"] == [] for g in doc["grasps"])
    assert (tmp_path / "r.png").stat().st_size > 0


def test_command_line_refuses_a_negative_palm(tmp_path):
    cfg = write_box_config(tmp_path, {"gripper": {"palm_thickness": -1}})
    proc = run_cli("plan", str(cfg), "--json", "r.json", "--quiet", cwd=tmp_path)
    assert proc.returncode == 2
    assert_one_line(proc.stderr, "gripper.palm_thickness: -1", [">= 0"])
    assert not (tmp_path / "r.json").exists()
