"""Library calls with the scene in memory: arrays in, no files (issue: a camera frame as an array)."""

import numpy as np
import pytest
from support import BOX_CONFIG, SMALL_GRIPPER

import omplgrasp
from omplgrasp.config import Config
from omplgrasp.errors import ConfigError
from omplgrasp.ompl.validity import verify_path


def _frame() -> np.ndarray:
    """A 120 x 160 camera frame: a dark floor, a bright box to grasp and a bright bar beside it."""
    img = np.full((120, 160, 3), 30, np.uint8)
    img[45:75, 60:85] = 220  # the target
    img[20:100, 120:130] = 220  # an obstacle
    return img


def test_plan_of_a_camera_frame_array(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # nothing is read from or written to a folder
    res = omplgrasp.plan(
        image=_frame(), target={"point": [70, 60]}, gripper=SMALL_GRIPPER, start="auto", planner={"seed": 1}
    )
    assert res.status == omplgrasp.Status.EXACT_SOLUTION
    g = res.grasps[0]
    assert 60 <= g.q[0] <= 85 and 45 <= g.q[1] <= 75  # on the box, not on the bar
    assert list(tmp_path.iterdir()) == []


def test_masks_as_arrays_equal_their_polygon_twin():
    target = np.zeros((120, 120), bool)
    target[50:71, 50:71] = True  # the cells whose centres lie in BOX_CONFIG's closed square
    arrays = omplgrasp.plan(
        target=target, obstacles=np.zeros_like(target), gripper=SMALL_GRIPPER, start=BOX_CONFIG["start"]
    )
    polygons = omplgrasp.plan(BOX_CONFIG)
    assert arrays.status == polygons.status == "exact_solution"
    assert [g.q for g in arrays.grasps] == [g.q for g in polygons.grasps]


def test_from_dict_with_arrays_and_keywords_over_a_mapping():
    target = np.zeros((120, 120), np.uint8)
    target[50:71, 50:71] = 255
    cfg = Config.from_dict(
        {"scene": {"target_mask": target}, "gripper": SMALL_GRIPPER}, start=[60, 20, 0, 40]
    )
    assert cfg.start == (60.0, 20.0, 0.0, 40.0)
    problem = omplgrasp.build_problem(cfg)
    assert problem.scene.target.sum() == 21 * 21
    res = omplgrasp.plan(cfg)
    assert res.solved
    assert verify_path(problem, np.asarray(res.path)) == -1


def test_keywords_over_a_config_file(tmp_path):
    from support import write_box_config

    path = write_box_config(tmp_path)
    res = omplgrasp.plan(path, planner="rrtconnect", start=[30, 30, 0.0, 40])
    assert res.planner == "TwoPhase[RRTConnect]" and res.start == (30.0, 30.0, 0.0, 40.0)


@pytest.mark.parametrize(
    "keywords, expected",
    [
        ({"image": np.zeros((0, 5), np.uint8)}, "scene.image: the array of shape 0 x 5 is empty"),
        ({"image": np.zeros((4, 4, 2), np.uint8)}, "must be (H, W) or (H, W, 1 | 3 | 4)"),
        ({"image": np.full((8, 8), np.nan)}, "scene.image: the array holds NaN"),
        ({"target": np.array([["a"]])}, "scene.target_mask: an array of <U1 must hold booleans or numbers"),
        ({"gripr": {}}, "gripr: unknown keyword; did you mean 'gripper'?"),
    ],
)
def test_bad_arrays_and_keywords_are_named(keywords, expected):
    with pytest.raises(ConfigError) as info:
        omplgrasp.plan(gripper=SMALL_GRIPPER, start=[1, 1, 0, 10], **keywords)
    assert expected in str(info.value)


def test_keywords_cannot_change_a_checked_config():
    cfg = Config.from_dict(BOX_CONFIG)
    with pytest.raises(ConfigError, match="cannot change a checked Config"):
        omplgrasp.plan(cfg, start=[20, 20, 0, 40])
