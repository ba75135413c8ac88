"""A top-down pick with a Franka-style hand, seen by a camera that mirrors the table.

The camera looks straight down; its image's x runs along the table's +Y and
its y along +X, so the transform ``[[0, r, X0], [r, 0, Y0]]`` has a negative
determinant (a mirror).  The gripper has no palm in the plane
(``palm_thickness: 0``), so the tool comes from above: ``robot.approach`` is
``top_down`` by default, the tool's z axis points into the table and its y
axis along the closing direction (``tool_axes: [z, y]``), and the flange
(``panda_link8``) sits ``tcp_offset`` = 0.1034 m above the TCP.

Every pose of the best grasp is checked against the formulas worked out by
hand for this camera (below, without the library's frame code): a grasp
``q = (x, y, theta, d)`` in cells has its TCP at ``(X0 + r y, Y0 + r x, z)``,
its closing axis ``(sin theta, cos theta, 0)`` (or its negative, when the
yaw in ``yaw_limits`` nearest the start's is ``theta + pi``), and the rotation
``[[-c_y, c_x, 0], [c_x, c_y, 0], [0, 0, -1]]`` of columns ``x = y x z``,
``y`` = closing, ``z = (0, 0, -1)``: a half turn about the horizontal axis
``(sin(a/2), cos(a/2), 0)`` with ``(c_x, c_y) = (sin a, cos a)``, the
quaternion ``(sin(a/2), cos(a/2), 0, 0)``.

    python examples/top_down_pick.py
"""

from __future__ import annotations

import math

import cv2
import numpy as np

import omplgrasp
from omplgrasp.export import moveit_grasps

R = 0.001  # metres per pixel
X0, Y0, Z = 0.30, -0.20, 0.015  # the image origin on the table; the TCP's height (metres)
CAMERA = {"frame": "panda_link0", "transform": [[0.0, R, X0], [R, 0.0, Y0]], "z": Z}
ROBOT = {
    "tcp_offset": 0.1034,
    "ee_link": "panda_link8",
    "finger_joints": ["panda_finger_joint1", "panda_finger_joint2"],
    "yaw_limits": [-math.pi / 2, math.pi / 2],
}
APPROACH = 0.05  # metres above the grasp the hand comes down from


def scene() -> np.ndarray:
    """A dark table, a bright 70 x 26 mm box to pick and a post beside it (one pixel a millimetre)."""
    image = np.full((160, 200), 40, np.uint8)
    cv2.rectangle(image, (65, 67), (134, 92), 210, -1)  # the box, 70 x 26 px
    cv2.circle(image, (160, 40), 9, 210, -1)  # a post
    return image


def plan() -> omplgrasp.PlanResult:
    """The pick: the box at the image centre, the start chosen automatically."""
    return omplgrasp.plan(
        image=scene(),
        target={"point": [100, 80]},
        resolution_m=R,
        gripper={"finger_length": 14, "finger_thickness": 5, "palm_thickness": 0, "max_opening": 40},
        start="auto",
        camera=CAMERA,
        robot=ROBOT,
        approach={"desired_distance": APPROACH, "min_distance": 0.01},
        retreat={"desired_distance": 0.08, "min_distance": 0.02},
        planner={"time_limit": 20.0, "seed": 1},  # it converges in well under a second
    )


def hand_computed(q, flipped: bool) -> dict:
    """The poses of a grasp ``q`` for this camera and hand, from the formulas of the module docstring."""
    x, y, theta, d = q
    a = theta + (math.pi if flipped else 0.0)  # the closing axis (sin a, cos a) on the table
    cx, cy = math.sin(a), math.cos(a)
    tcp = [X0 + R * y, Y0 + R * x, Z]
    return {
        "position": tcp,
        "closing": [cx, cy, 0.0],
        "matrix": np.array([[-cy, cx, 0.0], [cx, cy, 0.0], [0.0, 0.0, -1.0]]),
        "quaternion": [math.sin(a / 2), math.cos(a / 2), 0.0, 0.0],
        "ee": [tcp[0], tcp[1], Z + 0.1034],
        "pre_grasp": [tcp[0], tcp[1], Z + APPROACH],
        "retreat": [tcp[0], tcp[1], Z + 0.08],
        "width_m": R * d,
    }


def check(result: omplgrasp.PlanResult) -> dict:
    """The best grasp's poses against :func:`hand_computed`; an AssertionError if one differs."""
    from scipy.spatial.transform import Rotation

    best = result.grasps[0]
    want = hand_computed(best.q, best.yaw_flipped)
    close = np.testing.assert_allclose
    close(best.pose["position"], want["position"], atol=1e-12)
    close(best.pose["approach"], [0.0, 0.0, -1.0], atol=1e-12)
    close(best.pose["closing"], want["closing"], atol=1e-12)
    q = np.array(best.pose["orientation"])
    sign = 1.0 if q @ want["quaternion"] >= 0 else -1.0  # w = 0: q and -q are the same rotation
    close(sign * q, want["quaternion"], atol=1e-12)
    close(Rotation.from_quat(q).as_matrix(), want["matrix"], atol=1e-12)
    close(best.ee_pose["position"], want["ee"], atol=1e-12)
    close(best.pre_grasp_pose["position"], want["pre_grasp"], atol=1e-12)
    close(best.retreat_pose["position"], want["retreat"], atol=1e-12)
    close(best.width_m, want["width_m"], rtol=1e-12)
    yaw = math.atan2(want["closing"][1], want["closing"][0])
    assert -math.pi / 2 - 1e-9 <= yaw <= math.pi / 2 + 1e-9, yaw  # within robot.yaw_limits
    return want


def main() -> dict:
    result = plan()
    if not result.solved:
        raise SystemExit(f"no grasp: {result.status} ({result.reason})")
    want = check(result)
    best = result.grasps[0]
    grasp = moveit_grasps(result.to_dict(), target_id="box")[0]
    p = grasp["grasp_pose"]["pose"]["position"]
    print(f"grasp q = ({', '.join(f'{v:.2f}' for v in best.q)}) cells/rad, yaw flipped: {best.yaw_flipped}")
    print(
        f"TCP {np.round(best.pose['position'], 4).tolist()} m, "
        f"closing {np.round(want['closing'], 4).tolist()}"
    )
    print(f"quaternion (x, y, z, w) {np.round(best.pose['orientation'], 4).tolist()}: tool z points down")
    print(
        f"MoveIt grasp_pose (panda_link8) at {[round(p[k], 4) for k in 'xyz']} m, "
        f"fingers {grasp['grasp_posture']['points'][0]['positions']} m, "
        f"approach {grasp['pre_grasp_approach']['direction']['vector']} in "
        f"{grasp['pre_grasp_approach']['direction']['header']['frame_id']}"
    )
    print("every pose equals the hand-computed one")
    return want


if __name__ == "__main__":
    main()
