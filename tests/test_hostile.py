"""Hostile input is refused: YAML bombs, deep nesting, huge files, numbers out
of range, OMPL parameters out of range, images whose size cannot be read first.

Every case, through the command line, is exit code 2 and one line on stderr
naming the key, no traceback and no output file; through the library a typed
error (a ``ValueError``).  The cases call the command line's ``main`` in this
process, each under an alarm (:func:`within`: a loader that expanded a bomb
would take minutes); one case of ``plan`` and one of ``render`` run in a real
process, for the process's own exit code and stderr.
"""

from __future__ import annotations

import copy
import json
import math
import os
import re
import signal
import subprocess
import sys
import warnings
from contextlib import contextmanager
from pathlib import Path

import cv2
import numpy as np
import pytest
import yaml
from support import BOX_CONFIG, SMALL_GRIPPER, assert_one_line, write_box_config

from omplgrasp import config as config_module
from omplgrasp.cli import main
from omplgrasp.config import MAX_CONFIG_BYTES, YamlRefused, load_config, parse_config, safe_load
from omplgrasp.errors import ConfigError, PlanningError, SceneError
from omplgrasp.scene import Scene, read_image

BASE = BOX_CONFIG


def write_config(tmp_path: Path, changes: dict | None = None, prefix: str = "") -> Path:
    return write_box_config(tmp_path, changes, prefix=prefix)


class TooLong(Exception):
    """An in-process case ran past its alarm."""


@contextmanager
def within(seconds: float = 60.0):
    """Fail (:class:`TooLong`) a block still running after ``seconds``: the bound a
    fresh process's timeout gave, for a case run in this process."""

    def ring(signum, frame):
        raise TooLong(f"still running after {seconds} s")

    old = signal.signal(signal.SIGALRM, ring)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)


def run_cli(tmp_path: Path, cfg: Path, capsys, extra=()) -> str:
    """``omplgrasp plan`` in this process: exit 2, no output written; the stderr text
    (``capsys``, or ``capfd`` for what C libraries write on file descriptor 2)."""
    out = tmp_path / "out"
    with within():
        code = main(["plan", str(cfg), "--json", str(out / "r.json"), "--png", str(out / "r.png"), *extra])
    err = capsys.readouterr().err
    assert code == 2, err
    assert not out.exists() or not any(out.iterdir())
    return err


# -- hostile YAML, in a fresh process --------------------------------------------------------

LOL = "[lol, lol, lol, lol, lol, lol, lol, lol, lol]"


def laughs(levels: int = 9) -> list[str]:
    """The anchors of a "billion laughs": ``&l1`` is 9 strings, each ``&lN`` 9 aliases of ``&l(N-1)``."""
    out = [f"&l1 {LOL}"]
    for i in range(2, levels + 1):
        out.append(f"&l{i} [" + ", ".join([f"*l{i - 1}"] * 9) + "]")
    return out


def bomb_file(where: str):
    """A config whose ``where`` (a dotted key) is the last alias of a billion laughs (9**9 strings)."""

    def make(tmp_path):
        defs = "".join(f"- {a}\n" for a in laughs())
        raw = copy.deepcopy(BASE)
        node = raw
        *parents, last = where.split(".")
        for part in parents:
            node = node.setdefault(part, {})
        node[last] = "BOMB"
        if where.startswith("planner.params"):
            raw["planner"]["name"] = "rrtconnect"  # whose check shows the value
        text = "laughs:\n" + defs + yaml.safe_dump(raw, sort_keys=False).replace("BOMB", "*l9")
        assert len(text) < 1500
        path = tmp_path / "c.yaml"
        path.write_text(text, encoding="utf-8")
        return path, []

    return make


def set_bomb(tmp_path):
    """A ``--set`` value that is a billion laughs in flow style."""
    return write_config(tmp_path), ["--set", "start=[" + ", ".join(laughs()) + "]"]


def recursive_alias(tmp_path):
    return write_config(tmp_path, prefix="loop: &loop [1, *loop]\n"), []


def deep_block(tmp_path):
    """3000 nested block sequences (today: RecursionError)."""
    path = write_config(tmp_path, {"start": None})
    path.write_text(path.read_text() + "start:\n" + "- " * 3000 + "1\n", encoding="utf-8")
    return path, []


def deep_lines(tmp_path):
    """3000 nested lines, each one indented one more."""
    path = write_config(tmp_path, {"start": None})
    lines = "".join(" " * i + "-\n" for i in range(1, 3001))
    path.write_text(path.read_text() + "start:\n" + lines, encoding="utf-8")
    return path, []


def deep_set(tmp_path):
    return write_config(tmp_path), ["--set", "planner.params=" + "[" * 3000 + "]" * 3000]


def huge_file(tmp_path):
    """50 MB (sparse: the size is checked before anything is read)."""
    path = write_config(tmp_path)
    with open(path, "r+b") as f:
        f.truncate(50_000_000)
    return path, []


HOSTILE_YAML = {
    # case: (make (config, extra arguments), key the message starts with, words it must contain)
    "bomb in start": (bomb_file("start"), "config", ["aliases expand", "line"]),
    "bomb in scene.target": (bomb_file("scene.target"), "config", ["aliases expand"]),
    "bomb in gripper.finger_polygon": (bomb_file("gripper.finger_polygon"), "config", ["aliases expand"]),
    "bomb in planner.params": (bomb_file("planner.params.range"), "config", ["aliases expand"]),
    "bomb in a --set value": (set_bomb, "--set start", ["aliases expand"]),
    "recursive alias": (recursive_alias, "config", ["recursive"]),
    "3000 nested sequences": (deep_block, "config", ["deeper than 100"]),
    "3000 nested lines": (deep_lines, "config", ["deeper than 100"]),
    "3000 nested brackets in --set": (deep_set, "--set planner.params", ["nest"]),  # libyaml: 1000
    "50 MB file": (huge_file, "config", ["50000000 bytes", str(MAX_CONFIG_BYTES)]),
}


@pytest.mark.parametrize("case", sorted(HOSTILE_YAML))
def test_hostile_yaml_is_refused_at_once(tmp_path, capsys, case):
    make, key, words = HOSTILE_YAML[case]
    cfg, extra = make(tmp_path)
    assert_one_line(run_cli(tmp_path, cfg, capsys, extra), key, words)


def test_a_bomb_in_a_real_process_is_exit_code_2_and_one_line(tmp_path):
    """The process itself (``python -m omplgrasp``, its console entry): exit code 2,
    the one line on its stderr and no traceback, nothing written."""
    cfg, extra = bomb_file("start")(tmp_path)
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "omplgrasp", "plan", str(cfg), "--json", str(out / "r.json"), *extra]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2, proc.stderr[-2000:]
    assert_one_line(proc.stderr, "config", ["aliases expand", "line"])
    assert proc.stdout == "" and not out.exists()


def test_the_bombs_are_refused_by_the_loader_in_the_library():
    for text in ("a: [" + ", ".join(laughs()) + "]", "a: &a [*a]", "- " * 500 + "1"):
        with pytest.raises(YamlRefused):
            safe_load(text)
    with pytest.raises(ConfigError, match=r"^--set start: .* is refused: aliases expand"):
        config_module.apply_override({}, "start=[" + ", ".join(laughs()) + "]")


def test_aliases_within_the_budget_still_work(tmp_path):
    path = write_config(tmp_path)
    path.write_text(path.read_text() + "fields: {alpha: &w 2.0, beta: *w}\n", encoding="utf-8")
    assert load_config(path).fields.beta == 2.0
    assert safe_load("a: &a [1, 2]\nb: [*a, *a]\nc: {<<: {x: 1}, y: 2}") == {
        "a": [1, 2],
        "b": [[1, 2], [1, 2]],
        "c": {"x": 1, "y": 2},
    }


def test_too_many_values_are_refused(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(config_module, "MAX_YAML_NODES", 1000)
    cfg = write_config(tmp_path, {"scene": {"exclude_contour": [[0, 0, 1, i] for i in range(300)]}})
    assert_one_line(run_cli(tmp_path, cfg, capsys), "config", ["more than 1000 values"])


@pytest.mark.parametrize(
    ("text", "words"),
    [
        ("start: [" + "9" * 5000 + ", 20, 0, 40]\n", ["cannot read the value", "digits"]),
        ("planner: {seed: 2001-13-45}\n", ["cannot read the value '2001-13-45'"]),
    ],
    ids=["5000-digit integer", "13th month"],
)
def test_values_yaml_cannot_build_are_one_line(tmp_path, capsys, text, words):
    cfg = tmp_path / "c.yaml"
    base = {k: v for k, v in BASE.items() if not text.startswith(k + ":")}  # no key given twice
    cfg.write_text(yaml.safe_dump(base) + text, encoding="utf-8")
    assert_one_line(run_cli(tmp_path, cfg, capsys), "config", words)


# -- numbers -------------------------------------------------------------------------------------


def _image(tmp_path: Path) -> str:
    img = np.full((80, 100), 200, np.uint8)
    cv2.circle(img, (50, 45), 12, 40, -1)
    cv2.imwrite(str(tmp_path / "a.png"), img)
    return "a.png"


NAN, INF = math.nan, math.inf
POLY = BASE["scene"]["polygons"]
SQUARE = [[50, 50], [70, 50], [70, 70], [50, 70]]

NUMBERS = {
    # case: (changes, key the message starts with, words it must contain)
    "target point NaN": (
        lambda p: {"scene": {"polygons": None, "image": _image(p), "target": {"point": [NAN, 5]}}},
        "scene.target.point",
        ["nan"],
    ),
    "target label 10**400": (
        lambda p: {"scene": {"polygons": None, "image": _image(p), "target": {"label": 10**400}}},
        "scene.target.label",
        [],
    ),
    "focus NaN": ({"scene": {"focus": [[NAN, 60]]}}, "scene.focus", ["nan"]),
    "focus inf": ({"scene": {"focus": [[60, INF]]}}, "scene.focus", ["inf"]),
    "exclude_contour NaN": (
        {"scene": {"exclude_contour": [[NAN, 0, 10, 10]]}},
        "scene.exclude_contour[0]",
        [],
    ),
    "exclude_contour inf": (
        {"scene": {"exclude_contour": [[0, 0, INF, 10]]}},
        "scene.exclude_contour[0]",
        [],
    ),
    "exclude_contour 1e300": (
        {"scene": {"exclude_contour": [[0, 0, 1e300, 10]]}},
        "scene.exclude_contour[0]",
        ["1e+06"],
    ),
    "resolution NaN": ({"scene": {"resolution_m": NAN}}, "scene.resolution_m", []),
    "resolution denormal": ({"scene": {"resolution_m": 1e-320}}, "scene.resolution_m", ["1e-09 .. 1000"]),
    "start NaN": ({"start": [NAN, 20, 0.0, 40]}, "start", []),
    "start inf": ({"start": [60, INF, 0.0, 40]}, "start", []),
    "start 10**400": ({"start": [10**400, 20, 0.0, 40]}, "start", ["~1e400"]),
    "start theta 1e300": ({"start": [60, 20, 1e300, 40]}, "start", ["theta"]),
    "finger_length NaN": ({"gripper": {"finger_length": NAN}}, "gripper.finger_length", ["finite"]),
    "finger_length inf": ({"gripper": {"finger_length": INF}}, "gripper.finger_length", ["finite"]),
    "finger_length 10**400": ({"gripper": {"finger_length": 10**400}}, "gripper.finger_length", ["at most"]),
    "finger_length 1e300": ({"gripper": {"finger_length": 1e300}}, "gripper.finger_length", ["at most"]),
    "finger_thickness inf": ({"gripper": {"finger_thickness": INF}}, "gripper.finger_thickness", []),
    "palm_thickness 10**400": ({"gripper": {"palm_thickness": 10**400}}, "gripper.palm_thickness", []),
    "min_opening inf": ({"gripper": {"min_opening": INF}}, "gripper.min_opening", []),
    "max_opening NaN": ({"gripper": {"max_opening": NAN}}, "gripper.max_opening", []),
    "max_opening 1e300": ({"gripper": {"max_opening": 1e300}}, "gripper.max_opening", ["at most"]),
    "min_overlap NaN": ({"gripper": {"min_overlap": NAN}}, "gripper.min_overlap", []),
    "face_points 10**400": ({"gripper": {"face_points": 10**400}}, "gripper.face_points", ["2 .. 1000"]),
    "finger_polygon NaN": (
        {"gripper": {"finger_polygon": [[0, -10], [4, -10], [4, NAN], [0, 10]]}},
        "gripper.finger_polygon[2]",
        [],
    ),
    "alpha NaN": ({"fields": {"alpha": NAN}}, "fields.alpha", []),
    "beta inf": ({"fields": {"beta": INF}}, "fields.beta", []),
    "alpha 1e308": ({"fields": {"alpha": 1e308}}, "fields.alpha", ["1e+06"]),
    "time_limit 1e10": ({"planner": {"time_limit": 1e10}}, "planner.time_limit", ["at most 1e+06"]),
    "time_limit inf": ({"planner": {"time_limit": INF}}, "planner.time_limit", []),
    "time_limit NaN": ({"planner": {"time_limit": NAN}}, "planner.time_limit", []),
    "time_limit 10**400": ({"planner": {"time_limit": 10**400}}, "planner.time_limit", ["at most"]),
    "seed 1e308": ({"planner": {"seed": 1e308}}, "planner.seed", ["2147483647"]),
    "seed 2**64": ({"planner": {"seed": 2**64}}, "planner.seed", ["2147483647"]),
    "seed 2**31": ({"planner": {"seed": 2**31}}, "planner.seed", ["2147483647"]),
    "seed negative": ({"planner": {"seed": -1}}, "planner.seed", []),
    "max_pixels 10**400": ({"scene": {"max_pixels": 10**400}}, "scene.max_pixels", ["1073741824"]),
    "orientations 10**400": ({"planner": {"orientations": 10**400}}, "planner.orientations", []),
    "segmentation kernel 10**9": (
        lambda p: {"scene": {"polygons": None, "image": _image(p), "segmentation": {"kernel": 10**9}}},
        "scene.segmentation.kernel",
        ["1000"],
    ),
    "segmentation threshold NaN": (
        lambda p: {"scene": {"polygons": None, "image": _image(p), "segmentation": {"threshold": NAN}}},
        "scene.segmentation.threshold",
        [],
    ),
    "WKT with NaN": (
        {"scene": {"polygons": {**POLY, "target": "POLYGON ((50 50, 70 50, 70 70, nan 70, 50 50))"}}},
        "scene.polygons.target",
        ["nan"],
    ),
    "WKT with inf": (
        {"scene": {"polygons": {**POLY, "target": "POLYGON ((50 50, 70 50, 70 70, inf 70, 50 50))"}}},
        "scene.polygons.target",
        ["inf"],
    ),
    "polygon with NaN": (
        {"scene": {"polygons": {**POLY, "target": [[50, 50], [70, 50], [70, 70], [NAN, 70]]}}},
        "scene.polygons.target",
        ["nan"],
    ),
    "obstacle with NaN": (
        {"scene": {"polygons": {**POLY, "obstacles": [SQUARE, [[1, 1], [5, 1], [NAN, 5]]]}}},
        "scene.polygons.obstacles[1]",
        ["nan"],
    ),
    "polygon far away": (
        {"scene": {"polygons": {**POLY, "obstacles": [[[1, 1], [5, 1], [1e300, 5]]]}}},
        "scene.polygons.obstacles[0]",
        ["1e+06"],
    ),
}


@pytest.mark.parametrize("case", sorted(NUMBERS))
def test_numbers_out_of_range_are_one_line(tmp_path, capsys, case):
    changes, key, words = NUMBERS[case]
    changes = changes(tmp_path) if callable(changes) else changes
    cfg = write_config(tmp_path, changes)
    assert_one_line(run_cli(tmp_path, cfg, capsys), key, words)


def test_numbers_in_metres_are_checked_after_the_conversion():
    raw = {**copy.deepcopy(BASE), "units": "m", "scene": {**BASE["scene"], "resolution_m": 1e-9}}
    raw["gripper"] = {**SMALL_GRIPPER, "finger_length": 0.01}  # 1e7 cells
    with pytest.raises(ConfigError, match=r"gripper.finger_length: 0.01 must be > 0 and at most 0.001 m"):
        parse_config(raw)


def test_bad_set_values_are_one_line(tmp_path, capsys):
    cfg = write_config(tmp_path)
    err = run_cli(tmp_path, cfg, capsys, ["--set", "planner.time_limit=1e10"])
    assert_one_line(err, "planner.time_limit", ["at most"])
    err = run_cli(tmp_path, cfg, capsys, ["--set", "start=[.nan, 20, 0, 40]"])
    assert_one_line(err, "start")


def test_library_number_errors_are_typed():
    raw = copy.deepcopy(BASE)
    raw["start"] = [10**400, 20, 0.0, 40]
    with pytest.raises(ConfigError) as info:
        parse_config(raw)
    assert isinstance(info.value, ValueError) and info.value.problems[0].startswith("start:")
    target = np.zeros((60, 60), bool)
    target[20:40, 20:40] = True
    for focus in ([[NAN, 30]], [[30, INF]]):
        with pytest.raises(SceneError, match="^scene.focus"):
            Scene.from_masks(target, focus=focus)
    with pytest.raises(SceneError, match=r"^scene.exclude_contour\[0\]"):
        Scene.from_masks(target, exclude_contour=[[NAN, 0, 5, 5]])
    with pytest.raises(SceneError, match="^scene.polygons.target"):
        Scene.from_polygons("POLYGON ((5 5, 50 5, 50 50, nan 50, 5 5))", shape=(60, 60))


def test_many_problems_are_counted_not_all_listed():
    raw = copy.deepcopy(BASE)
    raw["scene"] = {**raw["scene"], "exclude_contour": [[NAN, 0, 1, 1]] * 500}
    with pytest.raises(ConfigError) as info:
        parse_config(raw)
    assert len(info.value.problems) == 500
    assert str(info.value).endswith("; and 480 more problems")


# -- planner parameters ---------------------------------------------------------------------


def _planner(name, params):
    return {"planner": {"name": name, "time_limit": 2.0, "params": params}}


PARAMS = {
    # case: (planner, params, key the message starts with, words it must contain)
    "range NaN": ("rrtconnect", {"range": NAN}, "planner.params.range", ["> 0"]),
    "range negative": ("rrtconnect", {"range": -5}, "planner.params.range", ["> 0"]),
    "range zero": ("rrt", {"range": 0}, "planner.params.range", ["> 0"]),
    "goal_bias 7": ("rrt", {"goal_bias": 7}, "planner.params.goal_bias", ["[0, 1]"]),
    "goal_bias true": ("rrtstar", {"goal_bias": True}, "planner.params.goal_bias", ["[0, 1]"]),
    "rewire_factor 0": ("rrtstar", {"rewire_factor": 0}, "planner.params.rewire_factor", ["(0, 1000]"]),
    "rewire_factor 1e300": ("bitstar", {"rewire_factor": 1e300}, "planner.params.rewire_factor", []),
    "border_fraction 5": ("kpiece1", {"border_fraction": 5.0}, "planner.params.border_fraction", ["(0, 1]"]),
    "prune_threshold_fraction 5": (
        "bitstar",
        {"prune_threshold_fraction": 5.0},
        "planner.params.prune_threshold_fraction",
        [],
    ),
    "radius_multiplier negative": (
        "fmt",
        {"radius_multiplier": -1.0},
        "planner.params.radius_multiplier",
        [],
    ),
    "num_samples 0": ("fmt", {"num_samples": 0}, "planner.params.num_samples", ["[1, 1000000]"]),
    "num_samples 2**40": ("fmt", {"num_samples": 2**40}, "planner.params.num_samples", []),
    "samples_per_batch 2.5": ("bitstar", {"samples_per_batch": 2.5}, "planner.params.samples_per_batch", []),
    "batch_size 10**400": ("rrtstar", {"batch_size": 10**400}, "planner.params.batch_size", []),
    "intermediate_states 1": ("rrt", {"intermediate_states": 1}, "planner.params.intermediate_states", []),
    "params a list": ("rrtconnect", [["range", 3]], "planner.params", ["mapping"]),
    "bfs max_grasps 0": ("potential_bfs", {"max_grasps": 0}, "planner.params.max_grasps", ["at least 1"]),
    "bfs stall 10**400": (
        "potential_bfs",
        {"stall_expansions": 10**400},
        "planner.params.stall_expansions",
        [],
    ),
    "bfs coarse_step 1e300": ("potential_bfs", {"coarse_step": 1e300}, "planner.params.coarse_step", []),
    "bfs alpha 1e308": ("potential_bfs", {"alpha": 1e308}, "planner.params.alpha", ["at most"]),
    "bfs seed 10**400": ("potential_bfs", {"seed": 10**400}, "planner.params.seed", ["~1e400"]),
}


@pytest.mark.parametrize("case", sorted(PARAMS))
def test_planner_parameters_out_of_range_are_one_line(tmp_path, capsys, case):
    name, params, key, words = PARAMS[case]
    cfg = write_config(tmp_path, _planner(name, params))
    assert_one_line(run_cli(tmp_path, cfg, capsys), key, words)


@pytest.fixture(scope="module")
def si():
    from omplgrasp.problem import build_problem

    return build_problem(parse_config(copy.deepcopy(BASE))).si


@pytest.mark.parametrize("name", ["potential_bfs", "rrtconnect", "bitstar"])
@pytest.mark.parametrize("params", [[("range", 3.0)], ["range"], "range=3", 5])
def test_make_planner_wants_a_mapping(si, name, params):
    from omplgrasp.planners import make_pipeline, make_planner

    with pytest.raises(PlanningError, match="^planner.params: .* must be a mapping"):
        make_planner(name, si, params=params)
    with pytest.raises(PlanningError, match="^planner.params: "):
        make_pipeline(name, si, params)


def test_make_planner_refuses_values_ompl_would_take(si):
    from omplgrasp.planners import make_planner

    for name, params in [(n, p) for n, p, _, _ in PARAMS.values() if isinstance(p, dict)]:
        with pytest.raises(PlanningError, match=r"^planner\.params\."):
            make_planner(name, si, params)
    planner = make_planner("rrtstar", si, {"range": 5, "goal_bias": 0.1, "rewire_factor": 1.1})
    assert planner.getRange() == 5.0 and planner.getGoalBias() == pytest.approx(0.1)


# -- images -----------------------------------------------------------------------------------


def _hdr(tmp_path: Path) -> str:
    """A Radiance HDR header that says 40000 x 40000 (3.5 GB decoded), and no pixels."""
    (tmp_path / "big.hdr").write_bytes(
        b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y 40000 +X 40000\n" + b"\x00" * 64
    )
    return "big.hdr"


def _opencv_only(ext: str):
    def make(tmp_path: Path) -> str:
        img = np.full((30, 40, 3), 0.5, np.float32)
        if ext == ".pam":
            img = (img * 255).astype(np.uint8)
        assert cv2.imwrite(str(tmp_path / ("small" + ext)), img)
        return "small" + ext

    return make


@pytest.mark.parametrize(
    "make",
    [_hdr, _opencv_only(".hdr"), _opencv_only(".pfm"), _opencv_only(".pam")],
    ids=["huge hdr", "small hdr", "pfm", "pam"],
)
@pytest.mark.parametrize("key", ["image", "target_mask"])
def test_images_whose_size_cannot_be_read_first_are_refused(tmp_path, monkeypatch, capsys, make, key):
    name = make(tmp_path)

    def no_decoding(*args, **kwargs):
        raise AssertionError("the image was decoded")

    monkeypatch.setattr(cv2, "imdecode", no_decoding)
    monkeypatch.setattr(cv2, "imread", no_decoding)
    cfg = write_config(tmp_path, {"scene": {"polygons": None, key: name}})
    assert_one_line(run_cli(tmp_path, cfg, capsys), f"scene.{key}", [name, "PNG", "TIFF"])
    with pytest.raises(SceneError):
        read_image(tmp_path / name)


def _rgba(tmp_path: Path, colour: int, second: bool) -> str:
    """A disc (and a smaller one) of the colour of the background: only alpha tells them apart."""
    img = np.zeros((80, 100, 4), np.uint8)
    img[:, :, :3] = colour
    cv2.circle(img, (50, 45), 12, (colour, colour, colour, 255), -1)
    if second:
        cv2.circle(img, (88, 70), 5, (colour, colour, colour, 255), -1)
    cv2.imwrite(str(tmp_path / "rgba.png"), img)
    return "rgba.png"


@pytest.mark.parametrize("colour", [0, 30, 230, 255])
@pytest.mark.parametrize("key", ["image", "target_mask"])
def test_rgba_objects_told_apart_by_alpha_are_planned(tmp_path, capsys, colour, key):
    name = _rgba(tmp_path, colour, second=key == "image")  # the second disc is an obstacle
    scene = {"polygons": None, key: name}
    if key == "image":
        scene["segmentation"] = {"min_area": 5}
    cfg = write_config(tmp_path, {"scene": scene, "start": [50, 15, 0.0, 40]})
    out = tmp_path / "r.json"
    code = main(["plan", str(cfg), "--json", str(out), "--quiet"])
    assert capsys.readouterr().err == ""
    doc = json.loads(out.read_text())
    assert code == 0 and doc["status"] == "exact_solution", doc.get("reason")
    assert doc["scene"]["focus_points"] == [[50.0, 45.0]] and doc["scene"]["target_area_px"] == 441


def test_rgba_image_keeps_its_colours_where_alpha_is_uniform():
    from omplgrasp.scene import to_gray8

    img = np.zeros((20, 20, 4), np.uint8)
    img[:, :, 3] = 255
    img[5:10, 5:10, :3] = 200
    gray = to_gray8(img)
    assert gray[7, 7] == 200 and gray[0, 0] == 0
    labels = Scene.from_image(img, min_area=1, kernel=0).labels
    assert labels[7, 7] == 1 and labels[0, 0] == 0


# -- duplicate keys, decoder noise, the cause of a bad path or polygon ---------------------------


def test_a_key_given_twice_is_refused_with_its_line(tmp_path, capsys):
    cfg = write_config(
        tmp_path, {"start": None}, prefix="start: [45, 45, 0.0, 60]\nstart: [45, 45, 0.0, 50]\n"
    )
    msg = assert_one_line(
        run_cli(tmp_path, cfg, capsys), "config", ["'start' is given twice", "line 1", "line 2"]
    )
    assert "keep only one" in msg
    extra = ["--set", "planner.params={max_grasps: 1, max_grasps: 2}"]
    msg = assert_one_line(run_cli(tmp_path, write_config(tmp_path), capsys, extra), "--set planner.params")
    assert "'max_grasps' is given twice" in msg and "line 1, column 17" in msg
    with pytest.raises(YamlRefused, match=r"'a\.b\[0\]\.x' is given twice"):
        safe_load("a: {b: [{x: 1, x: 2}]}")
    with pytest.raises(YamlRefused, match="'1' is given twice"):
        safe_load("1: a\n0x1: b")  # the same integer key
    assert safe_load("a: &a {x: 1}\nb: {<<: *a, x: 3}") == {"a": {"x": 1}, "b": {"x": 3}}  # merge keys


def _truncated_png(tmp_path: Path) -> str:
    data = (Path(__file__).parent.parent / "examples" / "data" / "fig3_pegs.png").read_bytes()
    (tmp_path / "trunc.png").write_bytes(data[: len(data) // 2])
    return "trunc.png"


def _short_idat_png(tmp_path: Path) -> str:
    """A PNG whose header says 7000 x 7000 and whose pixels are 100 bytes."""
    import struct
    import zlib

    def chunk(kind: bytes, body: bytes) -> bytes:
        return struct.pack(">I", len(body)) + kind + body + struct.pack(">I", zlib.crc32(kind + body))

    ihdr = struct.pack(">IIBBBBB", 7000, 7000, 8, 0, 0, 0, 0)
    png = b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", zlib.compress(b"\0" * 100))
    (tmp_path / "short.png").write_bytes(png + chunk(b"IEND", b""))
    return "short.png"


@pytest.mark.parametrize("make", [_truncated_png, _short_idat_png], ids=["truncated", "short IDAT"])
def test_broken_pngs_are_one_line_without_libpng_noise(tmp_path, capfd, make):
    name = make(tmp_path)
    cfg = write_config(tmp_path, {"scene": {"polygons": None, "image": name}})
    err = run_cli(tmp_path, cfg, capfd)  # capfd: libpng writes on file descriptor 2 itself
    msg = assert_one_line(err, "scene.image", [name, "cannot decode", "truncated or damaged"])
    assert "libpng" not in msg


def test_stderr_is_restored_when_the_decoder_raises(tmp_path, monkeypatch, capfd):
    name = _truncated_png(tmp_path)

    def broken(*args, **kwargs):
        raise cv2.error("boom")

    monkeypatch.setattr(cv2, "imdecode", broken)
    with pytest.raises(cv2.error):
        read_image(tmp_path / name)
    os.write(2, b"still here\n")
    assert capfd.readouterr().err == "still here\n"


def _loop(tmp_path: Path) -> str:
    (tmp_path / "a.png").symlink_to(tmp_path / "b.png")
    (tmp_path / "b.png").symlink_to(tmp_path / "a.png")
    return "a.png"


def _folder(tmp_path: Path) -> str:
    (tmp_path / "pics").mkdir()
    return "pics"


@pytest.mark.parametrize(
    ("make", "words"),
    [
        (_folder, ["'pics' is a directory", "give the path of a file"]),
        (_loop, ["'a.png' is a symbolic link loop", "point the link at a file"]),
        (lambda tmp_path: "/dev/zero", ["'/dev/zero' is not a regular file", "give the path of a file"]),
        (lambda tmp_path: "none.png", ["'none.png' does not exist (looked for", "check the path"]),
    ],
    ids=["directory", "symlink loop", "device", "missing"],
)
def test_an_image_path_that_is_no_file_says_what_it_is(tmp_path, capsys, make, words):
    name = make(tmp_path)
    cfg = write_config(tmp_path, {"scene": {"polygons": None, "image": name}})
    assert_one_line(run_cli(tmp_path, cfg, capsys), "scene.image", words)
    with pytest.raises(SceneError, match=re.escape(words[0].partition("' ")[2])):
        read_image(tmp_path / name)


def test_a_self_intersecting_polygon_is_named_so(tmp_path, capsys):
    bow_tie = [[50, 50], [70, 70], [70, 50], [50, 70]]
    cfg = write_config(tmp_path, {"scene": {"polygons": {"shape": [120, 120], "target": bow_tie}}})
    words = ["not a simple polygon", "self-intersecting", "(60, 60)", "in order around the outline"]
    assert_one_line(run_cli(tmp_path, cfg, capsys), "scene.polygons.target", words)


# -- render: the result document, read like every other input -----------------------------------


@pytest.fixture(scope="module")
def box_result(tmp_path_factory) -> Path:
    """A result JSON of the box config (its config beside it)."""
    folder = tmp_path_factory.mktemp("box_result")
    cfg = write_config(folder)
    out = folder / "r.json"
    assert main(["plan", str(cfg), "--json", str(out), "--quiet"]) == 0
    return out


def _crafted(box_result: Path, tmp_path: Path, change) -> Path:
    doc = json.loads(box_result.read_text())
    change(doc)
    path = tmp_path / "crafted.json"
    path.write_text(json.dumps(doc), encoding="utf-8")  # NaN as JSON's NaN
    return path


def _set(key, value):
    def change(doc):
        node = doc
        *parents, last = key
        for part in parents:
            node = node[part]
        node[last] = value

    return change


CRAFTED = {
    # case: (change of the document, key the message names, words it must contain)
    "scene a list": (_set(["scene"], [1, 2]), "scene", ["a mapping or null"]),
    "scene a string": (_set(["scene"], "x"), "scene", ["a mapping or null"]),
    "scene.shape a string": (_set(["scene", "shape"], "120x120"), "scene.shape", ["two integers"]),
    "stats a list": (_set(["stats"], [1]), "stats", ["a mapping"]),
    "stats.time_s a string": (_set(["stats", "time_s"], "fast"), "stats.time_s", ["a number"]),
    "planner a mapping": (_set(["planner"], {"a": 1}), "planner", ["a string"]),
    "finger NaN": (_set(["grasps", 0, "fingers", 0, 1, 0], math.nan), "grasps[0].fingers", ["finite"]),
    "palm inf": (_set(["grasps", 0, "palm", 0, 1], math.inf), "grasps[0].palm", ["finite"]),
    "contacts flat": (_set(["grasps", 0, "contacts"], [1, 2, 3, 4]), "grasps[0].contacts", ["segments"]),
    "focus_distance a list": (_set(["grasps", 0, "focus_distance"], [1]), "grasps[0].focus_distance", []),
    "stable a string": (_set(["grasps", 0, "stable"], "yes"), "grasps[0].stable", ["true or false"]),
    "path NaN": (_set(["path", 0, 0], math.nan), "path", ["finite"]),
}


@pytest.mark.parametrize("case", sorted(CRAFTED))
def test_render_refuses_a_crafted_result_in_one_line(box_result, tmp_path, capsys, case):
    change, key, words = CRAFTED[case]
    path = _crafted(box_result, tmp_path, change)
    png = tmp_path / "r.png"
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no numpy RuntimeWarning on the way
        code = main(["render", str(path), "--png", str(png), "--quiet"])
    err = capsys.readouterr().err
    assert code == 2, err
    msg = assert_one_line(err, f"render: {str(path)!r}: {key} must be", words)
    assert "crafted.json" in msg and not png.exists()


def test_render_still_draws_a_result_as_plan_wrote_it(box_result, tmp_path, capsys):
    png = tmp_path / "r.png"
    assert main(["render", str(box_result), "--png", str(png), "--quiet"]) == 0
    assert capsys.readouterr().err == "" and png.stat().st_size > 0


def _fifo(tmp_path: Path) -> str:
    os.mkfifo(tmp_path / "r.json")  # no writer: reading it waits forever
    return str(tmp_path / "r.json")


def test_render_reads_no_fifo(tmp_path, capsys):
    """A FIFO without a writer: the old read waited forever (here: until the alarm)."""
    png = tmp_path / "r.png"
    with within():
        code = main(["render", _fifo(tmp_path), "--png", str(png)])
    assert code == 2
    assert_one_line(capsys.readouterr().err, "render:", ["is not a regular file"])
    assert not png.exists()


def test_render_reads_no_file_that_never_ends(tmp_path):
    """/dev/zero, in a real process with 2 GB of memory and a timeout (the old read grew
    without bound): the process's exit code 2, one line, no traceback."""

    def limited():
        import resource

        resource.setrlimit(resource.RLIMIT_AS, (2_000_000_000, 2_000_000_000))

    cmd = [sys.executable, "-m", "omplgrasp", "render", "/dev/zero", "--png", str(tmp_path / "r.png")]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=120, preexec_fn=limited)
    assert proc.returncode == 2, proc.stderr[-2000:]
    assert_one_line(proc.stderr, "render:", ["'/dev/zero' is not a regular file"])
    assert not (tmp_path / "r.png").exists()


def test_render_reads_at_most_the_limit(box_result, tmp_path, monkeypatch, capsys):
    from omplgrasp import cli

    monkeypatch.setattr(cli, "MAX_RESULT_BYTES", box_result.stat().st_size - 1)
    assert main(["render", str(box_result), "--png", str(tmp_path / "r.png")]) == 2
    assert_one_line(capsys.readouterr().err, "render:", ["bytes, more than", "not a result JSON"])


def test_read_file_trusts_no_size_and_waits_for_no_writer(tmp_path, monkeypatch):
    from omplgrasp.config import read_file

    path = tmp_path / "a"
    path.write_bytes(b"x" * 10)
    assert read_file(path, 10, "k") == b"x" * 10
    real_fstat = os.fstat
    monkeypatch.setattr(os, "fstat", lambda fd: os.stat_result((*real_fstat(fd)[:6], 0, *real_fstat(fd)[7:])))
    with pytest.raises(ConfigError, match=r"^k: '.*a' is more than 9 bytes, so it is$"):
        read_file(path, 9, "k", too_big="so it is")  # the size says 0, the read sees 10


# -- messages: keys quoted safely, precise causes ------------------------------------------------


@pytest.mark.parametrize(
    ("prefix", "shown"),
    [
        ('"\\e[31mred": 1\n', r"'\x1b[31mred': unknown key"),
        ('"a\\0b": 1\n', r"'a\x00b': unknown key"),
        ('gripper: {"finger\\e]0;title\\a": 1}\n', r"gripper.'finger\x1b]0;title\x07': unknown key"),
        ('"\\u202eplanner": 1\n', r"'\u202eplanner': unknown key"),
    ],
    ids=["terminal colour", "NUL", "title escape in a section", "right-to-left override"],
)
def test_keys_of_the_input_are_quoted_and_escaped(tmp_path, capsys, prefix, shown):
    raw = copy.deepcopy(BASE)
    if prefix.startswith("gripper"):
        raw.pop("gripper")
        prefix = prefix.replace("{", "{" + ", ".join(f"{k}: {v}" for k, v in SMALL_GRIPPER.items()) + ", ", 1)
    path = tmp_path / "c.yaml"
    path.write_text(prefix + yaml.safe_dump(raw), encoding="utf-8")
    err = run_cli(tmp_path, path, capsys)
    assert shown in err and err.rstrip("\n").isprintable(), repr(err)


def test_error_messages_print_no_control_characters():
    from omplgrasp.errors import ConfigError as Error

    assert str(Error("k: 'a\x00b\x1b[2J'\u202e\nnext")) == r"k: 'a\x00b\x1b[2J'\u202e next"
    assert str(Error("plain text, é and ü stay")) == "plain text, é and ü stay"


def test_a_set_key_is_quoted_and_escaped(tmp_path, capsys):
    err = run_cli(tmp_path, write_config(tmp_path), capsys, ["--set", "start.\x1b[1m=1"])
    assert r"'start.\x1b[1m'" in err and err.rstrip("\n").isprintable(), repr(err)


@pytest.mark.parametrize(
    ("text", "key", "words"),
    [
        ("planner: {time_limit: 1:30}", "planner.time_limit", ["1:30 is a base-60 number", "read as 90"]),
        ("planner: {time_limit: 1:30.5}", "planner.time_limit", ["base-60", "read as 90.5"]),
        ("gripper: {finger_length: 010}", "gripper.finger_length", ["010 has a leading zero", "read as 8"]),
        ("start: [60, 020, 0.0, 40]", "start[1]", ["020 has a leading zero", "read as 16"]),
    ],
    ids=["sexagesimal", "sexagesimal float", "octal", "octal in a list"],
)
def test_yaml_1_1_numbers_are_refused_with_their_key(tmp_path, capsys, text, key, words):
    section, _, rest = text.partition(": ")
    raw = copy.deepcopy(BASE)
    raw.pop(section)
    if section == "gripper":  # the other gripper keys as they are
        rest = (
            "{"
            + ", ".join(f"{k}: {v}" for k, v in SMALL_GRIPPER.items() if k != "finger_length")
            + ", "
            + rest[1:]
        )
    path = tmp_path / "c.yaml"
    path.write_text(yaml.safe_dump(raw) + f"{section}: {rest}\n", encoding="utf-8")
    msg = assert_one_line(run_cli(tmp_path, path, capsys), "config", [f"{key}: ", *words, "line"])
    assert "refused" in msg
    err = run_cli(tmp_path, write_config(tmp_path), capsys, ["--set", "planner.time_limit=1:30"])
    assert_one_line(err, "--set planner.time_limit", ["base-60", "read as 90"])
    assert safe_load("a: '1:30'\nb: 0x10\nc: 0\nd: 10\ne: 0.5") == {
        "a": "1:30",
        "b": 16,
        "c": 0,
        "d": 10,
        "e": 0.5,
    }


def _truncated_jpeg(tmp_path: Path, keep: int) -> str:
    img = np.random.default_rng(0).integers(0, 255, (80, 100), np.uint8)
    ok, data = cv2.imencode(".jpg", img)
    assert ok
    (tmp_path / "cut.jpg").write_bytes(data.tobytes()[:keep])
    return "cut.jpg"


@pytest.mark.parametrize("keep", [3, 20, 200])
def test_a_truncated_jpeg_is_named_truncated(tmp_path, capsys, keep):
    name = _truncated_jpeg(tmp_path, keep)  # cut before its size: Pillow cannot read the header
    cfg = write_config(tmp_path, {"scene": {"polygons": None, "image": name}})
    msg = assert_one_line(run_cli(tmp_path, cfg, capsys), "scene.image", [name, "truncated or corrupt JPEG"])
    assert "whose size is read before decoding" not in msg


def test_a_png_cut_inside_its_header_is_named_truncated(tmp_path):
    data = (Path(__file__).parent.parent / "examples" / "data" / "fig3_pegs.png").read_bytes()
    (tmp_path / "cut.png").write_bytes(data[:20])  # the height's bytes missing: not "zero size"
    with pytest.raises(SceneError, match="truncated or corrupt PNG"):
        read_image(tmp_path / "cut.png")


@pytest.mark.parametrize(
    ("transform", "words"),
    [
        ([[1e308, 0, 0], [0, 0.001, 0]], "row 1, column 1: 1e+308 is out of range (at most 1e+12)"),
        ([[0.001, 0, 0], [0, 0.001, -1e300]], "row 2, column 3: -1e+300 is out of range"),
        ([[0.001, 0, 0], [0, INF, 0]], "row 2, column 2: inf is not finite"),
        ([[0.001, 0, 0], [0, 0.001, 0], [0, 10**400, 1]], "row 3, column 2: ~1e400 is out of range"),
    ],
    ids=["1e308", "-1e300", "inf", "10**400"],
)
def test_a_transform_out_of_range_says_which_entry(transform, words):
    with pytest.raises(ConfigError, match=re.escape(f"camera.transform: {words}")):
        parse_config({**copy.deepcopy(BASE), "camera": {"transform": transform}})
