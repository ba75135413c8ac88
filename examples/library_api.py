"""omplgrasp from a larger manipulation stack: plan, then hand the grasp to the robot.

The camera looks straight down at the table.  The config's ``camera`` section
maps a pixel ``(x, y)`` into the robot's table frame (metres); every grasp of
the result then carries its pose there (position, quaternion, approach and
closing axes) and its opening in metres.  Seen from above, the image's axes
are a mirror image of the table's (x right, y down against X, Y with Z up):
the transform's determinant is negative, and the pose stays right-handed.

The second part plans on a camera frame held in memory (an array, no
config file), with the start chosen automatically.

    python examples/library_api.py
"""

from __future__ import annotations

import math
from pathlib import Path

import cv2

import omplgrasp

ROOT = Path(__file__).resolve().parents[1]

#: 1 mm per pixel; the image origin at (0.40, 0.15) m of the table frame;
#: image x = table -Y, image y = table -X
CAMERA = {
    "frame": "table",
    "transform": [[0.0, -0.001, 0.40], [-0.001, 0.0, 0.15]],
    "z": 0.02,
}


def main() -> None:
    cfg = omplgrasp.load_config(
        ROOT / "configs" / "paper_fig3_far.yaml", overrides={"planner.time_limit": 2.0, "camera": CAMERA}
    )
    result = omplgrasp.plan(cfg)
    if not result.solved:
        raise SystemExit(f"no grasp: {result.status} ({result.reason})")
    best = result.grasps[0]
    print(f"status {result.status}; {len(result.grasps)} stable grasps; path of {len(result.path)} states")
    print(
        f"best grasp in the image: q = ({', '.join(f'{v:.2f}' for v in best.q)}) cells/rad, "
        f"focus distance {best.focus_distance:g} cells, overlap {best.overlap:.1f} cells"
    )
    pose = best.pose
    X, Y, Z = pose["position"]
    ax, ay, _ = pose["approach"]
    print(
        f"robot ({pose['frame']} frame): gripper at X = {X:.4f} m, Y = {Y:.4f} m, Z = {Z:.3f} m, "
        f"quaternion (x, y, z, w) = ({', '.join(f'{v:.4f}' for v in pose['orientation'])}), "
        f"approaching along {math.degrees(math.atan2(ay, ax)):.1f} deg, opening {best.width_m * 1000:.1f} mm"
    )

    # a camera frame as an array (here read from disk, in a stack from the camera driver)
    frame = cv2.imread(str(ROOT / "examples" / "data" / "fig3_pegs.png"), cv2.IMREAD_UNCHANGED)
    h, w = frame.shape[:2]
    again = omplgrasp.plan(
        image=frame,
        segmentation={"background": "flatten", "polarity": "dark"},
        target={"point": [w / 2, h / 2]},
        gripper={"finger_length": 30, "finger_thickness": 6, "palm_thickness": 8, "max_opening": 60},
        start="auto",
        camera=CAMERA,
        planner={"time_limit": 2.0, "params": {"first_grasp_only": True}},
    )
    print(
        f"from an array: {again.status}, start {tuple(round(v, 2) for v in again.start)}, "
        f"grasp at {tuple(round(v, 4) for v in again.grasps[0].pose['position'])} m"
        if again.solved
        else f"from an array: {again.status} ({again.reason})"
    )


if __name__ == "__main__":
    main()
