"""Benchmark suites: the scenes, planners, runs and limits of a benchmark, checked.

A suite file holds one top-level ``benchmark:`` mapping (see
``configs/bench_suite.yaml``); a plain config is a one-scene suite.  Scenes
are configs, seeded random clutter (:func:`clutter_scene`) or scikit-image's
``coins`` photograph (:func:`coins_scene`).
"""

from __future__ import annotations

import functools
import json
import math
import os
import re
import tempfile
from pathlib import Path

import cv2
import numpy as np
import shapely
from shapely import affinity

from ..collision import GridCollider
from ..config import MAX_TIME_LIMIT, Problems, finite_number, parse_config, read_yaml, set_key, shown_value
from ..errors import ConfigError
from ..planners import ANTIPODAL_PREFIX, PLANNERS, pipeline_names
from ..problem import build_gripper, build_scene
from ..settings.keys import Context, Key, Number, OneOf, Rule, Section

__all__ = [
    "load_suite",
    "clutter_scene",
    "coins_scene",
    "first_free_start",
    "DEFAULT_PLANNERS",
    "EXPERIMENTS",
]

# PRM, the fifth of the list, hangs in the wheel with a Python
# validity checker (see omplgrasp.planners); KPIECE1 takes its place.
DEFAULT_PLANNERS = ["potential_bfs", "rrtstar", "rrtconnect", "kpiece1", "bitstar"]
EXPERIMENTS = ("end_to_end", "approach")


def _string(p: Problems, key: str, v, ctx: Context):
    if not isinstance(v, str) or not v:
        p.add(f"{key}: {shown_value(v)} must be a non-empty string")
        return None
    return v


def _text(p: Problems, key: str, v, ctx: Context):
    if not isinstance(v, str):
        p.add(f"{key}: {shown_value(v)} must be a string")
        return None
    return v


def _name(p: Problems, key: str, v, ctx: Context):
    if not isinstance(v, str) or not _SCENE_NAME.fullmatch(v):
        p.add(
            f"{key}: {shown_value(v)} must be 1-100 letters, digits, '_', '.' or '-' "
            "(it names the scene's log files), not starting with '.' or '-'"
        )
        return None
    return v


def _list_of(read, what: str):
    """A reader of a list whose every item ``read`` takes (a lone item is refused, not
    read letter by letter)."""

    def reader(p: Problems, key: str, v, ctx: Context):
        if not isinstance(v, list):
            hint = f"; write [{v}]" if isinstance(v, str) and len(v) <= 60 else ""
            p.add(f"{key}: {shown_value(v)} must be a list of {what}{hint}")
            return None
        items = [read(p, f"{key}[{i}]", item, ctx) for i, item in enumerate(v)]
        return None if any(item is None for item in items) else items

    return reader


def _planner_names(p: Problems, key: str, v, ctx: Context):
    """A non-empty list of pipeline names, each named once."""
    names = _list_of(_text, "planner names")(p, key, v, ctx)
    if names is None:
        return None
    if not names:
        p.add(f"{key}: empty; name at least one planner (or leave it out)")
        return None
    for name in names:
        if name not in pipeline_names():
            p.add(
                f"{key}: {name!r} is not a planner; valid: {', '.join(sorted(PLANNERS))}, "
                f"and {ANTIPODAL_PREFIX}<name> for each of them but potential_bfs"
            )
            return None
    twice = next((n for n in names if names.count(n) > 1), None)
    if twice is not None:
        p.add(f"{key}: {twice!r} is named twice; name each planner once")
        return None
    return names


def _overrides(p: Problems, key: str, v, ctx: Context):
    """``set:``: a mapping of dotted config keys to values."""
    if not isinstance(v, dict):
        p.add(f"{key}: {shown_value(v)} must be a mapping of dotted config keys to values")
        return None
    for k in v:
        if not isinstance(k, str) or not k or not all(k.split(".")):
            p.add(f"{key}: the key {shown_value(k)} must be a dotted config key like planner.time_limit")
            return None
    return v


def _start(p: Problems, key: str, v, ctx: Context):
    if not (isinstance(v, list) and len(v) == 4 and all(finite_number(x) for x in v)):
        p.add(f"{key}: {shown_value(v)} must be [x, y, theta, d], finite numbers")
        return None
    return v


SCENE_KINDS = ("config", "clutter", "coins")
RUNS = Number(integer=True, lo=1, hi=100_000)
TIME_LIMIT = Number(positive=True, hi=MAX_TIME_LIMIT, unit=" seconds")


def _one_kind(key: str, p: Problems, raw, got: dict, ctx: Context) -> None:
    kinds = [k for k in SCENE_KINDS if k in raw]
    if len(kinds) != 1:
        p.add(f"{key}: needs exactly one of config, clutter or coins (has {len(kinds)})")


def _scene_section(key: str) -> Section:
    """The keys of one scene of a suite (``benchmark.scenes[i]``)."""
    return Section(
        key,
        (
            Key("name", _name),
            Rule(functools.partial(_one_kind, key)),
            Key("config", _string),
            Key("set", _overrides),
            Key(
                "clutter",
                Section(
                    f"{key}.clutter",
                    (
                        Key("seed", Number(integer=True, lo=0, hi=2**31 - 1)),
                        Key("obstacles", Number(integer=True, lo=0, hi=1000)),
                        Key("size", Number(integer=True, lo=160, hi=8192)),
                    ),
                    lambda p, got, ctx: {"seed": 1, "obstacles": 20, "size": 320, **got},
                ),
            ),
            Key("coins", Section(f"{key}.coins", (Key("start", _start),), lambda p, got, ctx: got)),
        ),
        lambda p, got, ctx: got,
        not_mapping="{name}: must be a mapping with config, clutter or coins",
    )


def _scenes(p: Problems, key: str, v, ctx: Context):
    if not isinstance(v, list) or not v:
        p.add(f"{key}: must be a non-empty list of scenes")
        return None
    out = []
    for i, entry in enumerate(v):
        where = f"{key}[{i}]"
        out.append(_scene_section(where).read(p, entry, ctx))
    return out


BENCHMARK = Section(
    "benchmark",
    (
        Key("planners", _planner_names),
        Key("runs", RUNS),
        Key("time_limit", TIME_LIMIT),
        Key(
            "experiments",
            _list_of(OneOf(EXPERIMENTS, " or ".join(EXPERIMENTS), strings=True), "end_to_end, approach"),
        ),
        Key("seed", Number(integer=True, lo=0, hi=2**31 - 1)),
        Key("scenes", _scenes),
    ),
    lambda p, got, ctx: got,
    not_mapping="{name}: must be a mapping with scenes, planners, runs, time_limit",
)


def load_suite(
    path: str | os.PathLike,
    *,
    planners: list[str] | None = None,
    runs: int | None = None,
    time_limit: float | None = None,
) -> dict:
    """A suite from a suite file (top-level ``benchmark:``) or a single config.

    Parameters
    ----------
    path : path-like
        A suite file or a plain config.
    planners, runs, time_limit : optional
        The command line's values (``--planners``, ``--runs``,
        ``--time-limit``); they take the place of the suite's.

    Returns
    -------
    dict
        ``planners``, ``runs``, ``time_limit``, ``experiments``, ``seed`` and
        ``scenes`` (each a raw config, paths resolved, with a ``name``;
        generated scenes, ``clutter`` and ``coins``, are built here).

    Raises
    ------
    ConfigError
        One line naming the key (or option) and the value: a value not of
        its type (:data:`BENCHMARK`), a non-positive or non-finite count or
        limit, an unknown planner, a bad scene.
    """
    path = Path(path).resolve()
    raw = read_yaml(path)
    if "benchmark" in raw:
        if len(raw) > 1:
            other = sorted(k for k in map(str, raw) if k != "benchmark")[0]
            raise ConfigError(
                f"{other}: a suite file holds only 'benchmark:'; put scenes under benchmark.scenes"
            )
        if not isinstance(raw["benchmark"], dict):
            raise ConfigError("benchmark: must be a mapping with scenes, planners, runs, time_limit")
    else:
        raw = {"benchmark": {"scenes": [{"name": path.stem, "config": str(path)}]}}
    p = Problems()
    suite = BENCHMARK.read(p, raw["benchmark"], Context(base=path.parent))
    if "scenes" not in raw["benchmark"]:
        p.add("benchmark.scenes: must be a non-empty list of scenes")
    for option, value, key, read in (
        ("--planners", planners, "planners", _planner_names),
        ("--runs", runs, "runs", RUNS),
        ("--time-limit", time_limit, "time_limit", TIME_LIMIT),
    ):
        if value is not None:
            suite[key] = read(p, option, list(value) if key == "planners" else value, None)
    p.raise_if_any()
    scenes = []
    for i, entry in enumerate(suite["scenes"]):
        scene = _scene_of(entry, f"benchmark.scenes[{i}]", path.parent)
        if scene is None:
            continue
        if any(s["name"] == scene["name"] for s in scenes):
            raise ConfigError(
                f"benchmark.scenes[{i}].name: {scene['name']!r} is used twice; names are unique"
            )
        scenes.append(scene)
    return {
        "planners": suite.get("planners", list(DEFAULT_PLANNERS)),
        "runs": suite.get("runs", 10),
        "time_limit": suite.get("time_limit", 5.0),
        "experiments": suite.get("experiments") or list(EXPERIMENTS),
        "seed": suite.get("seed", 1),
        "scenes": scenes,
    }


#: A scene's name becomes part of its log files' names: letters, digits, ``_ . -``.
_SCENE_NAME = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_.-]{0,99}")


def _scene_of(entry: dict, key: str, base: Path) -> dict | None:
    """The scene of a suite's entry, its keys read (:func:`_scene_section`): a config
    (checked), seeded clutter, or the coins image (None without scikit-image)."""
    if "config" in entry:
        cpath = Path(entry["config"])
        cpath = cpath if cpath.is_absolute() else base / cpath
        raw = read_yaml(cpath)
        raw = json.loads(json.dumps(raw))
        _absolute_paths(raw, cpath.parent)
        raw.pop("output", None)
        for k, v in (entry.get("set") or {}).items():
            set_key(raw, k, v)
        parse_config(raw, path=cpath)  # bad scenes fail here, before any run
        return {"name": entry.get("name", cpath.stem), "raw": raw, "config_dir": str(cpath.parent)}
    if "clutter" in entry:
        opts = entry["clutter"]
        raw = clutter_scene(opts["seed"], opts["obstacles"], opts["size"])
        return {"name": entry.get("name", f"clutter_{opts['obstacles']}"), "raw": raw, "config_dir": None}
    try:
        from skimage import data
    except ImportError:
        return None  # the coins scene needs scikit-image
    img_dir = Path(tempfile.gettempdir()) / "omplgrasp-bench"
    img_dir.mkdir(exist_ok=True)
    img = img_dir / "coins.png"
    if not img.exists():
        cv2.imwrite(str(img), data.coins())
    raw = coins_scene(str(img), entry["coins"])
    return {"name": entry.get("name", "coins"), "raw": raw, "config_dir": None}


def _absolute_paths(raw: dict, base: Path) -> None:
    scene = raw.get("scene") or {}
    for k in ("image", "target_mask", "obstacle_mask"):
        if isinstance(scene.get(k), str) and not os.path.isabs(scene[k]):
            scene[k] = str((base / scene[k]).resolve())


GRIPPER = {
    "finger_length": 30,
    "finger_thickness": 6,
    "palm_thickness": 8,
    "min_opening": 0,
    "max_opening": 60,
}


def clutter_scene(seed: int, n_obstacles: int, size: int = 320) -> dict:
    """A raw config: a box target at the centre among seeded random obstacles.

    Obstacles keep out of a ring around the target and of a bent corridor
    (start corner -> a random waypoint -> target) wide enough for the
    gripper, so the scene stays solvable however dense it gets; the start is
    in the top-left corner.
    """
    rng = np.random.default_rng(seed)
    c = size / 2
    target = affinity.rotate(
        shapely.box(c - 11, c - 20, c + 11, c + 20), float(rng.uniform(0, 180)), origin=(c, c)
    )
    waypoint = rng.uniform(0.2 * size, 0.8 * size, 2)
    corridor = shapely.LineString([(45, 45), tuple(waypoint), (c, c)]).buffer(40)
    keep_out = target.buffer(12).union(corridor)
    obstacles: list = []
    tries = 0
    while len(obstacles) < n_obstacles and tries < 200 * n_obstacles:
        tries += 1
        x, y = rng.uniform(5, size - 5, 2)
        w, h = rng.uniform(6, 24, 2)
        box = shapely.box(x - w / 2, y - h / 2, x + w / 2, y + h / 2)
        ob = affinity.rotate(box, float(rng.uniform(0, 180)))
        if ob.intersects(keep_out) or any(ob.distance(o) < 3 for o in obstacles):
            continue
        obstacles.append(ob)
    return {
        "scene": {
            "polygons": {"shape": [size, size], "target": target.wkt, "obstacles": [o.wkt for o in obstacles]}
        },
        "gripper": dict(GRIPPER),
        "start": [45.0, 45.0, 0.0, 60.0],
        "planner": {"name": "potential_bfs"},
    }


def coins_scene(image: str, opts: dict) -> dict:
    """A raw config: the coins image of scikit-image, a coin near the centre as
    the target, a small gripper that fits between the coins, and the first
    free start found scanning from the top-left corner."""
    raw = {
        "scene": {"image": image, "target": {"select": "center"}},
        "gripper": {
            "finger_length": 10,
            "finger_thickness": 2,
            "palm_thickness": 2,
            "min_opening": 0,
            "max_opening": 44,
        },
        "planner": {"name": "potential_bfs"},
    }
    raw["start"] = list(opts["start"]) if "start" in opts else first_free_start(raw)
    return raw


def first_free_start(raw: dict) -> list[float]:
    """The first collision-free ``[x, y, theta, d_max]`` on a 4-cell raster from the top-left."""
    cfg = parse_config({**raw, "start": None})
    scene, gripper = build_scene(cfg), build_gripper(cfg)
    coll = GridCollider(scene, gripper)
    h, w = scene.shape
    d = float(gripper.max_opening)
    for y in range(0, h, 4):
        for x in range(0, w, 4):
            for theta in (0.0, math.pi / 2):
                if coll.is_free((x, y, theta, d)):
                    return [float(x), float(y), theta, d]
    raise ConfigError("benchmark: the scene has no free start for the gripper")
