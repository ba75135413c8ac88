"""The moveit_msgs/Grasp export (``omplgrasp plan ... --moveit FILE``)."""

import json

import pytest
import yaml
from support import BOX_CONFIG, run_cli, write_box_config

from omplgrasp.config import parse_config
from omplgrasp.export import FINGER_JOINTS, moveit_grasps, moveit_poses, moveit_yaml
from omplgrasp.plan import plan


@pytest.fixture(scope="module")
def doc():
    raw = {
        **BOX_CONFIG,
        "camera": {"frame": "table", "transform": [[0, -0.001, 0.4], [-0.001, 0, 0.1]], "z": 0.2},
    }
    return plan(parse_config(raw)).to_dict()


def test_every_grasp_with_an_approach_becomes_a_moveit_grasp(doc):
    grasps = moveit_grasps(doc, target_id="box")
    with_approach = [g for g in doc["grasps"] if g["pre_grasp"] is not None]
    assert len(grasps) == len(with_approach) > 0
    for out, g in zip(grasps, with_approach):
        assert out["grasp_pose"]["header"]["frame_id"] == "table"
        p = out["grasp_pose"]["pose"]
        assert [p["position"][k] for k in "xyz"] == g["ee_pose"]["position"]
        assert [p["orientation"][k] for k in "xyzw"] == g["ee_pose"]["orientation"]
        assert out["grasp_posture"]["joint_names"] == list(FINGER_JOINTS)
        assert sum(out["grasp_posture"]["points"][0]["positions"]) == pytest.approx(g["width_m"])
        assert sum(out["pre_grasp_posture"]["points"][0]["positions"]) == pytest.approx(
            g["pre_grasp"]["width_m"]
        )
        approach = out["pre_grasp_approach"]
        assert approach["direction"]["header"]["frame_id"] == "tool0"  # robot.ee_link
        assert approach["direction"]["vector"] == {"x": 0.0, "y": 0.0, "z": 1.0}  # its z: tool_axes [z, y]
        assert approach["desired_distance"] == g["pre_grasp_approach"]["desired_distance"]
        assert out["post_grasp_retreat"]["direction"]["vector"] == {"x": 0.0, "y": 0.0, "z": -1.0}
        assert out["allowed_touch_objects"] == ["box"]
    # MoveIt sorts by quality: the result's rank order, strictly
    quality = [g["grasp_quality"] for g in grasps]
    assert quality[0] == 1.0 and all(a > b > 0 for a, b in zip(quality, quality[1:]))
    assert len({g["id"] for g in grasps}) == len(grasps)  # unique ids


def test_the_yaml_round_trips(doc):
    back = yaml.safe_load(moveit_yaml(doc))
    assert back == {"grasps": moveit_grasps(doc), "poses": moveit_poses(doc)}


def test_command_line_writes_the_moveit_file(tmp_path):
    cfg = write_box_config(tmp_path)
    proc = run_cli("plan", str(cfg), "--json", "r.json", "--moveit", "g.yaml", "--quiet", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    doc = json.loads((tmp_path / "r.json").read_text())
    want = {"grasps": moveit_grasps(doc), "poses": moveit_poses(doc)}
    assert yaml.safe_load((tmp_path / "g.yaml").read_text()) == want
