"""Reliability: the bad-input matrix through the command line, degenerate scenes.

Every bad input is one line on stderr naming what is wrong, exit code 2, no
traceback and no output file.  Every degenerate scene gives a status and, when
nothing is found, a reason that says why.
"""

from __future__ import annotations

import copy
import json
from pathlib import Path

import cv2
import numpy as np
import pytest
import shapely
from support import BOX_CONFIG, assert_one_line, write_box_config

from omplgrasp.candidates import enumerate_grasps
from omplgrasp.cli import main
from omplgrasp.config import parse_config
from omplgrasp.feasibility import diagnose, narrowest_width
from omplgrasp.plan import plan, verify_path
from omplgrasp.problem import build_problem

BASE = BOX_CONFIG


def config(tmp_path: Path, changes: dict | None = None, name: str = "c.yaml") -> Path:
    return write_box_config(tmp_path, changes, name)


def image(tmp_path: Path, name: str, size=(80, 100), blob: bool = True) -> str:
    img = np.full(size, 200, np.uint8)
    if blob:
        cv2.circle(img, (size[1] // 2, size[0] // 2), 12, 40, -1)
    cv2.imwrite(str(tmp_path / name), img)
    return name


def mask(tmp_path: Path, name: str, shape, box=None) -> str:
    m = np.zeros(shape, np.uint8)
    if box is not None:
        x0, y0, x1, y1 = box
        m[y0:y1, x0:x1] = 255
    cv2.imwrite(str(tmp_path / name), m)
    return name


def masks(tmp_path, target_shape, obstacle_shape=None, box=(50, 50, 70, 70)) -> dict:
    scene = {"polygons": None, "target_mask": mask(tmp_path, "t.png", target_shape, box)}
    if obstacle_shape is not None:
        scene["obstacle_mask"] = mask(tmp_path, "o.png", obstacle_shape, (0, 110, 10, 120))
    return scene


def _config_file(content: bytes):
    """A maker of a config file holding ``content`` as it is."""

    def make(tmp_path):
        path = tmp_path / "c.yaml"
        path.write_bytes(content)
        return path

    return make


def _directory(tmp_path):
    (tmp_path / "c.yaml").mkdir()
    return tmp_path / "c.yaml"


def _empty_image(tmp_path):
    (tmp_path / "empty.png").write_bytes(b"")
    return config(tmp_path, {"scene": {"polygons": None, "image": "empty.png"}})


def _junk(tmp_path) -> str:
    (tmp_path / "junk.png").write_bytes(b"\x89PNG but not really an image at all")
    return "junk.png"


def _garbage_image(tmp_path):
    return config(tmp_path, {"scene": {"polygons": None, "image": _junk(tmp_path)}})


def _zero_width_png(tmp_path):
    # A PNG header that says 0 x 50 (cv2 cannot write one; the bytes are the header's).
    import struct
    import zlib

    ihdr = struct.pack(">IIBBBBB", 0, 50, 8, 0, 0, 0, 0)
    chunk = b"IHDR" + ihdr
    data = b"\x89PNG\r\n\x1a\n" + struct.pack(">I", len(ihdr)) + chunk + struct.pack(">I", zlib.crc32(chunk))
    (tmp_path / "zero.png").write_bytes(data + b"\x00\x00\x00\x00IEND\xaeB`\x82")
    return config(tmp_path, {"scene": {"polygons": None, "image": "zero.png"}})


BAD = {
    # case: (make config path, key the message starts with, words it must contain)
    "missing config": (lambda p: p / "nope.yaml", "config", ["nope.yaml"]),
    "config is a directory": (_directory, "config", ["c.yaml"]),
    "not YAML": (_config_file(b"scene: {polygons: [1, 2\ngripper: x\n"), "config", ["YAML"]),
    "binary config": (_config_file(b"\xff\xfe\x00\x81garbage"), "config", []),
    "top level not a mapping": (_config_file(b"- 1\n- 2\n"), "config", ["mapping"]),
    "unknown key": (lambda p: config(p, {"planer": {}}), "planer", ["did you mean 'planner'"]),
    "unknown nested key": (
        lambda p: config(p, {"gripper": {"finger_lenght": 20}}),
        "gripper.finger_lenght",
        [],
    ),
    "wrong type": (lambda p: config(p, {"gripper": {"finger_length": "long"}}), "gripper.finger_length", []),
    "negative size": (
        lambda p: config(p, {"gripper": {"finger_thickness": -2}}),
        "gripper.finger_thickness",
        [],
    ),
    "zero size": (lambda p: config(p, {"gripper": {"finger_length": 0}}), "gripper.finger_length", []),
    "zero time limit": (lambda p: config(p, {"planner": {"time_limit": 0}}), "planner.time_limit", []),
    "max below min opening": (
        lambda p: config(p, {"gripper": {"min_opening": 30, "max_opening": 20}}),
        "gripper.max_opening",
        ["min_opening"],
    ),
    "start out of bounds": (lambda p: config(p, {"start": [500, 20, 0.0, 40]}), "start", ["outside"]),
    "start off the grid in part": (
        lambda p: config(p, {"start": [3, 20, 0.0, 40]}),
        "start",
        ["off the grid"],
    ),
    "start in collision": (lambda p: config(p, {"start": [60, 60, 0.0, 40]}), "start", ["target"]),
    "start on an obstacle": (
        lambda p: config(
            p,
            {
                "scene": {
                    "polygons": {**BASE["scene"]["polygons"], "obstacles": [[[50, 10], [70, 10], [70, 30]]]}
                },
            },
        ),
        "start",
        ["obstacle"],
    ),
    "start d out of range": (lambda p: config(p, {"start": [60, 20, 0.0, 55]}), "start", ["d = 55"]),
    "unknown planner": (lambda p: config(p, {"planner": {"name": "rrtstr"}}), "planner.name", ["rrtstar"]),
    "unknown planner parameter": (
        lambda p: config(p, {"planner": {"params": {"fine_stepp": 1}}}),
        "planner.params.fine_stepp",
        ["valid"],
    ),
    "unknown OMPL parameter": (
        lambda p: config(p, {"planner": {"name": "rrtconnect", "params": {"rnage": 3}}}),
        "planner.params.rnage",
        [],
    ),
    "empty target polygon": (
        lambda p: config(p, {"scene": {"polygons": {"shape": [120, 120], "target": [[5, 5], [6, 5]]}}}),
        "scene.polygons.target",
        [],
    ),
    "empty target mask": (lambda p: config(p, {"scene": masks(p, (120, 120), box=None)}), "scene", ["empty"]),
    "masks of different shapes": (
        lambda p: config(p, {"scene": masks(p, (120, 120), (100, 120))}),
        "scene.obstacle_mask",
        ["shape"],
    ),
    "missing mask": (
        lambda p: config(p, {"scene": {"polygons": None, "target_mask": "none.png"}}),
        "scene.target_mask",
        ["none.png"],
    ),
    "missing image": (
        lambda p: config(p, {"scene": {"polygons": None, "image": "none.png"}}),
        "scene.image",
        ["none.png"],
    ),
    "image that is not an image": (_garbage_image, "scene.image", ["decode"]),
    "zero-size image file": (_empty_image, "scene.image", ["zero size"]),
    "zero-width image": (_zero_width_png, "scene.image", ["zero size"]),
    "image without objects": (
        lambda p: config(p, {"scene": {"polygons": None, "image": image(p, "blank.png", blob=False)}}),
        "scene",
        ["no object"],
    ),
    "target label matches nothing": (
        lambda p: config(
            p, {"scene": {"polygons": None, "image": image(p, "a.png"), "target": {"label": 9}}}
        ),
        "scene.target",
        ["label"],
    ),
    "target point off the image": (
        lambda p: config(
            p, {"scene": {"polygons": None, "image": image(p, "a.png"), "target": {"point": [900, 5]}}}
        ),
        "scene.target",
        ["outside"],
    ),
    "image over the pixel limit": (
        lambda p: config(p, {"scene": {"polygons": None, "image": image(p, "a.png"), "max_pixels": 5000}}),
        "scene.image",
        ["100x80", "max_pixels"],
    ),
    "bad --set value": (lambda p: config(p), "gripper.max_opening", ["-3"]),
    "mask over the pixel limit": (
        lambda p: config(p, {"scene": {**masks(p, (120, 120), (120, 120)), "max_pixels": 10_000}}),
        "scene.target_mask",
        ["120x120", "max_pixels"],
    ),
    "mask that is not an image": (
        lambda p: config(p, {"scene": {**masks(p, (120, 120)), "target_mask": _junk(p)}}),
        "scene.target_mask",
        ["decode"],
    ),
    # sizes that would exhaust memory or time
    "huge face_points": (
        lambda p: config(p, {"gripper": {"face_points": 28703393142}}),
        "gripper.face_points",
        [],
    ),
    "huge grid": (
        lambda p: config(
            p, {"scene": {"polygons": {**BASE["scene"]["polygons"], "shape": [100000, 100000]}}}
        ),
        "scene.polygons.shape",
        ["max_pixels"],
    ),
    "huge lattice": (lambda p: config(p, {"planner": {"orientations": 10**7}}), "planner.orientations", []),
    "huge random walk": (
        lambda p: config(p, {"planner": {"params": {"random_walk_length": 10**9}}}),
        "planner.params.random_walk_length",
        ["at most"],
    ),
    "tiny rotation step": (
        lambda p: config(p, {"planner": {"params": {"theta_step": 1e-300}}}),
        "planner.params.theta_step",
        ["at least"],
    ),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_input_is_one_line_and_exit_2(tmp_path, capsys, case):
    make, key, words = BAD[case]
    cfg = make(tmp_path)
    out = tmp_path / "out" / "r.json"
    extra = ["--set", "gripper.max_opening=-3"] if case == "bad --set value" else []
    code = main(["plan", str(cfg), "--json", str(out), "--png", str(tmp_path / "out" / "r.png"), *extra])
    err = capsys.readouterr().err
    assert code == 2, err
    assert_one_line(err, key, words)
    assert not (tmp_path / "out").exists() or not any((tmp_path / "out").iterdir())


@pytest.mark.parametrize("ext", [".png", ".jpg", ".tif", ".bmp"])
def test_large_image_is_refused_before_decoding(tmp_path, monkeypatch, capsys, ext):
    """The size comes from the file's header: the decoder is never called."""
    name = image(tmp_path, "big" + ext, size=(300, 400))
    cfg = config(tmp_path, {"scene": {"polygons": None, "image": name, "max_pixels": 100_000}})

    def no_decoding(*args, **kwargs):
        raise AssertionError("the image was decoded")

    monkeypatch.setattr(cv2, "imdecode", no_decoding)
    monkeypatch.setattr(cv2, "imread", no_decoding)
    assert main(["plan", str(cfg), "--json", str(tmp_path / "r.json")]) == 2
    msg = capsys.readouterr().err.strip()
    assert "400x300 pixels" in msg and "scene.max_pixels (100000)" in msg
    assert not (tmp_path / "r.json").exists()


def test_image_at_the_pixel_limit_is_read(tmp_path):
    name = image(tmp_path, "ok.tif", size=(80, 100))
    cfg = parse_config(
        {
            **copy.deepcopy(BASE),
            "scene": {"image": str(tmp_path / name), "max_pixels": 8000},
            "start": [50, 15, 0, 40],
        }
    )
    assert build_problem(cfg).scene.shape == (80, 100)


# -- degenerate scenes ------------------------------------------------------------------------


def run_json(tmp_path: Path, changes: dict, capsys) -> tuple[int, dict]:
    out = tmp_path / "r.json"
    code = main(["plan", str(config(tmp_path, changes)), "--json", str(out), "--quiet"])
    assert capsys.readouterr().err == ""
    doc = json.loads(out.read_text())
    assert code == (0 if doc["status"] == "exact_solution" else 1)
    return code, doc


RING = "POLYGON ((40 40, 80 40, 80 80, 40 80, 40 40), (44 44, 76 44, 76 76, 44 76, 44 44))"  # a closed wall


def test_enclosed_target_is_infeasible_and_says_unreachable(tmp_path, capsys):
    target = [[55, 55], [65, 55], [65, 65], [55, 65]]
    code, doc = run_json(
        tmp_path,
        {"scene": {"polygons": {"shape": [120, 120], "target": target, "obstacles": [RING]}}},
        capsys,
    )
    assert code == 1 and doc["status"] == "infeasible" and doc["grasps"] == [] and doc["path"] == []
    assert doc["reason"].startswith("unreachable: the target is enclosed by obstacles")
    assert doc["reason_code"] == "unreachable"


def test_enclosed_start_is_infeasible_and_says_so(tmp_path, capsys):
    box = "POLYGON ((1 1, 119 1, 119 39, 1 39, 1 1), (4 4, 116 4, 116 36, 4 36, 4 4))"
    code, doc = run_json(
        tmp_path, {"scene": {"polygons": {**BASE["scene"]["polygons"], "obstacles": [box]}}}, capsys
    )
    assert code == 1 and doc["status"] == "infeasible"
    assert doc["reason"].startswith("unreachable: the start is enclosed by obstacles")
    assert "move the start" in doc["reason"]


def test_no_free_space_around_the_start(tmp_path, capsys):
    """The gripper in a pocket of its own shape: not a cell to move to."""
    pocket = shapely.box(30, 0, 90, 36).difference(shapely.box(35.5, 5.5, 84.5, 30.5))
    code, doc = run_json(
        tmp_path, {"scene": {"polygons": {**BASE["scene"]["polygons"], "obstacles": [pocket.wkt]}}}, capsys
    )
    assert code == 1 and doc["status"] == "infeasible"
    assert "start is enclosed" in doc["reason"]


@pytest.mark.parametrize(
    "target",
    [
        "POLYGON ((35 35, 95 35, 95 95, 35 95, 35 35))",  # a square, corners and all
        "POLYGON ((60 25, 95 60, 60 95, 25 60, 60 25))",  # a diamond
        shapely.Point(60, 60).buffer(30).wkt,  # a disc
    ],
    ids=["square", "diamond", "disc"],
)
def test_target_wider_than_the_opening_is_exhausted_and_says_so(tmp_path, capsys, target):
    shape = {"polygons": {"shape": [140, 140], "target": target}}
    code, doc = run_json(tmp_path, {"scene": shape, "start": [70, 20, 0.0, 40]}, capsys)
    assert code == 1 and doc["status"] == "exhausted"
    assert doc["reason"].startswith("too wide: the target is wider than gripper.max_opening (40 cells)")


def test_wide_target_with_a_narrow_part_is_not_called_too_wide():
    """A T: wider than the opening in every direction, but its stem can be grasped."""
    tee = [[10, 20], [110, 20], [110, 60], [75, 60], [75, 110], [45, 110], [45, 60], [10, 60]]
    cfg = parse_config(
        {
            **copy.deepcopy(BASE),
            "scene": {"polygons": {"shape": [140, 120], "target": tee}},
            "start": [60, 124, 3.14, 40],
        }
    )
    problem = build_problem(cfg)
    assert narrowest_width(problem.scene.target) > 40
    assert enumerate_grasps(problem.checker, problem.fields.focus)
    assert diagnose(problem) is None
    res = plan(cfg)
    assert res.solved and verify_path(problem, res.path) == -1


def test_narrowest_width_of_simple_shapes():
    grid = np.zeros((60, 60), bool)
    grid[10:20, 5:45] = True  # 10 rows x 40 columns
    assert narrowest_width(grid) == pytest.approx(10.0)
    one = np.zeros((5, 5), bool)
    one[2, 2] = True
    assert narrowest_width(one) == 1.0


def _plan(changes: dict):
    raw = copy.deepcopy(BASE)
    raw.update(changes)
    cfg = parse_config(raw)
    return build_problem(cfg), plan(cfg)


def _assert_valid(problem, res):
    assert res.solved, (res.status, res.reason)
    h, w = problem.scene.shape
    for g in res.grasps:
        assert problem.checker.check(g.q).stable and problem.collider.is_free(g.q)
        # the grid is its cell centres: a polygon may reach past the outer ones, never past the next
        for poly in (*g.fingers, g.palm):
            pts = np.asarray(poly)
            assert (pts > -1).all() and (pts[:, 0] < w).all() and (pts[:, 1] < h).all()
    assert verify_path(problem, res.path) == -1


def test_target_touching_the_image_border():
    problem, res = _plan(
        {"scene": {"polygons": {"shape": [120, 120], "target": [[0, 40], [14, 40], [14, 70], [0, 70]]}}}
    )
    assert problem.scene.target[:, 0].any()
    _assert_valid(problem, res)


def test_target_filling_the_border_row_cannot_be_grasped_across_it():
    """A bar along the whole top row: fingers cannot reach round it; grasped from below only if it fits."""
    problem, res = _plan(
        {
            "scene": {"polygons": {"shape": [120, 120], "target": [[-1, -1], [121, -1], [121, 6], [-1, 6]]}},
            "start": [60, 60, 0.0, 40],
        }
    )
    assert res.status in ("infeasible", "exhausted", "timeout") and not res.grasps and res.reason


def test_one_cell_target():
    problem, res = _plan(
        {
            "scene": {
                "polygons": {
                    "shape": [120, 120],
                    "target": [[59.6, 59.6], [60.4, 59.6], [60.4, 60.4], [59.6, 60.4]],
                }
            }
        }
    )
    assert problem.scene.target_area == 1
    _assert_valid(problem, res)
    assert all(g.q[3] <= 2.0 for g in res.grasps)


def test_focus_on_a_thin_part():
    """A hammer: a wide head and a thin handle, the focus on the handle's end."""
    head = shapely.box(60, 40, 140, 85)  # 45 tall, 80 wide: too wide for the gripper
    handle = shapely.box(94, 85, 106, 150)  # 12 wide
    hammer = head.union(handle)
    problem, res = _plan(
        {
            "scene": {"polygons": {"shape": [170, 200], "target": hammer.wkt}, "focus": [[100, 140]]},
            "start": [100, 20, 0.0, 40],
            "planner": {"name": "potential_bfs", "time_limit": 10.0, "seed": 1, "params": {"max_grasps": 3}},
        }
    )
    _assert_valid(problem, res)
    assert res.scene["focus_points"] == [[100.0, 140.0]]
    best = res.grasps[0]
    assert best.focus_distance <= 20
    assert 90 <= best.q[0] <= 110 and best.q[1] >= 90  # on the handle


def test_lattice_size_counts_the_poses_without_making_them():
    from omplgrasp.candidates import lattice, lattice_size

    problem = build_problem(parse_config(copy.deepcopy(BASE)))
    for orientations, openings in ((36, 3), (8, 1), (5, 4)):
        kw = dict(orientations=orientations, spacing=1.0, openings=openings)
        assert lattice_size(problem.checker, **kw) == len(lattice(problem.checker, **kw))


def test_solidity_tells_convex_targets_from_others():
    from omplgrasp.feasibility import MIN_SOLIDITY, solidity

    disc = build_problem(parse_config(copy.deepcopy(BASE))).scene.target
    tee = np.zeros((60, 60), bool)
    tee[5:15, 5:55] = True
    tee[15:50, 25:35] = True
    assert solidity(disc) >= MIN_SOLIDITY > solidity(tee)


_COMPILES_NOTHING = """
import copy, importlib, json, sys
import numba.core.registry
sys.path.insert(0, {tests!r})
from test_reliability import BASE
from omplgrasp.config import parse_config
from omplgrasp.plan import plan
from omplgrasp.warmup import warmup


def signatures():
    out = {{}}
    for name in ("raster", "fields", "grasp", "planners.lattice", "collision", "potential", "candidates",
                 "motion", "planners.keyset", "contact", "navcells", "navwave", "navspace", "navigation"):
        for attr, obj in vars(importlib.import_module("omplgrasp." + name)).items():
            if isinstance(obj, numba.core.registry.CPUDispatcher):
                out[name + "." + attr] = len(obj.signatures)
    return out


warmup()
before = signatures()
wide = {{"polygons": {{"shape": [140, 140], "target": "POLYGON ((35 35, 95 35, 95 95, 35 95, 35 35))"}}}}
for changes in ({{}}, {{"scene": wide, "start": [70, 20, 0.0, 40]}}, {{"planner": {{"name": "rrtconnect"}}}}):
    raw = copy.deepcopy(BASE)
    raw.update(changes)
    plan(parse_config(raw))
after = signatures()
print(json.dumps({{"before": before, "new": {{k: v for k, v in after.items() if v != before[k]}}}}))
"""


def test_planning_after_warmup_compiles_nothing():
    """Every kernel on the clock is compiled by warmup(), before the clock starts
    (a kernel first compiled inside plan() eats the time limit on a new machine).
    In a fresh process: in this one, earlier tests have compiled everything."""
    import subprocess
    import sys

    code = _COMPILES_NOTHING.format(tests=str(Path(__file__).parent))
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    doc = json.loads(proc.stdout.strip().splitlines()[-1])
    assert sum(doc["before"].values()) >= 10  # the kernels called from Python (the rest are inlined)
    assert doc["new"] == {}


def test_graspable_contour_leaves_out_the_parts_only_pinched():
    """The wrench: its curved head offers only fingertip pinches, so the border
    field attracts to the rest of the contour; a convex target keeps it all."""
    from omplgrasp.config import load_config
    from omplgrasp.fields import border_cells
    from omplgrasp.model import graspable_contour

    repo = Path(__file__).resolve().parents[1]
    problem = build_problem(load_config(repo / "configs" / "paper_fig4_fine.yaml"))
    border = border_cells(problem.scene.target)
    kept = graspable_contour(problem.checker, problem.fields.focus) & border
    assert 0.1 * border.sum() < kept.sum() < 0.9 * border.sum()
    box = build_problem(parse_config(copy.deepcopy(BASE)))
    assert graspable_contour(box.checker, box.fields.focus).all()
