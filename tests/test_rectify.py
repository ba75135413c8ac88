"""Slanted cameras (DESIGN, "Robot frame"): with a 3 x 3 homography the image is
rectified to the table plane at ``scene.resolution_m`` before segmentation, so
that the grid is metric, and poses map back through the homography exactly."""

import math

import numpy as np
import pytest

from omplgrasp.config import parse_config
from omplgrasp.plan import plan
from omplgrasp.problem import build_problem, build_scene
from omplgrasp.rectify import Rectification

R = 0.001  # metres per cell of the table grid
#: pixel -> table (metres): turned 20 degrees, 1 mm per pixel at the top-left corner, and a
#: perspective that shrinks the pixels' footprint to about 0.8 mm at the far corner
A = math.radians(20)
H = np.array(
    [
        [R * math.cos(A), -R * math.sin(A), 0.02],
        [R * math.sin(A), R * math.cos(A), -0.01],
        [0.0012, 0.0008, 1.0],
    ]
)
#: the target on the table: a 24 x 50 mm bar (metres), its long side along the table's X
BAR = (0.05, 0.07, 0.074, 0.12)  # X0, Y0, X1, Y1: 24 mm in X, 50 mm in Y


def to_table(M, x, y):
    X, Y, w = M @ np.array([x, y, 1.0])
    return np.array([X / w, Y / w])


def drawn_image(shape=(200, 240)) -> np.ndarray:
    """The camera's picture of the bar: a pixel is bright where its centre sees the bar."""
    h, w = shape
    ys, xs = np.mgrid[0:h, 0:w].astype(float)
    X, Y, s = np.tensordot(H, np.stack([xs, ys, np.ones_like(xs)]), axes=1)
    X, Y = X / s, Y / s
    x0, y0, x1, y1 = BAR
    return np.where((X >= x0) & (X <= x1) & (Y >= y0) & (Y <= y1), 220, 30).astype(np.uint8)


def config(image, **extra) -> dict:
    return {
        "units": "m",
        "scene": {"image": image, "resolution_m": R},
        "gripper": {
            "finger_length": 0.016,
            "finger_thickness": 0.004,
            "palm_thickness": 0.004,
            "max_opening": 0.036,  # wider than the bar's 24 mm, narrower than its 50 mm
        },
        "start": "auto",
        "camera": {"frame": "table", "transform": H.tolist(), "z": 0.01},
        "planner": {"name": "potential_bfs", "time_limit": 60.0, "seed": 1},  # converges long before
        **extra,
    }


def test_the_image_is_rectified_to_a_metric_grid():
    image = drawn_image()
    scene = build_scene(parse_config(config(image)))
    rect = scene.rectification
    T = np.array(scene.grid_transform)
    assert abs(np.linalg.det(T[:, :2])) == pytest.approx(R * R)  # square cells of resolution_m
    # the bar covers its area in cells of 1 mm (24 x 50 = 1200 cells, to its rasterised border)
    assert scene.target_area == pytest.approx(1200, rel=0.08)
    # every grid cell maps to the table as the image pixel it came from does
    for gx, gy in [(0.0, 0.0), (37.5, 12.25), (scene.shape[1] - 1.0, scene.shape[0] - 1.0)]:
        px = to_table(np.linalg.inv(rect.to_grid), gx, gy)
        assert T @ (gx, gy, 1.0) == pytest.approx(to_table(H, *px), abs=1e-12)
    # the part of the grid the camera does not see is no free space
    unseen = ~rect.visible()
    assert unseen.any() and scene.obstacles[unseen & ~scene.target].all()


def test_poses_map_back_through_the_homography_exactly():
    image = drawn_image()
    result = plan(parse_config(config(image)))
    assert result.solved
    rect = build_scene(parse_config(config(image))).rectification
    back = np.linalg.inv(rect.to_grid)  # grid cell -> image pixel
    x0, y0, x1, y1 = BAR
    for g in result.grasps:
        x, y, theta, d = g.q
        pixel = to_table(back, x, y)
        assert g.pose["position"][:2] == pytest.approx(to_table(H, *pixel), abs=1e-12)
        assert g.pose["position"][2] == 0.01
        # the closing axis: finite differences of pixel -> table along the fingers' line
        u = np.array([math.cos(theta), math.sin(theta)])
        h = 1e-5
        ends = [to_table(H, *to_table(back, *(np.array([x, y]) + t * h * u))) for t in (-1, 1)]
        along = (ends[1] - ends[0]) / np.linalg.norm(ends[1] - ends[0])
        sign = -1 if g.yaw_flipped else 1
        assert g.pose["closing"][:2] == pytest.approx(sign * along, abs=1e-6)
        # the grid is metric: the opening in cells is the opening in metres
        assert g.width_m == pytest.approx(d * R, rel=1e-9)
    best = result.grasps[0]
    X, Y = best.pose["position"][:2]
    assert x0 <= X <= x1 and y0 <= Y <= y1  # on the bar
    # across the bar's 24 mm (the 50 mm do not fit the 36 mm opening), within two cells
    assert best.width_m == pytest.approx(0.024, abs=2 * R)
    assert abs(best.pose["closing"][0]) == pytest.approx(1.0, abs=0.05)  # closing along the table's X


def test_config_points_are_pixels_of_the_camera_image():
    image = drawn_image()
    # the image pixel that sees the bar's centre, as a focus point and a target point
    X, Y = (BAR[0] + BAR[2]) / 2, (BAR[1] + BAR[3]) / 2
    px = to_table(np.linalg.inv(H), X, Y)
    cfg = parse_config(
        {
            **config(image),
            "units": "px",
            "gripper": {"finger_length": 16, "finger_thickness": 4, "palm_thickness": 4, "max_opening": 36},
            "scene": {
                "image": image,
                "resolution_m": R,
                "focus": [px.tolist()],
                "target": {"point": px.tolist()},
            },
        }
    )
    scene = build_scene(cfg)
    ((fx, fy),) = scene.focus_points
    assert np.array(scene.grid_transform) @ (fx, fy, 1.0) == pytest.approx([X, Y], abs=1e-9)
    problem = build_problem(cfg)
    assert problem.frame.is_affine and problem.frame.transform == scene.grid_transform


def test_rectification_refuses_a_grid_past_max_pixels():
    with pytest.raises(Exception, match="camera.transform: the table-plane grid"):
        Rectification.of(H, (200, 240), 1e-6, 1000)


def test_plan_all_plans_on_the_rectified_grid():
    from omplgrasp.pick import plan_all

    image = drawn_image()
    picks = plan_all(parse_config(config(image)))
    assert picks.complete and len(picks.picks) == 1
    best = picks.picks[0].result.grasps[0]
    X, Y = best.pose["position"][:2]
    x0, y0, x1, y1 = BAR
    assert x0 <= X <= x1 and y0 <= Y <= y1
    assert best.width_m == pytest.approx(best.q[3] * R)  # not warped a second time: still metric


def test_a_replanner_refuses_a_homography():
    from omplgrasp.errors import ConfigError
    from omplgrasp.replan import Replanner

    with pytest.raises(ConfigError, match="camera.transform: a Replanner takes an affine transform"):
        Replanner(parse_config(config(drawn_image())))
