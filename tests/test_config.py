"""Config loading and checking: every problem at once, one line each, naming the key and the value."""

from __future__ import annotations

import copy
import dataclasses
import re
import shutil
from pathlib import Path

import numpy as np
import pytest
from support import GRIPPER, write_yaml

from omplgrasp.config import (
    CameraConfig,
    Config,
    FieldsConfig,
    GripperConfig,
    OutputConfig,
    PlannerConfig,
    QualityConfig,
    SceneConfig,
    TranslationConfig,
    apply_override,
    load_config,
    parse_config,
    schema,
)
from omplgrasp.config.doc import HEAD, keys_table
from omplgrasp.config.keys import Section
from omplgrasp.errors import ConfigError

REPO = Path(__file__).resolve().parents[1]
FIG2 = REPO / "examples" / "data" / "fig2_object.png"

#: A valid polygon scene (cells): a 21x21 target on a 100x100 grid.
BASE = {
    "scene": {
        "polygons": {
            "shape": [100, 100],
            "target": [[40, 40], [60, 40], [60, 60], [40, 60]],
        }
    },
    "gripper": GRIPPER,
    "start": [50, 15, 0.0, 60],
    "planner": {"name": "potential_bfs", "time_limit": 1.0},
}


def merged(changes: dict) -> dict:
    """BASE with ``changes`` merged one level deep (a value of None deletes the key)."""
    raw = copy.deepcopy(BASE)
    for key, value in changes.items():
        if value is None:
            raw.pop(key, None)
        elif isinstance(value, dict) and isinstance(raw.get(key), dict):
            raw[key] = {**raw[key], **value}
        else:
            raw[key] = value
    return raw


def assert_one_line_each(exc: ConfigError) -> None:
    assert exc.problems, "a ConfigError must list its problems"
    for line in exc.problems:
        assert line.strip() and "\n" not in line and "\r" not in line, repr(line)
    assert "\n" not in str(exc)


def test_base_config_is_valid():
    cfg = parse_config(copy.deepcopy(BASE))
    assert isinstance(cfg, Config)
    assert cfg.gripper.max_opening == 60
    assert cfg.start == (50, 15, 0.0, 60)


# -- every problem at once --------------------------------------------------
def test_three_bad_keys_give_three_problems():
    raw = merged(
        {
            "gripper": {"max_opening": -3},
            "planer": {"name": "rrtstar"},
            "fields": {"connectivity": 6},
        }
    )
    with pytest.raises(ConfigError) as info:
        parse_config(raw)
    exc = info.value
    assert len(exc.problems) == 3, exc.problems
    assert_one_line_each(exc)
    expected = [
        "gripper.max_opening: -3 must be > gripper.min_opening (0)",
        "planer: unknown key; did you mean 'planner'?",
        "fields.connectivity: 6 must be 4 or 8",
    ]
    for want in expected:
        assert sum(want in line for line in exc.problems) == 1, (want, exc.problems)
    # the message carries every problem
    for line in exc.problems:
        assert line in str(exc)


PLANNER_LIST = "valid: bfmt, bitstar, bkpiece1, fmt, informedrrtstar, kpiece1, lbkpiece1, potential_bfs"

BAD_CONFIGS = [
    pytest.param(
        {"gripper": {"max_opening": -3, "min_opening": 0}},
        "gripper.max_opening: -3 must be > gripper.min_opening (0)",
        id="max_opening-below-min",
    ),
    pytest.param(
        {"gripper": {"min_opening": 10, "max_opening": 5}},
        "gripper.max_opening: 5 must be > gripper.min_opening (10)",
        id="max_opening-below-given-min",
    ),
    pytest.param({"planer": {}}, "planer: unknown key; did you mean 'planner'?", id="planer"),
    pytest.param(
        {"gripper": {"finger_lenght": 30}},
        "gripper.finger_lenght: unknown key; did you mean 'finger_length'?",
        id="finger_lenght",
    ),
    pytest.param(
        {"scene": {"resolutoin_m": 0.001}},
        "scene.resolutoin_m: unknown key; did you mean 'resolution_m'?",
        id="scene-typo",
    ),
    pytest.param(
        {"gripper": {"finger_length": "thirty"}},
        "gripper.finger_length: 'thirty' must be a number",
        id="string-for-number",
    ),
    pytest.param(
        {"planner": {"time_limit": "fast"}},
        "planner.time_limit: 'fast' must be a number",
        id="string-time-limit",
    ),
    pytest.param(
        {"gripper": [1, 2]}, "gripper: must be a mapping of keys, got [1, 2]", id="list-for-mapping"
    ),
    pytest.param({"fields": [4]}, "fields: must be a mapping of keys, got [4]", id="list-for-fields"),
    pytest.param(
        {"gripper": {"finger_thickness": -1}}, "gripper.finger_thickness: -1 must be > 0", id="negative-size"
    ),
    pytest.param({"gripper": {"finger_length": 0}}, "gripper.finger_length: 0 must be > 0", id="zero-size"),
    pytest.param(
        {"gripper": {"min_opening": -2}}, "gripper.min_opening: -2 must be >= 0", id="negative-min-opening"
    ),
    pytest.param({"scene": {"resolution_m": 0}}, "scene.resolution_m: 0 must be > 0", id="zero-resolution"),
    pytest.param(
        {"planner": {"time_limit": -1}}, "planner.time_limit: -1 must be > 0", id="negative-time-limit"
    ),
    pytest.param(
        {"fields": {"connectivity": 6}}, "fields.connectivity: 6 must be 4 or 8", id="connectivity-6"
    ),
    pytest.param(
        {"planner": {"name": "rrtstr"}},
        "planner.name: 'rrtstr' is not a planner; did you mean 'rrtstar'? " + PLANNER_LIST,
        id="planner-typo",
    ),
    pytest.param(
        {"planner": {"params": {"fine_stepp": 1.0}}},
        "planner.params.fine_stepp: unknown parameter of potential_bfs; valid: alpha, best_grasp,",
        id="unknown-bfs-param",
    ),
    pytest.param(
        {"planner": {"name": "rrtstar", "params": {"rnage": 5.0}}},
        "planner.params.rnage: unknown parameter of rrtstar; valid: ",
        id="unknown-rrtstar-param",
    ),
    pytest.param(
        {"planner": {"params": {"max_grasps": "many"}}},
        "planner.params.max_grasps: 'many' must be an integer >= 0",
        id="bfs-param-type",
    ),
    pytest.param(
        {"planner": {"params": {"fine_step": -1.0}}},
        "planner.params.fine_step: -1 must be a number > 0",
        id="bfs-param-range",
    ),
    pytest.param(
        {"planner": {"name": "rrtstar", "params": {"range": [5]}}},
        "planner.params.range: [5] must be a number or true/false",
        id="rrtstar-param-type",
    ),
    pytest.param(
        {"scene": None},
        "scene: needs one of scene.image, scene.target_mask or scene.polygons",
        id="no-scene-source",
    ),
    pytest.param(
        {"scene": {"image": str(FIG2)}},
        "scene: give only one of scene.image, scene.target_mask, scene.polygons (got image, polygons)",
        id="two-scene-sources",
    ),
    pytest.param(
        {"scene": {"polygons": None, "image": "no_such_image.png"}},
        "scene.image: 'no_such_image.png' does not exist",
        id="missing-image",
    ),
    pytest.param(
        {"start": [50, 15, 0.0]},
        "start: [50, 15, 0.0] must be [x, y, theta, d]",
        id="start-3-numbers",
    ),
    pytest.param(
        {"start": [50, 15, "up", 60]},
        "start: [50, 15, 'up', 60] must be [x, y, theta, d]",
        id="start-string",
    ),
    pytest.param(
        {"start": [50, 15, 0.0, 70]},
        "start: d = 70",
        id="start-d-above-max",
    ),
    pytest.param(
        {"scene": {"target": {"label": 0}}},
        "scene.target.label: 0 must be a component number >= 1",
        id="target-label-0",
    ),
    pytest.param(
        {"scene": {"target": {"labl": 1}}},
        "scene.target.labl: unknown key; did you mean 'label'?",
        id="target-typo",
    ),
    pytest.param({"units": "inches"}, "units: 'inches' must be 'px' or 'm'", id="units-inches"),
]


@pytest.mark.parametrize(("changes", "expected"), BAD_CONFIGS)
def test_bad_config_is_reported(changes, expected):
    raw = merged(changes)
    with pytest.raises(ConfigError, match=re.escape(expected)) as info:
        parse_config(raw)
    assert_one_line_each(info.value)
    # the line that reports it starts with the dotted key it names
    key = expected.split(":", 1)[0]
    assert any(line.startswith(key + ":") and expected in line for line in info.value.problems)


def test_start_d_message_names_the_range():
    with pytest.raises(ConfigError) as info:
        parse_config(merged({"start": [50, 15, 0.0, 70]}))
    (line,) = info.value.problems
    assert line.startswith("start: ")
    assert "70" in line and "gripper.max_opening" in line and "0..60" in line


def test_planner_typo_lists_every_planner():
    with pytest.raises(ConfigError) as info:
        parse_config(merged({"planner": {"name": "rrtstr"}}))
    (line,) = info.value.problems
    for name in ("potential_bfs", "rrtstar", "rrtconnect", "kpiece1", "bitstar"):
        assert name in line.split("valid:", 1)[1]


@pytest.mark.parametrize(
    ("name", "params", "valid"),
    [
        ("potential_bfs", {"bogus": 1}, ["fine_step", "coarse_step", "max_grasps", "seed"]),
        ("rrtstar", {"bogus": 1}, ["range", "goal_bias", "rewire_factor"]),
    ],
)
def test_unknown_planner_parameter_lists_valid_names(name, params, valid):
    with pytest.raises(ConfigError) as info:
        parse_config(merged({"planner": {"name": name, "params": params}}))
    (line,) = info.value.problems
    assert line.startswith(f"planner.params.bogus: unknown parameter of {name}")
    listed = [v.strip() for v in line.split("valid:", 1)[1].split(",")]
    for v in valid:
        assert v in listed


def test_good_planner_parameters_pass():
    cfg = parse_config(merged({"planner": {"name": "rrtstar", "params": {"range": 5.0, "goal_bias": 0.1}}}))
    assert cfg.planner.name == "rrtstar"
    assert cfg.planner.params == {"range": 5.0, "goal_bias": 0.1}
    cfg = parse_config(merged({"planner": {"params": {"fine_step": 1.0, "max_grasps": 3}}}))
    assert cfg.planner.params == {"fine_step": 1.0, "max_grasps": 3}


def test_max_opening_message_with_default_min_opening():
    raw = merged({})
    raw["gripper"] = {"max_opening": -3}
    with pytest.raises(ConfigError) as info:
        parse_config(raw)
    assert info.value.problems == ["gripper.max_opening: -3 must be > gripper.min_opening (0)"]


def test_planner_typo_is_one_problem_even_with_params():
    """Parameters are not checked against a planner the user did not ask for."""
    with pytest.raises(ConfigError) as info:
        parse_config(merged({"planner": {"name": "rrtstr", "params": {"range": 5.0}}}))
    assert len(info.value.problems) == 1, info.value.problems
    assert info.value.problems[0].startswith("planner.name: 'rrtstr'")


# -- relative paths --------------------------------------------------
def test_relative_paths_resolve_against_the_config_folder(tmp_path, monkeypatch):
    cfg_dir = tmp_path / "project" / "configs"
    (cfg_dir / "data").mkdir(parents=True)
    shutil.copy(FIG2, cfg_dir / "data" / "scene.png")
    cfg_path = write_yaml(
        cfg_dir / "scene.yaml",
        {
            "scene": {
                "image": "data/scene.png",
                "segmentation": {"background": "flatten", "polarity": "dark"},
            },
            "start": [190, 60, 1.571, 60],
            "output": {"json": "../out/result.json", "png": "../out/result.png"},
        },
    )
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    assert not Path("data/scene.png").exists()

    for given in ("../project/configs/scene.yaml", str(cfg_path)):
        cfg = load_config(given)
        image = Path(cfg.scene.image)
        assert image.is_absolute()
        assert image.resolve() == (cfg_dir / "data" / "scene.png").resolve()
        assert Path(cfg.output.json).resolve() == (tmp_path / "project" / "out" / "result.json").resolve()
        assert Path(cfg.output.png).resolve() == (tmp_path / "project" / "out" / "result.png").resolve()


def test_relative_image_missing_next_to_the_config(tmp_path, monkeypatch):
    """A file beside the cwd but not beside the config is not found."""
    cfg_dir = tmp_path / "cfg"
    cwd = tmp_path / "cwd"
    (cwd / "data").mkdir(parents=True)
    shutil.copy(FIG2, cwd / "data" / "scene.png")
    cfg_path = write_yaml(cfg_dir / "c.yaml", {"scene": {"image": "data/scene.png"}, "start": [1, 1, 0, 1]})
    monkeypatch.chdir(cwd)
    with pytest.raises(ConfigError, match=re.escape("scene.image: 'data/scene.png' does not exist")) as info:
        load_config(cfg_path)
    assert_one_line_each(info.value)


# -- units --------------------------------------------------
def _metric_raw(units: str) -> dict:
    return {
        "units": units,
        "scene": {
            "resolution_m": 0.002,
            "polygons": {
                "shape": [100, 100],
                "target": [[0.06, 0.06], [0.1, 0.06], [0.1, 0.1], [0.06, 0.1]],
            },
            "focus": [[0.08, 0.09], [0.07, 0.07]],
            "exclude_contour": [[0.06, 0.06, 0.07, 0.08]],
        },
        "gripper": {
            "finger_length": 0.06,
            "finger_thickness": 0.012,
            "palm_thickness": 0.016,
            "min_opening": 0.002,
            "max_opening": 0.08,
            "min_overlap": 0.004,
        },
        "start": [0.05, 0.03, 0.5, 0.07],
    }


def test_units_m_converts_metres_to_cells():
    cfg = parse_config(_metric_raw("m"))
    assert cfg.units == "m"
    g = cfg.gripper
    assert g.finger_length == pytest.approx(30)
    assert g.finger_thickness == pytest.approx(6)
    assert g.palm_thickness == pytest.approx(8)
    assert g.min_opening == pytest.approx(1)
    assert g.max_opening == pytest.approx(40)
    assert g.min_overlap == pytest.approx(2)
    x, y, theta, d = cfg.start
    assert (x, y, d) == pytest.approx((25, 15, 35))
    assert theta == 0.5  # radians are not scaled
    assert np.allclose(cfg.scene.focus, [(40, 45), (35, 35)])
    assert np.allclose(cfg.scene.exclude_contour, [(30, 30, 35, 40)])
    assert cfg.scene.resolution_m == 0.002  # metres per cell stays metres
    assert cfg.scene.polygons["scale"] == pytest.approx(500)
    assert list(cfg.scene.polygons["shape"]) == [100, 100]  # the grid shape is cells


def test_units_m_scales_polygons_in_the_scene():
    from omplgrasp.problem import build_scene

    scene = build_scene(parse_config(_metric_raw("m")))
    # 0.04 m = 20 cells: cell centres 30..50 in x and y lie in the closed square
    assert int(scene.target.sum()) == 21 * 21
    ys, xs = np.nonzero(scene.target)
    assert (xs.min(), xs.max(), ys.min(), ys.max()) == (30, 50, 30, 50)


def test_units_px_is_the_default_and_does_not_scale():
    raw = merged({"gripper": {"finger_length": 25}, "start": [50, 15, 0.25, 40]})
    cfg = parse_config(raw)
    assert cfg.units == "px"
    assert cfg.gripper.finger_length == 25
    assert cfg.start == (50, 15, 0.25, 40)


def test_units_m_errors_speak_metres():
    raw = _metric_raw("m")
    raw["start"] = [0.05, 0.03, 0.5, 0.09]
    with pytest.raises(ConfigError) as info:
        parse_config(raw)
    (line,) = info.value.problems
    assert line.startswith("start: d = 0.09")
    assert "(0.002..0.08)" in line


# -- --set overrides --------------------------------------------------
@pytest.fixture
def cfg_file(tmp_path) -> Path:
    return write_yaml(tmp_path / "base.yaml", BASE)


def test_overrides_as_set_strings(cfg_file):
    cfg = load_config(cfg_file, overrides=["planner.name=rrtstar", "planner.params={range: 5}"])
    assert cfg.planner.name == "rrtstar"
    assert cfg.planner.params == {"range": 5}
    assert cfg.planner.time_limit == 1.0  # the rest of the section is kept
    assert cfg.gripper.max_opening == 60


def test_overrides_as_mapping(cfg_file):
    cfg = load_config(cfg_file, overrides={"planner.time_limit": 2.5})
    assert cfg.planner.time_limit == 2.5
    assert cfg.planner.name == "potential_bfs"
    cfg = load_config(
        cfg_file,
        overrides={
            "planner.name": "rrtstar",
            "planner.params": {"range": 5.0},
            "start": [50, 20, 0.5, 50],
            "fields.connectivity": 8,
        },
    )
    assert cfg.planner.name == "rrtstar"
    assert cfg.planner.params == {"range": 5.0}
    assert cfg.start == (50, 20, 0.5, 50)
    assert cfg.fields.connectivity == 8  # a section the file lacks is created


def test_override_values_are_checked(cfg_file):
    with pytest.raises(ConfigError, match=re.escape("gripper.finger_length: -1 must be > 0")):
        load_config(cfg_file, overrides=["gripper.finger_length=-1"])
    with pytest.raises(ConfigError, match=re.escape("planner.name: 'rrtstr' is not a planner")):
        load_config(cfg_file, overrides={"planner.name": "rrtstr"})


def test_override_does_not_touch_the_file(cfg_file):
    before = cfg_file.read_bytes()
    load_config(cfg_file, overrides=["planner.time_limit=3"])
    assert cfg_file.read_bytes() == before
    assert load_config(cfg_file).planner.time_limit == 1.0


@pytest.mark.parametrize(
    "overrides",
    [
        ["start.x=3"],
        ["planner.name.short=rrt"],
        {"planner.time_limit.seconds": 2},
    ],
    ids=["into-list", "into-string-set", "into-number-mapping"],
)
def test_override_inside_a_non_section(cfg_file, overrides):
    with pytest.raises(ConfigError, match="is not a section") as info:
        load_config(cfg_file, overrides=overrides)
    assert_one_line_each(info.value)
    first = next(iter(overrides)).split("=")[0]
    assert first in str(info.value)


def test_override_with_bad_yaml_value(cfg_file):
    with pytest.raises(ConfigError, match=re.escape("--set planner.params:")) as info:
        load_config(cfg_file, overrides=["planner.params={range: 5"])
    assert "not a YAML value" in str(info.value)
    assert_one_line_each(info.value)


@pytest.mark.parametrize("item", ["planner.name", "=rrtstar", "planner..name=rrtstar"])
def test_override_malformed(cfg_file, item):
    with pytest.raises(ConfigError, match=re.escape(f"--set {item!r}")) as info:
        load_config(cfg_file, overrides=[item])
    assert_one_line_each(info.value)


def test_apply_override_in_place():
    raw = {"planner": {"name": "potential_bfs"}}
    apply_override(raw, "planner.params={range: 5, goal_bias: 0.1}")
    apply_override(raw, "gripper.max_opening=40")
    assert raw == {
        "planner": {"name": "potential_bfs", "params": {"range": 5, "goal_bias": 0.1}},
        "gripper": {"max_opening": 40},
    }
    with pytest.raises(ConfigError):
        apply_override(raw, "planner.name")


def test_mapping_override_with_numpy_values(cfg_file):
    cfg = load_config(
        cfg_file,
        overrides={
            "planner.time_limit": np.float64(2.5),
            "planner.seed": np.int64(7),
            "start": np.array([50.0, 20.0, 0.5, 50.0]),
        },
    )
    assert cfg.planner.time_limit == 2.5
    assert cfg.planner.seed == 7
    assert cfg.start == (50.0, 20.0, 0.5, 50.0)


# -- unreadable files --------------------------------------------------
@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("scene: {image: a.png\nstart: [1, 2\n", "is not valid YAML"),
        ("scene:\n\t- bad: tab\n", "is not valid YAML"),
        ("- scene\n- gripper\n", "must hold a mapping of sections, got list"),
        ("just a string\n", "must hold a mapping of sections, got str"),
    ],
    ids=["unclosed", "tab", "top-level-list", "top-level-string"],
)
def test_unreadable_config(tmp_path, text, expected):
    path = tmp_path / "bad.yaml"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(ConfigError, match=re.escape(expected)) as info:
        load_config(path)
    assert_one_line_each(info.value)
    assert str(info.value).startswith("config: ")
    assert "bad.yaml" in str(info.value)


def test_binary_config(tmp_path):
    path = tmp_path / "image.yaml"
    shutil.copy(FIG2, path)
    with pytest.raises(ConfigError) as info:
        load_config(path)
    assert_one_line_each(info.value)
    assert "image.yaml" in str(info.value)


def test_missing_config_file(tmp_path):
    with pytest.raises(ConfigError, match="does not exist") as info:
        load_config(tmp_path / "nope.yaml")
    assert_one_line_each(info.value)
    assert "nope.yaml" in str(info.value)


def test_top_level_list_in_parse_config():
    with pytest.raises(ConfigError, match="top level must be a mapping") as info:
        parse_config([1, 2, 3])
    assert_one_line_each(info.value)


# -- frozen dataclasses --------------------------------------------------
def test_config_is_frozen():
    cfg = parse_config(copy.deepcopy(BASE))
    with pytest.raises(dataclasses.FrozenInstanceError):
        cfg.planner.name = "rrtstar"
    with pytest.raises(dataclasses.FrozenInstanceError):
        cfg.gripper.max_opening = 10.0
    with pytest.raises(dataclasses.FrozenInstanceError):
        cfg.start = (0, 0, 0, 0)
    other = cfg.with_planner("rrtstar", time_limit=2.0)
    assert (other.planner.name, other.planner.time_limit) == ("rrtstar", 2.0)
    assert (cfg.planner.name, cfg.planner.time_limit) == ("potential_bfs", 1.0)


# -- the declarations: one per key, the reference's table made of them -----------------------
def _keys(section: Section, prefix: str | None = None):
    """``(dotted name, key)`` of every key of ``section``, those of its nested sections too."""
    prefix = f"{section.name}." if prefix is None else prefix
    for key in section.keys:
        if isinstance(key.read, Section):
            yield from _keys(key.read, f"{prefix}{key.name}.")
        else:
            yield f"{prefix}{key.name}", key


def test_every_key_has_help_or_shares_the_row_before():
    declared = [pair for section in schema.SECTIONS.values() for pair in _keys(section)]
    declared += [("units", schema.UNITS), ("start", schema.START)]
    assert len(declared) > 50
    for name, key in declared:
        if key.with_previous:
            assert not key.help, f"{name} shares the row before: its help would not be shown"
        else:
            assert key.help.strip(), f"{name} has no help"


@pytest.mark.parametrize(
    ("section", "cls"),
    [
        (schema.SCENE, SceneConfig),
        (schema.GRIPPER, GripperConfig),
        (schema.FIELDS, FieldsConfig),
        (schema.PLANNER, PlannerConfig),
        (schema.OUTPUT, OutputConfig),
        (schema.QUALITY, QualityConfig),
        (schema.CAMERA, CameraConfig),
        (schema.APPROACH, TranslationConfig),
        (schema.RETREAT, TranslationConfig),
    ],
    ids=lambda v: getattr(v, "name", getattr(v, "__name__", "")),
)
def test_every_field_of_a_section_is_one_declared_key(section, cls):
    def filled(s: Section) -> list[str]:
        return [n for k in s.keys for n in (filled(k.read) if k.merge else [k.into])]

    names = filled(section)
    assert len(names) == len(set(names)), "a field filled by two keys"
    assert sorted(names) == sorted(f.name for f in dataclasses.fields(cls))
    assert sorted(section.allowed or [k.name for k in section.keys]) == sorted(k.name for k in section.keys)


def test_the_reference_table_of_keys_is_made_from_the_declarations():
    reference = (REPO / "docs" / "CONFIGURATION.md").read_text(encoding="utf-8")
    table = keys_table()
    assert table.startswith("\n".join(HEAD))
    assert table in reference, "regenerate it: python -m omplgrasp.config.doc docs/CONFIGURATION.md"
    for section in schema.SECTIONS.values():
        for name, _ in _keys(section):
            assert f"`{name}`" in table


def test_problems_come_in_the_declared_order_or_in_the_given_one():
    raw = merged({"gripper": {**GRIPPER, "friction": -1, "bogus": 1, "finger_length": -1}})
    with pytest.raises(ConfigError) as info:
        parse_config(raw)
    assert [line.split(":")[0] for line in info.value.problems] == [
        "gripper.bogus",
        "gripper.finger_length",
        "gripper.friction",
    ]
    raw = merged({"quality": {"samples": -1, "zz": 1, "rank": "x", "noise": {"theta": 9, "xy": -1}}})
    with pytest.raises(ConfigError) as info:
        parse_config(raw)
    assert [line.split(":")[0] for line in info.value.problems] == [
        "quality.samples",
        "quality.zz",
        "quality.rank",
        "quality.noise.theta",
        "quality.noise.xy",
    ]


def test_yaml_limits_set_on_the_package_apply(monkeypatch):
    import omplgrasp.config as config_package
    from omplgrasp.config import YamlRefused, safe_load

    assert safe_load("[1, 2, 3, 4, 5]") == [1, 2, 3, 4, 5]
    monkeypatch.setattr(config_package, "MAX_YAML_NODES", 3)
    with pytest.raises(YamlRefused, match="more than 3 values"):
        safe_load("[1, 2, 3, 4, 5]")
