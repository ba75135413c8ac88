"""``plan_all`` and ``plan --all``: every object of a scene in turn.

The scenes are boxes far enough apart for the small gripper; each plan's
path is verified on the scene as it was at that pick (the objects picked
before it gone), rebuilt here from the polygons.  Plans stop at their first
grasp, long before the generous time limit, so the outcome is the same on
any machine.
"""

from __future__ import annotations

import json

import cv2
import numpy as np
import pytest
from support import SMALL_GRIPPER, write_yaml

from omplgrasp.cli import main
from omplgrasp.config import parse_config
from omplgrasp.pick import SCHEMA, PickResult, plan_all, scene_objects
from omplgrasp.plan import same_q, verify_path
from omplgrasp.problem import build_gripper, build_problem, build_scene
from omplgrasp.render import choose_scale, render_picks


def box(x, y, w, h):
    return [[x, y], [x + w, y], [x + w, y + h], [x, y + h]]


def polygons_config(target, obstacles, shape, start) -> dict:
    return {
        "scene": {"polygons": {"shape": list(shape), "target": target, "obstacles": obstacles}},
        "gripper": SMALL_GRIPPER,
        "start": list(start),
        "planner": {"name": "potential_bfs", "time_limit": 30.0, "seed": 1},
    }


#: Five boxes, far apart, on a 200 x 200 grid; the start above the middle one.
FIVE = polygons_config(
    box(90, 90, 16, 20),
    [box(30, 40, 14, 18), box(150, 40, 18, 14), box(35, 150, 20, 12), box(150, 150, 12, 22)],
    (200, 200),
    (100, 22, 0.0, 40),
)

#: A C-shaped bracket against the grid's left edge shuts the target in; a box lies elsewhere.
BRACKET = [[0, 58], [32, 58], [32, 94], [0, 94], [0, 88], [26, 88], [26, 64], [0, 64]]
SHUT_IN = polygons_config(
    box(8, 70, 12, 12), [BRACKET, box(110, 110, 14, 18)], (160, 160), (120, 30, 0.0, 40)
)


def polygons_of(raw: dict) -> dict:
    """Label -> polygon of a polygons config (as :func:`scene_objects` numbers them)."""
    poly = raw["scene"]["polygons"]
    return {1: poly["target"], **{i + 2: p for i, p in enumerate(poly["obstacles"])}}


def problem_at(raw: dict, label: int, present, start):
    """The problem of object ``label`` among the objects ``present`` (labels), from ``start``."""
    polys = polygons_of(raw)
    others = [polys[k] for k in present if k != label]
    return build_problem(
        parse_config(polygons_config(polys[label], others, raw["scene"]["polygons"]["shape"], start))
    )


@pytest.fixture(scope="module")
def five() -> PickResult:
    return plan_all(FIVE)


def test_every_object_is_picked(five):
    assert five.complete
    assert [e.order for e in five.objects] == [1, 2, 3, 4, 5]
    assert sorted(e.label for e in five.objects) == [1, 2, 3, 4, 5]
    assert all(e.result.solved for e in five.objects)
    assert five.stats["plans"] == sum(e.attempts for e in five.objects)


def test_each_plan_starts_where_the_last_retreat_ended(five):
    assert five.start == tuple(FIVE["start"])
    assert five.objects[0].result.start == five.start
    for before, after in zip(five.objects, five.objects[1:]):
        assert before.retreat is not None
        assert after.result.start == before.retreat
        assert same_q(after.result.path[0], before.retreat)
    assert five.objects[-1].retreat is None  # nothing is left to plan from there


def test_every_path_is_free_in_the_scene_of_its_pick(five):
    left = [e.label for e in five.objects]
    for entry in five.objects:
        res = entry.result
        problem = problem_at(FIVE, entry.label, left, res.start)
        assert verify_path(problem, res.path) == -1
        assert same_q(res.path[-1], res.grasps[0].q)
        assert problem.checker.check(res.grasps[0].q).stable
        left.remove(entry.label)
        if left:  # the retreat: a free straight motion once the object is gone
            after = problem_at(FIVE, left[0], left, res.grasps[0].q)
            assert verify_path(after, np.array([res.grasps[0].q, entry.retreat])) == -1


def test_the_document(five):
    doc = json.loads(five.to_json())
    assert doc["schema"] == SCHEMA == "omplgrasp.pick/1"
    assert doc["complete"] is True and doc["picked"] == 5
    for entry, record in zip(five.objects, doc["objects"]):
        assert record["label"] == entry.label and record["order"] == entry.order
        assert record["source"] == entry.source
        assert record["result"]["schema"] == "omplgrasp.result/1"
        assert record["result"]["status"] == "exact_solution"
    assert doc["objects"][0]["retreat"] == list(five.objects[0].retreat)
    assert doc["objects"][-1]["retreat"] is None


def test_the_picture_of_the_picks(five):
    cfg = parse_config(FIVE)
    scene = build_scene(cfg)
    picture = render_picks(scene, build_gripper(cfg), five.to_dict())
    s = choose_scale(scene.shape)
    assert picture.dtype == np.uint8 and picture.shape[2] == 3
    assert picture.shape[0] > 200 * s and picture.shape[1] >= 200 * s  # the scene, a caption below


def test_an_object_shut_in_is_picked_after_the_one_that_shuts_it_in():
    picks = plan_all(SHUT_IN)
    assert picks.complete
    order = {e.label: e for e in picks.objects}
    shut_in, bracket = order[1], order[2]
    assert shut_in.order > bracket.order
    assert shut_in.attempts >= 2  # it failed while the bracket was there
    left = [1, 2, 3]
    for entry in picks.objects:
        problem = problem_at(SHUT_IN, entry.label, left, entry.result.start)
        assert verify_path(problem, entry.result.path) == -1
        left.remove(entry.label)


def test_objects_that_stay_shut_in_are_reported():
    """A box inside a closed ring: neither the box nor the ring can be grasped (a finger
    would have to be inside the ring); the free box is picked, and the two are planned
    again from its retreat before the run gives up."""
    ring = "POLYGON ((50 50, 110 50, 110 110, 50 110, 50 50), (55 55, 105 55, 105 105, 55 105, 55 55))"
    raw = polygons_config(box(70, 70, 20, 20), [ring, box(125, 130, 14, 18)], (160, 160), (130, 25, 0, 40))
    raw["planner"]["time_limit"] = 1.0
    picks = plan_all(raw)
    assert not picks.complete
    assert [e.label for e in picks.picks] == [3]
    left = picks.objects[1:]
    assert [e.label for e in left] == [1, 2]
    assert all(e.order is None and e.retreat is None and not e.result.solved for e in left)
    assert all(e.attempts == 2 and e.result.reason for e in left)
    assert left[0].result.status == "infeasible"  # proved: the box is shut in
    assert left[0].result.start == picks.picks[0].retreat


# -- the objects of each kind of scene ---------------------------------------------
def test_objects_of_polygons_skip_a_polygon_off_the_grid():
    raw = polygons_config(
        box(20, 20, 10, 10), [box(60, 60, 10, 10), box(500, 500, 10, 10)], (100, 100), (50, 5, 0, 40)
    )
    cfg = parse_config(raw)
    scene = build_scene(cfg)
    objects = scene_objects(cfg, scene)
    assert [(o.label, o.source) for o in objects] == [
        (1, "scene.polygons.target"),
        (2, "scene.polygons.obstacles[0]"),
    ]
    assert objects[1].mask.sum() == 11 * 11  # cell centres in the closed square
    assert np.array_equal(objects[0].mask | objects[1].mask, scene.target | scene.obstacles)


def test_objects_of_masks_are_the_obstacle_components(tmp_path):
    target = np.zeros((60, 80), np.uint8)
    target[20:30, 10:20] = 255
    obstacles = np.zeros_like(target)
    obstacles[5:15, 50:60] = 255
    obstacles[40:50, 50:70] = 255
    cv2.imwrite(str(tmp_path / "t.png"), target)
    cv2.imwrite(str(tmp_path / "o.png"), obstacles)
    cfg = parse_config(
        {
            "scene": {"target_mask": str(tmp_path / "t.png"), "obstacle_mask": str(tmp_path / "o.png")},
            "start": None,
        }
    )
    objects = scene_objects(cfg, build_scene(cfg))
    assert [o.label for o in objects] == [1, 2, 3]
    assert [int(o.mask.sum()) for o in objects] == [100, 100, 200]


def test_objects_of_an_image_are_its_labels(tmp_path):
    image = np.zeros((60, 80), np.uint8)
    image[10:30, 10:30] = 255
    image[40:50, 50:60] = 255
    cv2.imwrite(str(tmp_path / "i.png"), image)
    cfg = parse_config({"scene": {"image": str(tmp_path / "i.png")}, "start": None})
    scene = build_scene(cfg)
    objects = scene_objects(cfg, scene)
    assert [(o.label, o.source) for o in objects] == [(1, "scene.image label 1"), (2, "scene.image label 2")]
    assert all(np.array_equal(o.mask, scene.labels == o.label) for o in objects)


# -- the command line --------------------------------------------------------------
def test_plan_all_writes_json_and_png(tmp_path, capsys):
    raw = polygons_config(
        box(90, 90, 16, 20), [box(30, 40, 14, 18), box(150, 150, 12, 22)], (200, 200), (100, 22, 0, 40)
    )
    cfg = write_yaml(tmp_path / "three.yaml", raw)
    out_json, out_png = tmp_path / "picks.json", tmp_path / "picks.png"
    code = main(["plan", str(cfg), "--all", "--json", str(out_json), "--png", str(out_png), "--quiet"])
    assert code == 0, capsys.readouterr().err
    doc = json.loads(out_json.read_text())
    assert doc["schema"] == "omplgrasp.pick/1" and doc["complete"] and doc["picked"] == 3
    assert doc["config"] == str(cfg.resolve())
    assert [e["order"] for e in doc["objects"]] == [1, 2, 3]
    picture = cv2.imread(str(out_png))
    assert picture is not None and picture.shape[0] >= 200 and picture.shape[1] >= 200
    assert sorted(p.name for p in tmp_path.iterdir()) == ["picks.json", "picks.png", "three.yaml"]


@pytest.mark.parametrize(
    "extra, key",
    [
        (["--moveit", "grasps.yaml"], "--moveit"),
        (["--tree", "--png", "picks.png"], "--tree"),
        (["--set", "start=[35, 35, 0.0, 40]", "--json", "picks.json"], "start"),
    ],
)
def test_plan_all_bad_input_exit_2(tmp_path, capsys, extra, key):
    raw = polygons_config(box(60, 60, 16, 16), [box(20, 20, 30, 30)], (120, 120), (60, 15, 0, 40))
    cfg = write_yaml(tmp_path / "c.yaml", raw)
    extra = [str(tmp_path / a) if a.endswith((".yaml", ".json", ".png")) else a for a in extra]
    assert main(["plan", str(cfg), "--all", *extra]) == 2
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1 and err.startswith(f"omplgrasp: error: {key}")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["c.yaml"]
