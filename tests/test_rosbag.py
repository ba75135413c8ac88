"""The ROS 2 bag export (``omplgrasp plan ... --bag DIR``, the ``[ros]`` extra)."""

import json
import sys

import numpy as np
import pytest
from support import BOX_CONFIG, assert_one_line, run_cli, write_box_config

from omplgrasp import export
from omplgrasp.cli import main
from omplgrasp.config import parse_config
from omplgrasp.errors import OutputError
from omplgrasp.export import (
    BAG_TOPIC,
    FINGER_JOINTS,
    GRASP_TYPE,
    POSE_TYPE,
    POSES_TOPIC,
    bag_output,
    moveit_poses,
    write_bag,
)
from omplgrasp.plan import plan

CAMERA = {"frame": "table", "transform": [[0, -0.001, 0.4], [-0.001, 0, 0.1]], "z": 0.2}


@pytest.fixture(scope="module")
def any_reader():
    return pytest.importorskip("rosbags.highlevel").AnyReader


@pytest.fixture(scope="module")
def doc():
    return plan(parse_config({**BOX_CONFIG, "camera": CAMERA})).to_dict()


def read_bag(any_reader, path) -> list:
    """``(topic, type, bag time, message)`` of every message, the types from the bag's own definitions."""
    with any_reader([path]) as reader:
        return [
            (conn.topic, conn.msgtype, t, reader.deserialize(raw, conn.msgtype))
            for conn, t, raw in reader.messages()
        ]


def assert_bag_holds(any_reader, path, doc, target_id="target") -> None:
    """The bag at ``path`` holds the grasps of ``doc`` that have a pre-grasp, in rank order."""
    records = [(i, g) for i, g in enumerate(doc["grasps"]) if g["pre_grasp"] is not None]
    everything = read_bag(any_reader, path)
    messages = [m for m in everything if m[0] == BAG_TOPIC]
    assert len(messages) == len(records) > 0
    for (topic, msgtype, _, msg), (i, g) in zip(messages, records):
        assert (topic, msgtype) == (BAG_TOPIC, GRASP_TYPE)
        assert msg.id == f"grasp_{i}"
        assert msg.grasp_pose.header.frame_id == g["pose"]["frame"] == "table"
        p, o = msg.grasp_pose.pose.position, msg.grasp_pose.pose.orientation
        assert [p.x, p.y, p.z] == g["ee_pose"]["position"]
        assert [o.x, o.y, o.z, o.w] == g["ee_pose"]["orientation"]
        assert 0 < msg.grasp_quality <= 1
        assert list(msg.grasp_posture.joint_names) == list(FINGER_JOINTS)
        assert msg.grasp_posture.points[0].positions.sum() == pytest.approx(g["width_m"])
        assert msg.pre_grasp_posture.points[0].positions.sum() == pytest.approx(g["pre_grasp"]["width_m"])
        approach = msg.pre_grasp_approach
        assert approach.direction.header.frame_id == "tool0"
        v = approach.direction.vector
        assert [v.x, v.y, v.z] == [0.0, 0.0, 1.0]
        assert approach.desired_distance == pytest.approx(g["pre_grasp_approach"]["desired_distance"])
        assert msg.post_grasp_retreat.direction.vector.z == -1.0
        assert list(msg.allowed_touch_objects) == [target_id]
    qualities = [m[3].grasp_quality for m in messages]
    assert all(a > b for a, b in zip(qualities, qualities[1:]))
    # the PoseStamped of each grasp: grasp, pre-grasp, retreat, in turn
    poses = [m for m in everything if m[0] == POSES_TOPIC]
    assert all(m[1] == POSE_TYPE for m in poses)
    want = [r[k] for r in moveit_poses(doc) for k in ("grasp", "pre_grasp", "retreat")]
    assert len(poses) == len(want)
    for (_, _, _, msg), w in zip(poses, want):
        p = msg.pose.position
        assert msg.header.frame_id == w["header"]["frame_id"]
        assert [p.x, p.y, p.z] == [w["pose"]["position"][k] for k in "xyz"]


def test_a_bag_round_trips(any_reader, doc, tmp_path):
    out = write_bag(doc, tmp_path / "grasps", timestamp=1_000_000_000)
    assert out == tmp_path / "grasps" and (out / "metadata.yaml").is_file()
    assert_bag_holds(any_reader, out, doc)
    times = [t for topic, _, t, _ in read_bag(any_reader, out) if topic == BAG_TOPIC]
    assert times == list(range(1_000_000_000, 1_000_000_000 + len(times)))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["grasps"]  # no staging folder left


def test_an_existing_folder_is_refused(doc, tmp_path):
    pytest.importorskip("rosbags")
    (tmp_path / "grasps").mkdir()
    (tmp_path / "grasps" / "keep.txt").write_text("old")
    with pytest.raises(OutputError, match="already exists"):
        write_bag(doc, tmp_path / "grasps")
    assert [p.name for p in (tmp_path / "grasps").iterdir()] == ["keep.txt"]


def test_a_failure_leaves_no_bag(doc, tmp_path, monkeypatch):
    pytest.importorskip("rosbags")

    def broken(*args):
        raise RuntimeError("serialisation failed")

    monkeypatch.setattr(export, "_message", broken)
    with pytest.raises(RuntimeError):
        write_bag(doc, tmp_path / "sub" / "grasps")
    assert list(tmp_path.iterdir()) == []  # neither the bag, its staging folder nor the folder made


def test_a_failing_block_removes_the_bag(doc, tmp_path):
    pytest.importorskip("rosbags")
    with pytest.raises(OutputError):
        with bag_output(doc, tmp_path / "grasps") as out:
            assert (out / "metadata.yaml").is_file()
            raise OutputError("--json: cannot write")
    assert list(tmp_path.iterdir()) == []


def test_command_line_writes_the_bag(any_reader, tmp_path):
    cfg = write_box_config(tmp_path, {"camera": CAMERA})
    proc = run_cli(
        "plan",
        str(cfg),
        "--json",
        "r.json",
        "--bag",
        "bags/grasps",
        "--target-id",
        "box",
        "--quiet",
        cwd=tmp_path,
    )
    assert proc.returncode == 0, proc.stderr
    doc = json.loads((tmp_path / "r.json").read_text())
    assert_bag_holds(any_reader, tmp_path / "bags" / "grasps", doc, target_id="box")

    # a second run refuses the bag before any work and writes nothing
    proc = run_cli("plan", str(cfg), "--json", "r2.json", "--bag", "bags/grasps", "--quiet", cwd=tmp_path)
    assert proc.returncode == 2
    assert_one_line(proc.stderr, "--bag: 'bags/grasps' already exists")
    assert not (tmp_path / "r2.json").exists()


def test_without_rosbags_the_option_says_how_to_install_it(tmp_path, monkeypatch, capsys):
    for name in ("rosbags", "rosbags.rosbag2", "rosbags.typesys"):
        monkeypatch.setitem(sys.modules, name, None)  # import fails as if not installed
    cfg = write_box_config(tmp_path)
    code = main(["plan", str(cfg), "--json", str(tmp_path / "r.json"), "--bag", str(tmp_path / "b")])
    assert code == 2
    assert_one_line(capsys.readouterr().err, "--bag", ["pip install omplgrasp[ros]"])
    assert list(tmp_path.iterdir()) == [cfg]


def test_zero_fields_are_filled(doc):
    """``post_place_retreat`` and the arrays moveit_grasps leaves out get their zero values."""
    pytest.importorskip("rosbags")
    store = export.bag_typestore()
    msg = export._message(store, GRASP_TYPE, export.moveit_grasps(doc)[0])
    retreat = msg.post_place_retreat
    assert retreat.desired_distance == 0 and retreat.direction.header.frame_id == ""
    point = msg.grasp_posture.points[0]
    assert point.velocities.dtype == np.float64 and len(point.velocities) == 0
    assert store.deserialize_cdr(store.serialize_cdr(msg, GRASP_TYPE), GRASP_TYPE).id == msg.id


def test_a_full_disk_is_one_line_and_the_old_outputs_stay(tmp_path, monkeypatch, capsys):
    pytest.importorskip("rosbags")
    import sqlite3

    from rosbags.rosbag2 import Writer

    def full(*args, **kwargs):
        raise sqlite3.OperationalError("database or disk is full")  # what sqlite says on ENOSPC

    monkeypatch.setattr(Writer, "write", full)
    cfg = write_box_config(tmp_path, {"camera": CAMERA})
    (tmp_path / "r.json").write_text("old result")
    code = main(["plan", str(cfg), "--json", str(tmp_path / "r.json"), "--bag", str(tmp_path / "b"), "-q"])
    assert code == 2
    assert_one_line(
        capsys.readouterr().err, "--bag: cannot write", ["database or disk is full", "free some space"]
    )
    assert (tmp_path / "r.json").read_text() == "old result"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["c.yaml", "r.json"]  # no bag, no staging folder


@pytest.mark.parametrize(
    ("outputs", "words"),
    [
        (["--json", "nb/out.json"], "--json: 'nb/out.json' lies inside the bag folder 'nb'"),
        (["--png", "nb/deep/r.png"], "--png: 'nb/deep/r.png' lies inside the bag folder 'nb'"),
        (["--json", "./nb/../nb/x.json"], "--json: './nb/../nb/x.json' lies inside the bag folder"),
        (["--moveit", "nb"], "--bag: 'nb' is also the --moveit output"),
    ],
    ids=["json", "png deeper", "json spelt otherwise", "the bag itself"],
)
def test_outputs_inside_the_bag_are_refused(tmp_path, monkeypatch, capsys, outputs, words):
    pytest.importorskip("rosbags")
    monkeypatch.chdir(tmp_path)
    cfg = write_box_config(tmp_path)
    assert main(["plan", str(cfg), *outputs, "--bag", "nb", "--quiet"]) == 2
    assert_one_line(capsys.readouterr().err, words)
    assert list(tmp_path.iterdir()) == [cfg]


def test_a_bag_under_an_output_is_refused(tmp_path, monkeypatch, capsys):
    pytest.importorskip("rosbags")
    monkeypatch.chdir(tmp_path)
    cfg = write_box_config(tmp_path)
    assert main(["plan", str(cfg), "--json", "r.json", "--bag", "r.json/bag", "--quiet"]) == 2
    assert_one_line(capsys.readouterr().err, "--bag: 'r.json/bag' lies under the --json output 'r.json'")
    assert list(tmp_path.iterdir()) == [cfg]
