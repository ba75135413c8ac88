"""The robot's tool conventions (DESIGN, "Robot frame"): top-down and planar tools,
``tool_axes``, ``tcp_offset``, the pre-grasp and retreat poses, the MoveIt records
made of them, and the choice of the wrist's yaw."""

import copy
import itertools
import math

import numpy as np
import pytest
import yaml
from scipy.spatial.transform import Rotation
from support import BOX_CONFIG, run_cli, write_box_config

from omplgrasp.config import parse_config
from omplgrasp.errors import ConfigError
from omplgrasp.export import moveit_grasps, moveit_poses, moveit_yaml
from omplgrasp.frames import RobotFrame, Tool, rotation_quaternion
from omplgrasp.plan import plan

CAMERA = {"frame": "table", "transform": [[0, -0.001, 0.4], [-0.001, 0, 0.1]], "z": 0.2}  # a mirror


def box(palm=4, **robot) -> dict:
    raw = copy.deepcopy(BOX_CONFIG)
    raw["gripper"]["palm_thickness"] = palm
    raw["camera"] = CAMERA
    # the planner converges long before: a loaded machine does not cut a run short and change it
    raw["planner"] = {**raw["planner"], "time_limit": 60.0}
    if robot:
        raw["robot"] = robot
    return raw


def columns(quaternion) -> np.ndarray:
    return Rotation.from_quat(quaternion).as_matrix()


@pytest.fixture(scope="module")
def top_down():
    return plan(parse_config(box(palm=0, tcp_offset=0.1))).to_dict()


@pytest.fixture(scope="module")
def planar():
    return plan(parse_config(box(palm=4, tcp_offset=0.05, ee_link="panda_hand"))).to_dict()


# -- 1. tool conventions ------------------------------------------------------------------------
def test_the_approach_follows_the_palm_unless_given():
    assert parse_config(box(palm=0)).robot.approach == "top_down"
    assert parse_config(box(palm=4)).robot.approach == "planar"
    assert parse_config(box(palm=0, approach="planar")).robot.approach == "planar"
    assert parse_config(box(palm=4, approach="top_down")).robot.approach == "top_down"


def test_a_top_down_tool_points_into_the_table(top_down):
    doc = top_down
    assert doc["robot"]["approach"] == "top_down" and doc["grasps"]
    for g in doc["grasps"]:
        pose = g["pose"]
        m = columns(pose["orientation"])
        assert pose["approach"] == [0.0, 0.0, -1.0]
        assert np.linalg.det(m) == pytest.approx(1.0)
        # tool_axes [z, y]: z along the approach (down), y along the closing axis, x = y x z
        assert m[:, 2] == pytest.approx([0, 0, -1], abs=1e-12)
        assert m[:, 1] == pytest.approx(pose["closing"], abs=1e-12)
        assert m[:, 0] == pytest.approx(np.cross(m[:, 1], m[:, 2]), abs=1e-12)
        X, Y, Z = pose["position"]
        assert Z == 0.2
        # the end-effector link 0.1 m above the TCP; pre-grasp and retreat straight above, same orientation
        assert g["ee_pose"]["position"] == pytest.approx([X, Y, Z + 0.1])
        if g["pre_grasp"] is None:
            continue
        up = g["pre_grasp_approach"]["desired_distance"]
        assert up == 0.02  # vertical: nothing of the scene is above the table
        assert g["pre_grasp"]["pose"]["position"] == pytest.approx([X, Y, Z + up])
        assert g["retreat"]["pose"]["position"] == pytest.approx([X, Y, Z + 0.02])
        for key in ("ee_pose",):
            assert g[key]["orientation"] == pose["orientation"]
        assert (
            g["pre_grasp"]["pose"]["orientation"]
            == g["retreat"]["pose"]["orientation"]
            == pose["orientation"]
        )
        # in the plane the pre-grasp is the grasp centre, open
        x, y, theta, d = g["q"]
        px, py, ptheta, pd = g["pre_grasp"]["q"]
        assert (px, py, ptheta) == (x, y, theta) and pd > d
        assert g["pre_grasp_approach"]["direction"] == [0.0, 0.0, 1.0]  # +z of the tool: down
        assert g["post_grasp_retreat"]["direction"] == [0.0, 0.0, -1.0]
        assert g["pre_grasp_approach"]["frame"] == "tool0"
    g0 = doc["grasps"][0]
    assert np.allclose(doc["path"][-2:], [g0["pre_grasp"]["q"], g0["q"]])  # open above it, then close


def test_a_planar_tool_approaches_in_the_plane(planar):
    doc = planar
    frame = RobotFrame("table", tuple(map(tuple, CAMERA["transform"])), 0.2)
    assert doc["robot"]["approach"] == "planar"
    for g in doc["grasps"]:
        pose = g["pose"]
        a = np.array(pose["approach"])
        assert a[2] == 0.0 and np.linalg.norm(a) == pytest.approx(1.0)
        assert columns(pose["orientation"])[:, 2] == pytest.approx(a, abs=1e-12)
        p = np.array(pose["position"])
        assert g["ee_pose"]["position"] == pytest.approx(p - 0.05 * a)
        if g["pre_grasp"] is None:
            continue
        dist = g["pre_grasp_approach"]["desired_distance"]
        pre = np.array(g["pre_grasp"]["pose"]["position"])
        assert pre == pytest.approx(p - dist * a)
        # behind it in the plane: the image of the pre-grasp's q
        assert pre[:2] == pytest.approx(frame.point(*g["pre_grasp"]["q"][:2]))
        assert g["retreat"]["pose"]["position"] == pytest.approx(p - 0.02 * a)
        assert g["pre_grasp_approach"]["frame"] == "panda_hand"


@pytest.mark.parametrize("axes", list(itertools.permutations("xyz", 2)))
def test_tool_axes_name_the_columns_of_a_right_handed_frame(axes):
    approach, closing = (0.0, 0.0, -1.0), (0.6, 0.8, 0.0)
    m = columns(rotation_quaternion(approach, closing, axes))
    col = {"x": 0, "y": 1, "z": 2}
    assert m[:, col[axes[0]]] == pytest.approx(approach, abs=1e-12)
    assert m[:, col[axes[1]]] == pytest.approx(closing, abs=1e-12)
    assert np.linalg.det(m) == pytest.approx(1.0)
    assert m[:, 0] == pytest.approx(np.cross(m[:, 1], m[:, 2]), abs=1e-12)


@pytest.mark.parametrize(
    "robot, expected",
    [
        ({"approach": "down"}, "robot.approach: 'down' must be planar or top_down"),
        ({"tool_axes": ["z", "z"]}, "robot.tool_axes: ['z', 'z'] must be two different axes"),
        ({"tool_axes": ["z", "w"]}, "robot.tool_axes:"),
        ({"tcp_offset": -0.1}, "robot.tcp_offset: -0.1 must be >= 0"),
        ({"ee_link": ""}, "robot.ee_link: '' must be a frame name"),
        ({"directions": "world"}, "robot.directions: 'world' must be ee_link or base"),
        ({"finger_joints": ["a", "a"]}, "robot.finger_joints: ['a', 'a'] must be the names of the two"),
        ({"yaw_limits": [0, 1]}, "robot.yaw_limits: [0, 1] must span at least pi"),
        ({"yaw_limits": [0, "x"]}, "robot.yaw_limits: "),
        ({"tool_axis": ["z", "y"]}, "robot.tool_axis: unknown key; did you mean 'tool_axes'?"),
    ],
)
def test_bad_robot_sections_are_named(robot, expected):
    with pytest.raises(ConfigError) as info:
        parse_config({**BOX_CONFIG, "robot": robot})
    assert expected in str(info.value)


# -- 2. MoveIt records --------------------------------------------------------------------------
def test_moveit_grasp_pose_is_the_end_effector_link(top_down):
    grasps = moveit_grasps(top_down, target_id="box_1", stamp_ns=1_500_000_000)
    records = [g for g in top_down["grasps"] if g["pre_grasp"] is not None]
    assert len(grasps) == len(records) > 1
    for out, g in zip(grasps, records):
        p = out["grasp_pose"]["pose"]
        assert [p["position"][k] for k in "xyz"] == g["ee_pose"]["position"]
        assert [p["orientation"][k] for k in "xyzw"] == g["ee_pose"]["orientation"]
        assert out["grasp_pose"]["header"] == {
            "stamp": {"sec": 1, "nanosec": 500_000_000},
            "frame_id": "table",
        }
        direction = out["pre_grasp_approach"]["direction"]
        assert direction["header"]["frame_id"] == "tool0" and direction["vector"] == {
            "x": 0.0,
            "y": 0.0,
            "z": 1.0,
        }
        assert out["post_grasp_retreat"]["direction"]["vector"] == {"x": 0.0, "y": 0.0, "z": -1.0}
        assert out["allowed_touch_objects"] == ["box_1"]
    quality = [g["grasp_quality"] for g in grasps]
    assert all(0 <= q <= 1 for q in quality) and all(a > b for a, b in zip(quality, quality[1:]))


def test_moveit_records_follow_the_robot_section():
    doc = plan(
        parse_config(
            box(palm=0, tool_axes=["x", "z"], directions="base", finger_joints=["left_joint", "right_joint"])
        )
    ).to_dict()
    grasps = moveit_grasps(doc)
    assert grasps and grasps[0]["grasp_posture"]["joint_names"] == ["left_joint", "right_joint"]
    for out in grasps:  # directions in the camera's frame: straight down into the table, and up
        direction = out["pre_grasp_approach"]["direction"]
        assert direction["header"]["frame_id"] == "table"
        assert direction["vector"] == {"x": 0.0, "y": 0.0, "z": -1.0}
        assert out["post_grasp_retreat"]["direction"]["vector"] == {"x": 0.0, "y": 0.0, "z": 1.0}
    m = columns(doc["grasps"][0]["pose"]["orientation"])
    assert m[:, 0] == pytest.approx([0, 0, -1], abs=1e-12)  # tool x along the approach
    # in ee_link the approach is the tool's x axis
    local = plan(parse_config(box(palm=0, tool_axes=["x", "z"]))).to_dict()
    assert moveit_grasps(local)[0]["pre_grasp_approach"]["direction"]["vector"] == {
        "x": 1.0,
        "y": 0.0,
        "z": 0.0,
    }


def test_pose_stamped_list_for_task_constructor_stacks(top_down):
    poses = moveit_poses(top_down)
    records = [g for g in top_down["grasps"] if g["pre_grasp"] is not None]
    assert [p["id"] for p in poses] == [g["id"] for g in moveit_grasps(top_down)]
    for out, g in zip(poses, records):
        X, Y, Z = g["pose"]["position"]
        pos = {k: [out[k]["pose"]["position"][c] for c in "xyz"] for k in ("grasp", "pre_grasp", "retreat")}
        # the end-effector link (0.1 m above the TCP) at the grasp, 0.02 m higher before and after
        assert pos["grasp"] == pytest.approx([X, Y, Z + 0.1])
        assert pos["pre_grasp"] == pytest.approx([X, Y, Z + 0.12])
        assert pos["retreat"] == pytest.approx([X, Y, Z + 0.12])
        assert out["pre_grasp"]["header"]["frame_id"] == "table"
    back = yaml.safe_load(moveit_yaml(top_down))
    assert back == {"grasps": moveit_grasps(top_down), "poses": poses}


def test_command_line_target_id(tmp_path):
    cfg = write_box_config(tmp_path, {"camera": CAMERA})
    proc = run_cli("plan", str(cfg), "--moveit", "g.yaml", "--target-id", "mug", "--quiet", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    grasps = yaml.safe_load((tmp_path / "g.yaml").read_text())["grasps"]
    assert grasps and all(g["allowed_touch_objects"] == ["mug"] for g in grasps)
    proc = run_cli("plan", str(cfg), "--moveit", "h.yaml", "--target-id", "", "--quiet", cwd=tmp_path)
    assert proc.returncode == 2 and "--target-id" in proc.stderr and not (tmp_path / "h.yaml").exists()


# -- 4. yaw -------------------------------------------------------------------------------------
def test_the_yaw_in_the_limits_nearest_the_start_is_chosen():
    frame = RobotFrame("t", ((0.001, 0, 0), (0, 0.001, 0)), 0.0, Tool("top_down"))
    start = (0, 0, 0.0, 10)  # closing yaw 0
    assert frame.yaw_sign((50, 50, 0.5, 10), start) == 1  # 0.5 is nearer 0 than 0.5 - pi
    assert frame.yaw_sign((50, 50, 3.0, 10), start) == -1  # 3.0 - pi = -0.14 is nearer
    pose = frame.pose((50, 50, 3.0, 10), start)
    assert math.atan2(pose["closing"][1], pose["closing"][0]) == pytest.approx(3.0 - math.pi)
    # limits [0, pi]: -pi/2 is outside, -pi/2 + pi inside, whatever the start
    half = RobotFrame("t", frame.transform, 0.0, Tool("top_down", yaw_limits=(0.0, math.pi)))
    assert half.yaw_sign((50, 50, -math.pi / 2, 10), (0, 0, -math.pi / 2, 10)) == -1
    # limits past pi: 3.0 + 2 pi k ... with [-pi/2, 2 pi] and a start at 3.1, 3.0 itself is nearest
    wide = RobotFrame("t", frame.transform, 0.0, Tool("top_down", yaw_limits=(-math.pi / 2, 2 * math.pi)))
    assert wide.yaw_sign((50, 50, 3.0, 10), (0, 0, 3.1, 10)) == 1


def test_yaw_limits_hold_for_every_grasp_and_every_run():
    raw = box(palm=0, yaw_limits=[0.0, math.pi])
    docs = [plan(parse_config(raw)).to_dict() for _ in range(2)]
    assert docs[0]["grasps"]
    assert [g["pose"] for g in docs[0]["grasps"]] == [g["pose"] for g in docs[1]["grasps"]]
    frame = RobotFrame("table", tuple(map(tuple, CAMERA["transform"])), 0.2)
    flipped = 0
    for g in docs[0]["grasps"]:
        cx, cy, _ = g["pose"]["closing"]
        assert -1e-9 <= math.atan2(cy, cx) <= math.pi + 1e-9
        # q, fingers and contacts stay as checked; the pose's closing axis runs from finger 1 to
        # finger 2, or, turned by pi (yaw_flipped), from finger 2 to finger 1
        f1, f2 = (np.mean(f, axis=0) for f in g["fingers"])
        along = np.subtract(frame.point(*f2), frame.point(*f1))
        sign = -1 if g["yaw_flipped"] else 1
        assert sign * along / np.linalg.norm(along) == pytest.approx([cx, cy], abs=1e-9)
        flipped += g["yaw_flipped"]
    assert 0 < flipped  # the limits turn some of them


def test_the_top_down_example_matches_its_hand_computed_poses():
    """examples/top_down_pick.py: a mirrored camera (negative determinant), poses checked by hand."""
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "examples" / "top_down_pick.py"
    spec = importlib.util.spec_from_file_location("examples_top_down_pick", path)
    example = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(example)
    transform = np.array(example.CAMERA["transform"])
    assert np.linalg.det(transform[:, :2]) < 0  # the camera mirrors the table
    result = example.plan()
    assert result.solved and result.to_dict()["robot"]["approach"] == "top_down"
    want = example.check(result)  # raises if a pose differs from the hand-computed one
    best = result.grasps[0]
    assert want["ee"][2] == pytest.approx(example.Z + 0.1034)
    # the check is not vacuous: the other yaw, or the other handedness, is refused
    with pytest.raises(AssertionError):
        np.testing.assert_allclose(
            best.pose["closing"], example.hand_computed(best.q, not best.yaw_flipped)["closing"]
        )


def test_auto_start_on_a_grid_of_more_cells_than_its_lattice():
    """``start: auto`` on 240 x 200 cells (more than START_POSITIONS): the lattice's step is
    fractional and its last column rounded up past the grid (an IndexError before)."""
    from omplgrasp.problem import build_problem

    raw = copy.deepcopy(BOX_CONFIG)
    raw["scene"] = {
        "polygons": {"shape": [200, 240], "target": [[110, 90], [130, 90], [130, 110], [110, 110]]}
    }
    raw["start"] = "auto"
    problem = build_problem(parse_config(raw))
    assert problem.collider.is_free(problem.start)


def test_the_robot_frame_figure_script_draws_the_conventions(tmp_path):
    import importlib.util
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    spec = importlib.util.spec_from_file_location(
        "examples_robot_frame_figure", root / "examples" / "robot_frame_figure.py"
    )
    figure = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(figure)
    out = figure.main(tmp_path / "robot_frame.png")
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert (root / "docs" / "images" / "robot_frame.png").is_file()  # docs/ROBOT_FRAME.md's copy
