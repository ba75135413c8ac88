"""Benchmark suites: the scenes, planners, runs and limits of a benchmark, checked.

A suite file holds one top-level ``benchmark:`` mapping (see
``configs/bench_suite.yaml``); a plain config is a one-scene suite.  Scenes
are configs, seeded random clutter (:func:`clutter_scene`) or scikit-image's
``coins`` photograph (:func:`coins_scene`).
"""

from __future__ import annotations

import json
import math
import os
import re
import tempfile
from pathlib import Path

import numpy as np

from ..config import MAX_TIME_LIMIT, _number, _Problems, parse_config, read_yaml
from ..errors import ConfigError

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
SUITE_KEYS = ("planners", "runs", "time_limit", "experiments", "seed", "scenes")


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
        One line naming the key (or option) and the value: a non-positive or
        non-finite count or limit, an unknown planner, a bad scene.
    """
    path = Path(path).resolve()
    raw = read_yaml(path)
    if "benchmark" in raw:
        if len(raw) > 1:
            other = sorted(k for k in map(str, raw) if k != "benchmark")[0]
            raise ConfigError(
                f"{other}: a suite file holds only 'benchmark:'; put scenes under benchmark.scenes"
            )
        suite = raw["benchmark"]
        if not isinstance(suite, dict):
            raise ConfigError("benchmark: must be a mapping with scenes, planners, runs, time_limit")
        for k in suite:
            if k not in SUITE_KEYS:
                raise ConfigError(f"benchmark.{k}: unknown key; allowed: {', '.join(SUITE_KEYS)}")
        entries = suite.get("scenes") or []
        if not isinstance(entries, list) or not entries:
            raise ConfigError("benchmark.scenes: must be a non-empty list of scenes")
    else:
        suite, entries = {}, [{"name": path.stem, "config": str(path)}]
    scenes = []
    for i, entry in enumerate(entries):
        scene = _scene_entry(entry, i, path.parent)
        if scene is not None:
            if any(s["name"] == scene["name"] for s in scenes):
                raise ConfigError(
                    f"benchmark.scenes[{i}].name: {scene['name']!r} is used twice; names are unique"
                )
            scenes.append(scene)
    p = _Problems()

    def given(cli, key, default, **bounds):
        """The command line's value, else the suite's, else the default; checked."""
        value, where = (
            (cli, f"--{key.replace('_', '-')}")
            if cli is not None
            else (suite.get(key, default), f"benchmark.{key}")
        )
        return _number(p, where, value, **bounds)

    where = "--planners" if planners is not None else "benchmark.planners"
    chosen = planners if planners is not None else suite.get("planners", DEFAULT_PLANNERS)
    if not isinstance(chosen, (list, tuple)):
        raise ConfigError(f"{where}: {chosen!r} must be a list of planner names")
    out = {
        "planners": list(chosen),
        "runs": given(runs, "runs", 10, integer=True, lo=1, hi=100_000),
        "time_limit": given(time_limit, "time_limit", 5.0, positive=True, hi=MAX_TIME_LIMIT, unit=" seconds"),
        "experiments": list(suite.get("experiments") or EXPERIMENTS),
        "seed": given(None, "seed", 1, integer=True, lo=0, hi=2**31 - 1),
        "scenes": scenes,
    }
    if p.lines:
        raise ConfigError("; ".join(p.lines), p.lines)
    from ..planners import ANTIPODAL_PREFIX, PLANNERS, pipeline_names

    if not out["planners"]:
        raise ConfigError(f"{where}: empty; name at least one planner (or leave it out)")
    for name in out["planners"]:
        if name not in pipeline_names():
            raise ConfigError(
                f"{where}: {name!r} is not a planner; valid: {', '.join(sorted(PLANNERS))}, "
                f"and {ANTIPODAL_PREFIX}<name> for each of them but potential_bfs"
            )
    if len(set(out["planners"])) < len(out["planners"]):
        twice = next(n for n in out["planners"] if out["planners"].count(n) > 1)
        raise ConfigError(f"{where}: {twice!r} is named twice; name each planner once")
    for e in out["experiments"]:
        if e not in EXPERIMENTS:
            raise ConfigError(f"benchmark.experiments: {e!r} must be one of {', '.join(EXPERIMENTS)}")
    return out


#: A scene's name becomes part of its log files' names: letters, digits, ``_ . -``.
_SCENE_NAME = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_.-]{0,99}")
_SCENE_KEYS = {"name", "config", "set", "clutter", "coins"}
_KIND_KEYS = {"clutter": {"seed", "obstacles", "size"}, "coins": {"start"}}


def _scene_entry(entry, i: int, base: Path) -> dict | None:
    """One scene of a suite, checked: its keys, its one kind, its name."""
    key = f"benchmark.scenes[{i}]"
    if not isinstance(entry, dict):
        raise ConfigError(f"{key}: must be a mapping with config, clutter or coins")
    unknown = sorted(set(map(str, entry)) - _SCENE_KEYS)
    if unknown:
        raise ConfigError(f"{key}.{unknown[0]}: unknown key; allowed: {', '.join(sorted(_SCENE_KEYS))}")
    kinds = [k for k in ("config", "clutter", "coins") if k in entry]
    if len(kinds) != 1:
        raise ConfigError(f"{key}: needs exactly one of config, clutter or coins (has {len(kinds)})")
    for kind, allowed in _KIND_KEYS.items():
        opts = entry.get(kind)
        if kind in entry and opts is not None:
            bad = sorted(set(map(str, opts)) - allowed) if isinstance(opts, dict) else ["(not a mapping)"]
            if bad:
                raise ConfigError(f"{key}.{kind}: {bad[0]} is not an option; allowed: {sorted(allowed)}")
    scene = _scene_of(entry, key, base)
    if scene is not None and not _SCENE_NAME.fullmatch(str(scene["name"])):
        raise ConfigError(
            f"{key}.name: {scene['name']!r} must be 1-100 letters, digits, '_', '.' or '-' "
            "(it names the scene's log files), not starting with '.' or '-'"
        )
    return scene


def _scene_of(entry: dict, key: str, base: Path) -> dict | None:
    if "config" in entry:
        cpath = Path(entry["config"])
        cpath = cpath if cpath.is_absolute() else base / cpath
        raw = read_yaml(cpath)
        raw = json.loads(json.dumps(raw))
        _absolute_paths(raw, cpath.parent)
        raw.pop("output", None)
        for k, v in (entry.get("set") or {}).items():
            from ..config import set_key

            set_key(raw, k, v)
        parse_config(raw, path=cpath)  # bad scenes fail here, before any run
        return {"name": entry.get("name", cpath.stem), "raw": raw, "config_dir": str(cpath.parent)}
    if "clutter" in entry:
        opts = entry["clutter"] or {}
        p = _Problems()
        seed = _number(p, f"{key}.clutter.seed", opts.get("seed", 1), integer=True, lo=0, hi=2**31 - 1)
        count = _number(p, f"{key}.clutter.obstacles", opts.get("obstacles", 20), integer=True, lo=0, hi=1000)
        size = _number(p, f"{key}.clutter.size", opts.get("size", 320), integer=True, lo=160, hi=8192)
        if p.lines:
            raise ConfigError("; ".join(p.lines), p.lines)
        raw = clutter_scene(seed, count, size)
        return {
            "name": entry.get("name", f"clutter_{opts.get('obstacles', 20)}"),
            "raw": raw,
            "config_dir": None,
        }
    if "coins" in entry:
        try:
            from skimage import data
        except ImportError:
            return None  # the coins scene needs scikit-image
        img_dir = Path(tempfile.gettempdir()) / "omplgrasp-bench"
        img_dir.mkdir(exist_ok=True)
        img = img_dir / "coins.png"
        import cv2

        if not img.exists():
            cv2.imwrite(str(img), data.coins())
        raw = coins_scene(str(img), entry["coins"] or {})
        return {"name": entry.get("name", "coins"), "raw": raw, "config_dir": None}
    raise ConfigError(f"{key}: needs config, clutter or coins")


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
    import shapely
    from shapely import affinity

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
    from ..collision import GridCollider
    from ..problem import build_gripper, build_scene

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
