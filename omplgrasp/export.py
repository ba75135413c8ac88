"""Grasps as ``moveit_msgs/Grasp`` records (YAML), for a MoveIt pick pipeline.

:func:`moveit_grasps` turns the grasps of a result document (``omplgrasp.result/1``)
into the fields of ``moveit_msgs/msg/Grasp``, in the order of the result:

- ``grasp_pose`` (``geometry_msgs/PoseStamped``): the grasp's ``pose`` in the
  camera section's frame (``header.frame_id``);
- ``pre_grasp_approach`` / ``post_grasp_retreat``
  (``moveit_msgs/GripperTranslation``): the result's records, the direction
  in the gripper frame (``x`` = approach, :data:`GRIPPER_FRAME`);
- ``pre_grasp_posture`` / ``grasp_posture`` (``trajectory_msgs/JointTrajectory``):
  the two fingers' positions, each half the opening (metres), for the joints
  :data:`FINGER_JOINTS`;
- ``grasp_quality``: the grasp's ``robust`` (``epsilon`` without one), higher
  is better, as MoveIt ranks;
- ``allowed_touch_objects``: the target's id.

Grasps without a free straight approach (``pre_grasp`` null) are left out: a
pick pipeline cannot execute them.
"""

from __future__ import annotations

import yaml

__all__ = ["FINGER_JOINTS", "GRIPPER_FRAME", "moveit_grasps", "moveit_yaml"]

#: The frame of the approach and retreat directions: the gripper frame, x = approach.
GRIPPER_FRAME = "gripper"
#: The finger joints of the postures (prismatic, metres from the gripper's centre).
FINGER_JOINTS = ("finger_1_joint", "finger_2_joint")


def _posture(width: float, seconds: float) -> dict:
    return {
        "joint_names": list(FINGER_JOINTS),
        "points": [
            {
                "positions": [width / 2, width / 2],
                "time_from_start": {"sec": int(seconds), "nanosec": int(round((seconds % 1) * 1e9))},
            }
        ],
    }


def _translation(record: dict) -> dict:
    x, y, z = record["direction"]
    return {
        "direction": {"header": {"frame_id": GRIPPER_FRAME}, "vector": {"x": x, "y": y, "z": z}},
        "desired_distance": record["desired_distance"],
        "min_distance": record["min_distance"],
    }


def moveit_grasps(doc: dict, *, target_id: str = "target") -> list[dict]:
    """The grasps of a result document as ``moveit_msgs/Grasp`` mappings."""
    out = []
    for i, g in enumerate(doc.get("grasps", [])):
        if g.get("pre_grasp") is None or g.get("pose") is None:
            continue
        pose = g["pose"]
        (X, Y, Z), (qx, qy, qz, qw) = pose["position"], pose["orientation"]
        quality = g.get("quality") or {}
        score = quality.get("robust")
        if score is None:
            score = quality.get("epsilon", 0.0)
        out.append(
            {
                "id": f"grasp_{i}",
                "pre_grasp_posture": _posture(g["pre_grasp"]["width_m"], 0.5),
                "grasp_posture": _posture(g["width_m"], 1.0),
                "grasp_pose": {
                    "header": {"frame_id": pose["frame"]},
                    "pose": {
                        "position": {"x": X, "y": Y, "z": Z},
                        "orientation": {"x": qx, "y": qy, "z": qz, "w": qw},
                    },
                },
                "grasp_quality": float(score),
                "pre_grasp_approach": _translation(g["pre_grasp_approach"]),
                "post_grasp_retreat": _translation(g["post_grasp_retreat"]),
                "max_contact_force": 0.0,
                "allowed_touch_objects": [target_id],
            }
        )
    return out


def moveit_yaml(doc: dict, *, target_id: str = "target") -> str:
    """:func:`moveit_grasps` as a YAML document: ``{grasps: [...]}``."""
    return yaml.safe_dump({"grasps": moveit_grasps(doc, target_id=target_id)}, sort_keys=False)
