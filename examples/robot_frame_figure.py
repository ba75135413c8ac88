"""The figure of the tool conventions in docs/ROBOT_FRAME.md: docs/images/robot_frame.png.

Two grasps of the same box, one by a ``top_down`` tool (no palm in the
plane: it comes down along -Z) and one by a ``planar`` tool (it approaches in
the table plane), each with the tool's axes at the TCP (``tool_axes: [z, y]``:
z along the approach, y along the closing axis, x = y x z), the end-effector
link ``tcp_offset`` back along the approach, and the pre-grasp and retreat
poses.  The poses come from :class:`omplgrasp.frames.RobotFrame`.

    python examples/robot_frame_figure.py [OUT.png]
"""

from __future__ import annotations

import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from scipy.spatial.transform import Rotation  # noqa: E402

from omplgrasp.frames import RobotFrame, Tool  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "docs" / "images" / "robot_frame.png"
R = 0.001  # metres per cell
#: the grasp (cells, radians): across the box's 30 mm, the fingers 34 mm apart
Q = (60.0, 60.0, 0.0, 34.0)
BOX = (45, 30, 75, 90)  # cells x0, y0, x1, y1: 30 x 60 mm
COLOURS = {"x": "tab:red", "y": "tab:green", "z": "tab:blue"}


def draw(ax, approach: str) -> None:
    tool = Tool(approach, tcp_offset=0.055)
    frame = RobotFrame("table", ((R, 0.0, 0.0), (0.0, R, 0.0)), 0.01, tool)
    poses = frame.grasp_poses(Q, start=(60, 10, 0.0, 40), pre_grasp_m=0.025, retreat_m=0.04)
    pose = poses.pose
    p = np.array(pose["position"])
    m = Rotation.from_quat(pose["orientation"]).as_matrix()
    # the table and the box (its top at the TCP's height)
    x0, y0, x1, y1 = (v * R for v in BOX)
    ax.plot_surface(*np.meshgrid([0.0, 0.12], [0.0, 0.12]), np.zeros((2, 2)), color="0.9", alpha=0.5)
    for z in (0.0, 0.02):
        ax.plot([x0, x1, x1, x0, x0], [y0, y0, y1, y1, y0], [z] * 5, color="0.35")
    for x, y in ((x0, y0), (x1, y0), (x1, y1), (x0, y1)):
        ax.plot([x, x], [y, y], [0.0, 0.02], color="0.35")
    # the fingers: two pads across the box
    closing = np.array(pose["closing"])
    half = 0.5 * Q[3] * R
    for s in (-1, 1):
        c = p + s * (half + 0.003) * closing
        if approach == "top_down":
            ax.plot(*np.array([c - [0, 0, 0.008], c + [0, 0, 0.025]]).T, color="k", lw=5, alpha=0.6)
        else:
            a = np.array(pose["approach"])
            ax.plot(*np.array([c - 0.01 * a, c + 0.01 * a]).T, color="k", lw=5, alpha=0.6)
    # the tool's axes at the TCP
    for i, name in enumerate("xyz"):
        ax.quiver(*p, *(0.025 * m[:, i]), color=COLOURS[name], lw=2, arrow_length_ratio=0.25)
        ax.text(*(p + 0.029 * m[:, i]), name, color=COLOURS[name], fontsize=10, weight="bold")
    # the end-effector link, the pre-grasp and the retreat
    ee, pre, back = (np.array(x["position"]) for x in (poses.ee_pose, poses.pre_grasp, poses.retreat))
    ax.plot(*np.array([p, ee]).T, color="tab:purple", ls=":", lw=1.5)
    ax.scatter(*ee, color="tab:purple", s=30)
    ax.text(*(ee + [0.004, 0, 0.004]), "ee_link", color="tab:purple", fontsize=8)
    ax.scatter(*pre, color="tab:orange", s=30, marker="^")
    ax.text(*(pre + [0.004, 0, -0.008]), "pre_grasp", color="tab:orange", fontsize=8)
    ax.scatter(*back, color="tab:gray", s=30, marker="s")
    ax.text(*(back + [0.004, 0, 0.002]), "retreat", color="tab:gray", fontsize=8)
    ax.scatter(*p, color="k", s=20)
    ax.text(*(p + [0.003, 0.003, -0.01]), "TCP", fontsize=8)
    ax.set_title(f"approach: {approach}", fontsize=10)
    ax.set_xlim(0.02, 0.10)
    ax.set_ylim(0.02, 0.10)
    ax.set_zlim(0.0, 0.08)
    ax.set_box_aspect((1, 1, 1))
    ax.set_xlabel("X (m)", fontsize=8)
    ax.set_ylabel("Y (m)", fontsize=8)
    ax.set_zlabel("Z (m)", fontsize=8)
    ax.tick_params(labelsize=6)
    ax.view_init(elev=24, azim=-58)


def main(out: Path = OUT) -> Path:
    fig = plt.figure(figsize=(9, 4.4))
    for k, approach in enumerate(("top_down", "planar")):
        draw(fig.add_subplot(1, 2, k + 1, projection="3d"), approach)
    fig.suptitle("tool_axes [z, y]: z = approach, y = closing (finger 1 to finger 2), x = y x z", fontsize=10)
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


if __name__ == "__main__":
    print(main(Path(sys.argv[1]) if len(sys.argv) > 1 else OUT))
