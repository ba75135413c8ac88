"""omplgrasp from a larger manipulation stack: plan, then hand the grasp to the robot.

The camera looks straight down at the table.  ``T_table_camera`` maps a point
of the image plane (metres, image axes: x right, y down) into the robot's
table frame; the best grasp becomes a pose ``(x, y, yaw, opening)`` there.

    python examples/library_api.py
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

import omplgrasp

ROOT = Path(__file__).resolve().parents[1]

# Camera-to-table transform (homogeneous, metres): the image origin sits at
# (0.40, -0.15) m in the robot's table frame and the image axes are turned by
# 90 degrees (image x = table -y, image y = table -x).
T_table_camera = np.array(
    [
        [0.0, -1.0, 0.40],
        [-1.0, 0.0, 0.15],
        [0.0, 0.0, 1.0],
    ]
)


def pose_in_table_frame(q, resolution_m: float) -> tuple[float, float, float, float]:
    """``(x, y, yaw, opening)`` in the table frame (metres, radians) of a
    configuration ``q = (x, y, theta, d)`` in the image (cells, radians).

    The yaw is the direction of the closing axis ``u = (cos theta, sin theta)``.
    """
    x, y, theta, d = (
        float(q[0]) * resolution_m,
        float(q[1]) * resolution_m,
        float(q[2]),
        float(q[3]) * resolution_m,
    )
    p = T_table_camera @ np.array([x, y, 1.0])
    u = T_table_camera[:2, :2] @ np.array([math.cos(theta), math.sin(theta)])
    return float(p[0]), float(p[1]), math.atan2(u[1], u[0]), d


def main() -> None:
    cfg = omplgrasp.load_config(
        ROOT / "configs" / "paper_fig3_far.yaml", overrides={"planner.time_limit": 2.0}
    )
    result = omplgrasp.plan(cfg)
    if not result.solved:
        raise SystemExit(f"no grasp: {result.status} ({result.reason})")
    res = cfg.scene.resolution_m
    best = result.grasps[0]
    print(f"status {result.status}; {len(result.grasps)} stable grasps; path of {len(result.path)} states")
    print(
        f"best grasp in the image: q = ({', '.join(f'{v:.2f}' for v in best.q)}) cells/rad, "
        f"focus distance {best.focus_distance:g} cells, overlap {best.overlap:.1f} cells"
    )
    x, y, yaw, opening = pose_in_table_frame(best.q, res)
    print(
        f"robot: move the gripper to x = {x:.4f} m, y = {y:.4f} m, yaw = {math.degrees(yaw):.1f} deg, "
        f"opening {opening * 1000:.1f} mm, then close"
    )
    # The whole approach, as waypoints in the table frame:
    for q in result.path:
        print("  waypoint x, y, yaw, opening:", tuple(round(v, 4) for v in pose_in_table_frame(q, res)))


if __name__ == "__main__":
    main()
