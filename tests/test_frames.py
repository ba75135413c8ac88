"""Grasp poses in the robot's frame (DESIGN, "Robot frame"), against hand-computed transforms."""

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation
from support import BOX_CONFIG

from omplgrasp.config import parse_config
from omplgrasp.errors import ConfigError
from omplgrasp.frames import RobotFrame, Tool, rotation_quaternion
from omplgrasp.plan import plan
from omplgrasp.problem import build_problem


def _columns(quaternion) -> np.ndarray:
    return Rotation.from_quat(quaternion).as_matrix()


def test_image_frame_pose():
    # theta = 0: the fingers close along +x, the fingertips point along +y (image down)
    pose = RobotFrame.default(0.001).pose((100, 50, 0.0, 30))
    assert pose["frame"] == "image"
    assert pose["position"] == pytest.approx([0.1, 0.05, 0.0])
    assert pose["approach"] == pytest.approx([0, 1, 0]) and pose["closing"] == pytest.approx([1, 0, 0])
    m = _columns(pose["orientation"])
    # tool_axes [z, y]: z = approach, y = closing, x = y x z = (1, 0, 0) x (0, 1, 0) = (0, 0, 1)
    assert m == pytest.approx(np.array([[0, 0, 1], [1, 0, 0], [0, 1, 0]]).T, abs=1e-12)
    assert RobotFrame.default(0.001).width_m((100, 50, 0.0, 30)) == pytest.approx(0.03)
    # tool_axes [x, y]: columns approach, closing, approach x closing = (0, 1, 0) x (1, 0, 0) = (0, 0, -1)
    old = RobotFrame("image", ((0.001, 0, 0), (0, 0.001, 0)), 0.0, Tool(tool_axes=("x", "y")))
    m = _columns(old.pose((100, 50, 0.0, 30))["orientation"])
    assert m == pytest.approx(np.array([[0, 1, 0], [1, 0, 0], [0, 0, -1]]).T, abs=1e-12)


def test_mirrored_camera_keeps_a_right_handed_pose():
    # y flipped (det A < 0): the table's Y points up the image
    frame = RobotFrame("table", ((0.002, 0.0, 0.1), (0.0, -0.002, 0.5)), 0.3)
    q = (100, 50, math.pi / 2, 20)  # u = (0, 1) image, v = (-1, 0)
    pose = frame.pose(q)
    assert pose["position"] == pytest.approx([0.1 + 0.2, 0.5 - 0.1, 0.3])
    assert pose["closing"] == pytest.approx([0, -1, 0])  # A u = (0, -0.002)
    assert pose["approach"] == pytest.approx([-1, 0, 0])  # A v = (-0.002, 0)
    m = _columns(pose["orientation"])
    assert np.linalg.det(m) == pytest.approx(1.0)
    assert m[:, 2] == pytest.approx([-1, 0, 0], abs=1e-12) and m[:, 1] == pytest.approx([0, -1, 0], abs=1e-12)
    assert m[:, 0] == pytest.approx([0, 0, -1], abs=1e-12)  # y x z = (0, -1, 0) x (-1, 0, 0)
    assert frame.width_m(q) == pytest.approx(20 * 0.002)


def test_rotated_and_scaled_camera():
    r, a = 0.0005, math.radians(30)
    c, s = math.cos(a), math.sin(a)
    frame = RobotFrame("base", ((r * c, -r * s, 1.0), (r * s, r * c, -2.0)), 0.05)
    q = (40, 20, 0.25, 36)
    pose = frame.pose(q)
    assert pose["position"] == pytest.approx(
        [1.0 + r * (c * 40 - s * 20), -2.0 + r * (s * 40 + c * 20), 0.05]
    )
    # a rotation of the image turns both axes by 30 degrees
    assert pose["closing"][:2] == pytest.approx([math.cos(0.25 + a), math.sin(0.25 + a)])
    assert pose["approach"][:2] == pytest.approx([-math.sin(0.25 + a), math.cos(0.25 + a)])
    assert frame.width_m(q) == pytest.approx(36 * r)
    m = _columns(pose["orientation"])
    assert m[:, 2] == pytest.approx(pose["approach"], abs=1e-12)
    assert m[:, 1] == pytest.approx(pose["closing"], abs=1e-12)


def test_sheared_camera_keeps_the_approach_and_a_rotation():
    frame = RobotFrame("table", ((0.001, 0.0004, 0.0), (0.0, 0.002, 0.0)), 0.0)
    pose = frame.pose((10, 10, 0.7, 12))
    m = _columns(pose["orientation"])
    assert m.T @ m == pytest.approx(np.eye(3), abs=1e-12) and np.linalg.det(m) == pytest.approx(1.0)
    assert m[:, 2] == pytest.approx(pose["approach"], abs=1e-12)
    a, c = np.array(pose["approach"]), np.array(pose["closing"])
    perpendicular = c - (c @ a) * a  # the closing axis' part perpendicular to the approach
    assert m[:, 1] == pytest.approx(perpendicular / np.linalg.norm(perpendicular), abs=1e-12)


def test_plan_gives_every_grasp_a_pose_in_the_configured_frame():
    raw = {
        **BOX_CONFIG,
        "camera": {"frame": "table", "transform": [[0.002, 0, 0.1], [0, -0.002, 0.5]], "z": 0.3},
    }
    result = plan(parse_config(raw))
    doc = result.to_dict()
    assert doc["frame"] == "table" and doc["units"] == {"q": "cells, rad", "pose": "m"}
    frame = RobotFrame("table", ((0.002, 0, 0.1), (0, -0.002, 0.5)), 0.3)
    assert doc["grasps"]
    for g in doc["grasps"]:
        want = frame.pose(g["q"], doc["start"])
        assert g["pose"]["frame"] == "table"
        for key in ("position", "orientation", "approach", "closing"):
            assert g["pose"][key] == pytest.approx(want[key])
        assert g["width_m"] == pytest.approx(0.002 * g["q"][3])


def test_default_frame_is_the_image_in_metres():
    doc = plan(parse_config(BOX_CONFIG)).to_dict()
    g = doc["grasps"][0]
    assert doc["frame"] == "image" and g["pose"]["frame"] == "image"
    assert g["pose"]["position"][:2] == pytest.approx([0.001 * g["q"][0], 0.001 * g["q"][1]])


@pytest.mark.parametrize(
    "camera, expected",
    [
        ({"transform": [[1, 0], [0, 1]]}, "camera.transform: "),
        ({"transform": [[0.001, 0.002, 0], [0.002, 0.004, 0]]}, "maps the image to a line"),
        ({"transform": [[0.001, 0, "a"], [0, 0.001, 0]]}, "or a 3 x 3 homography"),
        ({"transform": [[1, 0, 0], [0, 1, 0], [1, 0, 0]]}, "its determinant is 0"),
        ({"frame": ""}, "camera.frame: '' must be a frame name"),
        ({"z": float("nan")}, "camera.z: nan must be a finite number"),
        ({"frames": "x"}, "camera.frames: unknown key; did you mean 'frame'?"),
        (3, "camera: must be a mapping"),
    ],
)
def test_bad_camera_sections_are_named(camera, expected):
    with pytest.raises(ConfigError) as info:
        parse_config({**BOX_CONFIG, "camera": camera})
    assert expected in str(info.value)


def test_target_point_follows_the_units():
    # two boxes; the point picks the right one in pixels and, as the same place, in metres
    boxes = {
        "shape": [120, 120],
        "target": [[10, 10], [30, 10], [30, 30], [10, 30]],
        "obstacles": [[[80, 80], [100, 80], [100, 100], [80, 100]]],
    }
    px = parse_config({**BOX_CONFIG, "scene": {"polygons": boxes, "target": {"point": [90, 90]}}})
    m = {
        "units": "m",
        "scene": {"polygons": boxes, "target": {"point": [0.09, 0.09]}, "resolution_m": 0.001},
        "gripper": {k: v / 1000 for k, v in BOX_CONFIG["gripper"].items()},
        "start": [0.06, 0.02, 0.0, 0.04],
    }
    assert px.scene.target == {"point": [90.0, 90.0]}
    assert parse_config(m).scene.target == {"point": pytest.approx([90.0, 90.0])}


def _homography() -> np.ndarray:
    """A camera looking at the table at a slant: a rotation and scale, then perspective."""
    r, a = 0.001, math.radians(20)
    c, s = math.cos(a), math.sin(a)
    return np.array([[r * c, -r * s, 0.2], [r * s, r * c, -0.1], [0.0004, 0.0002, 1.0]])


def test_homography_maps_points_and_directions_through_its_jacobian():
    H = _homography()
    frame = RobotFrame("table", tuple(tuple(row) for row in H), 0.02)
    q = (60, 40, 0.4, 30)

    def project(x, y):
        X, Y, w = H @ (x, y, 1.0)
        return np.array([X / w, Y / w])

    pose = frame.pose(q)
    assert pose["position"] == pytest.approx([*project(60, 40), 0.02])
    # directions: finite differences of the projection at the grasp centre
    u = np.array([math.cos(0.4), math.sin(0.4)])
    v = np.array([-math.sin(0.4), math.cos(0.4)])
    h = 1e-4
    for key, w in (("closing", u), ("approach", v)):
        along = project(*(np.array([60, 40]) + h * w)) - project(*(np.array([60, 40]) - h * w))
        assert pose[key][:2] == pytest.approx(along / np.linalg.norm(along), abs=1e-6)
    assert np.linalg.det(_columns(pose["orientation"])) == pytest.approx(1.0)
    # the width is the distance between the images of the two finger faces
    ends = [project(*(np.array([60, 40]) + t * 15 * u)) for t in (-1, 1)]
    assert frame.width_m(q) == pytest.approx(float(np.linalg.norm(ends[1] - ends[0])))
    # an affine matrix written with three rows is the affine map
    affine = RobotFrame("t", ((0.002, 0, 0.1), (0, 0.002, 0.2), (0, 0, 1)))
    assert affine.is_affine and affine.jacobian(5, 7) == pytest.approx(0.002 * np.eye(2))


def test_plan_with_a_homography_camera():
    H = _homography()
    cfg = parse_config({**BOX_CONFIG, "camera": {"frame": "table", "transform": H.tolist()}})
    doc = plan(cfg).to_dict()
    # the polygons are pixels of the camera image; the grid is the table's, rectified (test_rectify.py)
    rect = build_problem(cfg).scene.rectification
    g = doc["grasps"][0]
    px, py, s = np.linalg.inv(rect.to_grid) @ (g["q"][0], g["q"][1], 1.0)
    X, Y, w = H @ (px / s, py / s, 1.0)
    assert g["pose"]["frame"] == "table" and g["pose"]["position"][:2] == pytest.approx([X / w, Y / w])
    assert doc["scene"]["grid_transform"] == [list(r) for r in rect.grid_transform]
    assert g["pre_grasp"] is not None and g["width_m"] == pytest.approx(0.001 * g["q"][3])


def test_homography_whose_horizon_crosses_the_image_is_refused():
    # w = 1 - x / 60 changes sign at x = 60, inside the 120-cell-wide scene
    H = [[0.001, 0, 0], [0, 0.001, 0], [-1 / 60, 0, 1]]
    with pytest.raises(ConfigError, match="camera.transform: puts the horizon"):
        plan(parse_config({**BOX_CONFIG, "camera": {"transform": H}}))


def test_messages_speak_the_config_units():
    m = {
        "units": "m",
        "scene": {
            "polygons": {
                "shape": [120, 120],
                "target": [[0.05, 0.05], [0.07, 0.05], [0.07, 0.07], [0.05, 0.07]],
            },
            "focus": [[0.01, 0.01]],
            "resolution_m": 0.001,
        },
        "gripper": {k: v / 1000 for k, v in BOX_CONFIG["gripper"].items()},
        "start": [0.06, 0.02, 0.0, 0.04],
    }
    with pytest.raises(Exception, match=r"scene.focus: point \[0.01, 0.01\] m is not on the target"):
        plan(parse_config(m))
    on_target = {**m, "scene": {**m["scene"], "focus": "centroid"}, "start": [0.06, 0.06, 0.0, 0.04]}
    with pytest.raises(Exception, match=r"start: \[0.06, 0.06, 0, 0.04\] \(m, rad\) puts the gripper on the"):
        plan(parse_config(on_target))


def test_a_config_wholly_in_metres_equals_its_pixel_twin():
    """Every length and point in metres (0.1 mm per cell, values whose product with
    10000 is not exact in floating point) gives the same problem and plan as in cells."""
    res = 0.0001

    def m(v):  # the decimal a user writes for v cells
        return float(f"{v * res:.10g}")

    target = [[51, 48], [79, 48], [79, 61], [51, 61]]  # edges on cell centres
    post = [[93, 12], [99, 12], [99, 24], [93, 24]]
    px = {
        "scene": {
            "polygons": {"shape": [120, 130], "target": target, "obstacles": [post]},
            "resolution_m": res,
            "focus": [[58, 51]],
            "exclude_contour": [[51, 58, 51, 61]],
        },
        "gripper": {**BOX_CONFIG["gripper"], "finger_length": 29, "finger_thickness": 3, "max_opening": 48},
        "start": [58, 24, 0.0, 48],
        "planner": BOX_CONFIG["planner"],
    }
    metres = {
        "units": "m",
        "scene": {
            "polygons": {
                "shape": [120, 130],
                "target": [[m(x), m(y)] for x, y in target],
                "obstacles": [[[m(x), m(y)] for x, y in post]],
            },
            "resolution_m": res,
            "focus": [[m(58), m(51)]],
            "exclude_contour": [[m(51), m(58), m(51), m(61)]],
        },
        "gripper": {k: m(v) for k, v in px["gripper"].items()},
        "start": [m(58), m(24), 0.0, m(48)],
        "planner": BOX_CONFIG["planner"],
    }
    a, b = parse_config(px), parse_config(metres)
    assert b.start == a.start and b.gripper == a.gripper and b.scene.focus == a.scene.focus
    assert b.scene.exclude_contour == a.scene.exclude_contour
    pa, pb = build_problem(a), build_problem(b)
    assert np.array_equal(pa.scene.target, pb.scene.target)
    assert np.array_equal(pa.scene.obstacles, pb.scene.obstacles)
    assert np.array_equal(pa.scene.excluded, pb.scene.excluded) and pa.scene.excluded.any()
    ra, rb = plan(a), plan(b)
    assert ra.status == rb.status == "exact_solution"
    assert [g.q for g in ra.grasps] == [g.q for g in rb.grasps]
    assert ra.grasps[0].pose == rb.grasps[0].pose


def test_quaternions_are_scipys_bit_for_bit():
    """``rotation_quaternion`` computes with numpy what ``Rotation.from_matrix(m).as_quat()``
    gives (the nearly parallel pairs: a matrix scipy orthogonalises first)."""
    rng = np.random.default_rng(7)
    axes = [("z", "y"), ("x", "z"), ("y", "x")]
    for n in range(600):
        a = rng.normal(size=2 + n % 2)
        c = a * 1.5 + rng.normal(size=a.size) * (1e-9 if n % 5 == 0 else 1.0)
        first, second = axes[n % 3]
        q = rotation_quaternion(a, c, (first, second))
        a3, c3 = np.zeros(3), np.zeros(3)
        a3[: a.size], c3[: c.size] = a, c
        a3 /= np.linalg.norm(a3)
        c3 -= (c3 @ a3) * a3
        c3 /= np.linalg.norm(c3)
        m = np.zeros((3, 3))
        col = {"x": 0, "y": 1, "z": 2}
        (third,) = set("xyz") - {first, second}
        m[:, col[first]], m[:, col[second]] = a3, c3
        cyclic = (first + second + third) in ("xyz", "yzx", "zxy")
        m[:, col[third]] = np.cross(a3, c3) if cyclic else np.cross(c3, a3)
        expected = Rotation.from_matrix(m).as_quat()
        expected = -expected if expected[3] < 0 else expected
        assert q == [float(v) + 0.0 for v in expected], (n, a, c)
