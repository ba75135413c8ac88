"""Benchmark planners with ``ompl.tools.Benchmark``.

Two experiments per scene:

* ``end_to_end``: time to the first stable, reachable grasp -- the paper's
  one-phase planner against the classical two-phase pipeline (grasp
  enumeration, then each OMPL planner to the pre-grasps, then closing);
* ``approach``: the motion alone, start to the pre-grasps of the enumerated
  grasps, the same for every OMPL planner (path length, time, states,
  validity checks).

A *unit* is one scene x planner x experiment, run in a fresh process (so
that OMPL's random seed is set before its first sampler, and serial,
parallel and distributed runs give the same results for the same seeds).
Each unit writes an OMPL ``.log``; the wheel's own
``ompl_benchmark_statistics`` turns the logs into one SQLite database that
Planner Arena opens, and the extra run properties (grasp found, grasp
stable, focus distance, time to first grasp, validity checks, and the
overlap and quality of the run's best grasp: ``overlap``, ``epsilon``,
``robust``, ``force_closure``) are added as columns of its ``runs`` table,
keyed by run.

The best grasp of an end-to-end run is the first of the planner's grasps,
the one ``grasp_stable`` and ``focus_distance`` describe.  Its quality is
measured after the run (outside OMPL's clock) with a
:class:`~omplgrasp.quality.QualityModel` of the run's problem checker and the
scene's ``quality`` settings, seeded with the run's seed (the suite's seed
plus the run's index, the seed the paper's planner runs with), so the numbers
are those :func:`omplgrasp.plan` reports for that grasp with that
``planner.seed``.  The quality columns are NULL when the run found no grasp
or its grasp fails the re-check; ``robust`` is also NULL with
``quality.samples: 0``.  Every :func:`run_suite` writes a new database;
:func:`add_extras` adds the columns a database lacks, and the summaries read
a database without them (say, from an older version) with "-" for the
missing medians.
"""

from __future__ import annotations

import json
import math
import os
import re
import sqlite3
import statistics
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor, as_completed
from pathlib import Path

import numpy as np

from .config import MAX_TIME_LIMIT, _number, _Problems, parse_config, read_yaml
from .errors import ConfigError

__all__ = ["load_suite", "run_unit", "run_suite", "summarize", "DEFAULT_PLANNERS"]

# PRM, the fifth of the issue's list, hangs in the wheel with a Python
# validity checker (see omplgrasp.planners); KPIECE1 takes its place.
DEFAULT_PLANNERS = ["potential_bfs", "rrtstar", "rrtconnect", "kpiece1", "bitstar"]
EXPERIMENTS = ("end_to_end", "approach")
SUITE_KEYS = ("planners", "runs", "time_limit", "experiments", "seed", "scenes")
EXTRA_COLUMNS = {
    "grasp_found": "INTEGER",
    "grasp_stable": "INTEGER",
    "focus_distance": "REAL",
    "time_to_first_grasp": "REAL",
    "validity_checks": "INTEGER",
    # the best grasp of the run (NULL without one): overlap (cells) and quality
    "overlap": "REAL",
    "epsilon": "REAL",
    "robust": "REAL",
    "force_closure": "INTEGER",
}


# -- suites ------------------------------------------------------------------------
def load_suite(path: str | os.PathLike, *, planners=None, runs=None, time_limit=None) -> dict:
    """A suite from a suite file (top-level ``benchmark:``) or a single config.

    Each scene becomes a raw config (paths resolved) with a name; generated
    scenes (``clutter``, ``coins``) are built here.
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

    out = {
        "planners": list(planners or suite.get("planners", DEFAULT_PLANNERS)),
        "runs": given(runs, "runs", 10, integer=True, lo=1, hi=100_000),
        "time_limit": given(time_limit, "time_limit", 5.0, positive=True, hi=MAX_TIME_LIMIT, unit=" seconds"),
        "experiments": list(suite.get("experiments") or EXPERIMENTS),
        "seed": given(None, "seed", 1, integer=True, lo=0, hi=2**31 - 1),
        "scenes": scenes,
    }
    if p.lines:
        raise ConfigError("; ".join(p.lines), p.lines)
    from .planners import PLANNERS

    if not out["planners"]:
        raise ConfigError("benchmark.planners: empty; name at least one planner (or leave the key out)")
    for name in out["planners"]:
        if name not in PLANNERS:
            raise ConfigError(
                f"benchmark.planners: {name!r} is not a planner; valid: {', '.join(sorted(PLANNERS))}"
            )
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
            from .config import set_key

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
    from .collision import GridCollider
    from .problem import build_gripper, build_scene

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


# -- one unit (in its own process) ------------------------------------------------------
def _unit_main(unit: dict) -> dict:
    from ompl import util as ou

    ou.setLogLevel(ou.LOG_ERROR)
    ou.RNG.setSeed(max(1, int(unit["seed"])))  # first thing: before any OMPL sampler exists
    from ompl import tools as ot

    from .planners import PLANNERS, PotentialBestFirst, make_pipeline, make_planner
    from .problem import build_problem
    from .warmup import warmup

    warmup()
    raw = json.loads(json.dumps(unit["raw"]))
    raw.setdefault("planner", {})["time_limit"] = unit["time_limit"]
    cfg = parse_config(raw)
    name, experiment = unit["planner"], unit["experiment"]
    problem = build_problem(cfg, graspable_contour=name == "potential_bfs" and experiment == "end_to_end")
    extras: list[dict] = []
    if experiment == "end_to_end":
        ss = problem.ss
    else:
        from ompl import geometric as og

        from .candidates import enumerate_grasps
        from .ompl.goal import PathLengthObjective, pregrasp_goal

        cands = enumerate_grasps(problem.checker, problem.fields.focus)
        if not cands:
            return {"log": None, "extras": [], "skipped": "no stable grasp to approach"}
        ss = og.SimpleSetup(problem.si)
        ss.setStartState(problem.state(problem.start))
        ss.setGoal(pregrasp_goal(problem.si, problem.grasp_space, [c.pregrasp for c in cands[:50]]))
        kind = PLANNERS[name].objective
        objective = None
        if kind == "python":
            objective = PathLengthObjective(problem.si)
        elif kind == "cpp":
            from ompl import base as ob

            objective = ob.PathLengthOptimizationObjective(problem.si)
        if objective is not None:
            ss.setOptimizationObjective(objective)
    bench = ot.Benchmark(ss, experiment_name(unit))
    bench.addExperimentParameter("fields_s", "REAL", f"{problem.fields.time_s:.6f}")
    run_index = [0]
    checks = [0]

    def allocate(si):
        if experiment == "end_to_end":
            return make_pipeline(name, si, {} if name != "potential_bfs" else {"seed": unit["seed"]})
        return make_planner(name, si, {})

    def pre(planner):
        checks[0] = problem.validity.checks
        if isinstance(planner, PotentialBestFirst):
            planner.reseed(unit["seed"] + run_index[0])

    def post(planner, run):
        seed = unit["seed"] + run_index[0]  # the run's seed (the paper's planner's, see pre)
        run_index[0] += 1
        extra = {"validity_checks": problem.validity.checks - checks[0]}
        if experiment == "end_to_end":
            st = planner.stats()
            found = planner.grasps()
            check = problem.checker.check(found[0].q) if found else None
            stable = check is not None and check.stable
            extra.update(
                grasp_found=int(bool(found)),
                grasp_stable=int(stable),
                focus_distance=found[0].focus_distance if found else None,
                time_to_first_grasp=(problem.fields.time_s + st["first_grasp_s"])
                if st.get("first_grasp_s") is not None
                else None,
            )
            extra["validity_checks"] += int(st.get("validity_checks", 0)) if name == "potential_bfs" else 0
            extra.update(_best_grasp_quality(problem, cfg, check if stable else None, seed))
        extras.append(extra)

    bench.addPlannerAllocator(allocate)
    bench.setPreRunEvent(pre)
    bench.setPostRunEvent(post)
    req = ot.Request(
        maxTime=float(unit["time_limit"]),
        maxMem=8192.0,
        runCount=int(unit["runs"]),
        displayProgress=False,
        saveConsoleOutput=False,
    )
    bench.benchmark(req)
    with tempfile.TemporaryDirectory() as tmp:
        log = Path(tmp) / "unit.log"
        bench.saveResultsToFile(str(log))
        text = log.read_text()
    return {"log": text, "extras": extras, "skipped": None}


def _best_grasp_quality(problem, cfg, check, seed: int) -> dict:
    """The ``overlap``, ``epsilon``, ``robust`` and ``force_closure`` columns of a run
    whose best grasp re-checked as ``check`` (a stable :class:`~omplgrasp.grasp.GraspCheck`,
    or None: all NULL): measured as :func:`omplgrasp.plan` measures it, with
    ``planner.seed = seed``."""
    if check is None:
        return {"overlap": None, "epsilon": None, "robust": None, "force_closure": None}
    from .quality import QualityModel

    q = cfg.quality
    model = QualityModel(
        problem.checker, noise_xy=q.noise_xy, noise_theta=q.noise_theta, samples=q.samples, seed=seed
    )
    quality = model.measure(check)
    return {
        "overlap": _real(check.overlap),
        "epsilon": float(quality.epsilon),
        "robust": None if quality.robust is None else float(quality.robust),
        "force_closure": int(quality.force_closure),
    }


def _real(v) -> float | None:
    """A finite float, or None (NULL in the database, null in JSON)."""
    v = float(v)
    return v if math.isfinite(v) else None


def experiment_name(unit: dict) -> str:
    """``scene.experiment.planner``: one OMPL experiment per unit."""
    return f"{unit['scene']}.{unit['experiment']}.{unit['planner']}"


def run_unit(unit: dict) -> dict:
    """Run one unit in a fresh Python process; returns its log text and extras."""
    proc = subprocess.run(
        [sys.executable, "-m", "omplgrasp.benchmark", "--unit", json.dumps(unit)],
        capture_output=True,
        text=True,
        check=False,
    )
    lines = [line for line in proc.stdout.splitlines() if line.startswith("{")]
    if proc.returncode != 0 or not lines:
        tail = (proc.stderr.strip().splitlines() or ["no output"])[-1]
        return {"log": None, "extras": [], "skipped": f"unit failed (exit {proc.returncode}): {tail}", **unit}
    out = json.loads(lines[-1])
    out.update(unit)
    return out


def units_of(suite: dict) -> list[dict]:
    units = []
    for scene in suite["scenes"]:
        for experiment in suite["experiments"]:
            for planner in suite["planners"]:
                if experiment == "approach" and planner == "potential_bfs":
                    continue  # the paper's planner has no pre-grasp goal: it finds its grasps
                units.append(
                    {
                        "scene": scene["name"],
                        "raw": scene["raw"],
                        "planner": planner,
                        "experiment": experiment,
                        "runs": suite["runs"],
                        "time_limit": suite["time_limit"],
                        "seed": suite["seed"],
                    }
                )
    return units


def run_suite(
    suite: dict,
    out_dir: str | os.PathLike,
    *,
    jobs: int = 1,
    executor: str = "local",
    scheduler: str | None = None,
    progress=None,
) -> dict:
    """Run every unit, merge the logs into ``out_dir/benchmark.db``; returns the summary."""
    out = Path(out_dir)
    (out / "logs").mkdir(parents=True, exist_ok=True)
    units = units_of(suite)
    results = _execute(units, jobs=jobs, executor=executor, scheduler=scheduler, progress=progress)
    results.sort(key=lambda r: (r["scene"], r["experiment"], r["planner"]))
    logs = []
    for r in results:
        if r["log"]:
            p = out / "logs" / f"{r['scene']}.{r['experiment']}.{r['planner']}.log"
            p.write_text(r["log"])
            logs.append(p)
    db = out / "benchmark.db"
    if db.exists():
        db.unlink()
    if logs:
        subprocess.run(
            [sys.executable, "-m", "ompl.ompl_benchmark_statistics", *map(str, logs), "-d", str(db)],
            check=True,
            capture_output=True,
        )
        add_extras(db, results)
    summary = summarize(db, results) if logs else {"rows": [], "skipped": []}
    summary["skipped"] = [
        f"{r['scene']} {r['experiment']} {r['planner']}: {r['skipped']}" for r in results if r.get("skipped")
    ]
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    if logs:
        plot(db, out)
    return summary


def _execute(units, *, jobs, executor, scheduler, progress) -> list[dict]:
    results = []
    tick = progress or (lambda done, total, unit: None)
    if executor == "dask":
        from dask.distributed import Client
        from dask.distributed import as_completed as dask_completed

        client = Client(scheduler) if scheduler else Client(processes=False)
        try:
            futures = [client.submit(run_unit, u, pure=False) for u in units]
            for i, fut in enumerate(dask_completed(futures), 1):
                r = fut.result()
                results.append(r)
                tick(i, len(units), r)
        finally:
            client.close()
        return results
    with ThreadPoolExecutor(max_workers=max(1, jobs)) as pool:
        futures = [pool.submit(run_unit, u) for u in units]
        for i, fut in enumerate(as_completed(futures), 1):
            r = fut.result()
            results.append(r)
            tick(i, len(units), r)
    return results


# -- the database ------------------------------------------------------------------------------
def add_extras(db: Path, results: list[dict]) -> None:
    """Add the extra run properties as columns of the ``runs`` table, keyed by run
    (experiment, planner, and run order within them)."""
    con = sqlite3.connect(db)
    try:
        cols = {row[1] for row in con.execute("PRAGMA table_info(runs)")}
        for name, kind in EXTRA_COLUMNS.items():
            if name not in cols:
                con.execute(f"ALTER TABLE runs ADD COLUMN {name} {kind}")
        for r in results:
            if not r.get("log"):
                continue
            exp = experiment_name(r)
            rows = con.execute(
                "SELECT runs.id FROM runs JOIN experiments ON runs.experimentid = experiments.id "
                "JOIN plannerConfigs ON runs.plannerid = plannerConfigs.id "
                "WHERE experiments.name = ? ORDER BY runs.id",
                (exp,),
            ).fetchall()
            for (run_id,), extra in zip(rows, r["extras"]):
                sets = ", ".join(f"{k} = ?" for k in extra)
                con.execute(f"UPDATE runs SET {sets} WHERE id = ?", (*extra.values(), run_id))
        con.commit()
    finally:
        con.close()


def _runs(db: Path) -> list[dict]:
    con = sqlite3.connect(db)
    con.row_factory = sqlite3.Row
    try:
        rows = con.execute(
            "SELECT experiments.name AS experiment, plannerConfigs.name AS planner, runs.* FROM runs "
            "JOIN experiments ON runs.experimentid = experiments.id "
            "JOIN plannerConfigs ON runs.plannerid = plannerConfigs.id ORDER BY runs.id"
        ).fetchall()
        return [dict(r) for r in rows]
    finally:
        con.close()


def _median(values):
    values = [v for v in values if v is not None and not (isinstance(v, float) and math.isnan(v))]
    return statistics.median(values) if values else None


def _grasp_medians(ok: list[dict]) -> dict:
    """Median ``epsilon``, ``robust`` and ``overlap`` of the best grasps of the
    successful runs (None where no run has the value, or the database lacks the column)."""
    return {
        "median_epsilon": _median([r.get("epsilon") for r in ok]),
        "median_robust": _median([r.get("robust") for r in ok]),
        "median_overlap": _median([r.get("overlap") for r in ok]),
    }


def summarize(db: Path, results: list[dict] | None = None) -> dict:
    """Per experiment kind and planner: success %, median time, path length,
    focus distance, time to the first grasp, and the median epsilon, robust
    and overlap of the best grasp (end-to-end runs; None for the approach)."""
    groups: dict[tuple, list[dict]] = {}
    for r in _runs(db):
        kind = r["experiment"].split(".")[-2]
        groups.setdefault((kind, _short(r["planner"])), []).append(r)
    rows = []
    for (kind, planner), runs in sorted(groups.items()):
        ok = [r for r in runs if (r.get("grasp_stable") if kind == "end_to_end" else r.get("solved"))]
        rows.append(
            {
                "experiment": kind,
                "planner": planner,
                "runs": len(runs),
                "success_pct": 100.0 * len(ok) / len(runs),
                "median_time_s": _median([r["time"] for r in runs]),
                "median_first_grasp_s": _median([r.get("time_to_first_grasp") for r in ok]),
                "median_path_length": _median([r.get("solution_length") for r in ok]),
                "median_focus_distance": _median([r.get("focus_distance") for r in ok]),
                **_grasp_medians(ok),
            }
        )
    return {"rows": rows}


def scene_table(db: Path) -> list[dict]:
    """Per scene and planner of the end-to-end experiment: success %, median
    time to the first stable grasp, median focus distance of its grasp and
    the median epsilon, robust and overlap of the best grasp."""
    groups: dict[tuple, list[dict]] = {}
    for r in _runs(db):
        scene, kind, _ = r["experiment"].rsplit(".", 2)
        if kind == "end_to_end":
            groups.setdefault((scene, _short(r["planner"])), []).append(r)
    rows = []
    for (scene, planner), runs in groups.items():
        ok = [r for r in runs if r.get("grasp_stable")]
        rows.append(
            {
                "scene": scene,
                "planner": planner,
                "success_pct": 100.0 * len(ok) / len(runs),
                "median_first_grasp_s": _median([r.get("time_to_first_grasp") for r in ok]),
                "median_focus_distance": _median([r.get("focus_distance") for r in ok]),
                **_grasp_medians(ok),
            }
        )
    return rows


def format_scene_table(rows: list[dict]) -> str:
    """Two blocks, a row per scene and a column per planner: the first stable
    grasp (median time / success / focus distance), then the quality of the
    best grasp (median epsilon / robust / overlap)."""
    planners = sorted({r["planner"] for r in rows}, key=lambda p: (not p.startswith("Potential"), p))
    scenes = list(dict.fromkeys(r["scene"] for r in rows))
    cell = {(r["scene"], r["planner"]): r for r in rows}
    head = f"{'scene':12} " + " ".join(f"{p[:22]:>22}" for p in planners)

    def f(v, fmt):
        return "-" if v is None else format(v, fmt)

    blocks = (
        (
            "first stable grasp: median s / success % / median focus distance (cells)",
            lambda r: (
                f"{f(r['median_first_grasp_s'], '.3f')} / {r['success_pct']:.0f} / "
                f"{f(r['median_focus_distance'], 'g')}"
            ),
        ),
        (
            "best grasp: median epsilon / median robust / median overlap (cells)",
            lambda r: (
                f"{f(r.get('median_epsilon'), '.4f')} / {f(r.get('median_robust'), '.2f')} / "
                f"{f(r.get('median_overlap'), '.1f')}"
            ),
        ),
    )
    lines = []
    for title, text in blocks:
        if lines:
            lines.append("")
        lines += [title, head]
        for sc in scenes:
            parts = [f"{'-' if cell.get((sc, p)) is None else text(cell[(sc, p)]):>22}" for p in planners]
            lines.append(f"{sc:12} " + " ".join(parts))
    return "\n".join(lines)


def _short(planner: str) -> str:
    return planner.removeprefix("geometric_")


def format_summary(summary: dict) -> str:
    head = (
        f"{'experiment':11} {'planner':34} {'runs':>4} {'success':>8} {'time s':>8} {'1st grasp s':>11} "
        f"{'path len':>9} {'focus d':>8} {'epsilon':>8} {'robust':>6} {'overlap':>7}"
    )
    lines = [head, "-" * len(head)]

    def f(v, fmt):
        return "-" if v is None else format(v, fmt)

    for r in summary["rows"]:
        lines.append(
            f"{r['experiment']:11} {r['planner'][:34]:34} {r['runs']:>4} {r['success_pct']:>7.0f}% "
            f"{f(r['median_time_s'], '.3f'):>8} {f(r['median_first_grasp_s'], '.3f'):>11} "
            f"{f(r['median_path_length'], '.1f'):>9} {f(r['median_focus_distance'], '.1f'):>8} "
            f"{f(r.get('median_epsilon'), '.4f'):>8} {f(r.get('median_robust'), '.2f'):>6} "
            f"{f(r.get('median_overlap'), '.1f'):>7}"
        )
    for s in summary.get("skipped", []):
        lines.append(f"skipped: {s}")
    return "\n".join(lines)


def plot(db: Path, out: Path) -> list[Path]:
    """Box plots of the time to the first grasp and of path length, bars of success."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    runs = _runs(db)
    written = []
    for kind, metric, label in (
        ("end_to_end", "time_to_first_grasp", "time to the first stable grasp (s)"),
        ("end_to_end", "solution_length", "path length (space distance)"),
        ("approach", "time", "approach planning time (s)"),
        ("approach", "solution_length", "approach path length (space distance)"),
    ):
        data: dict[str, list[float]] = {}
        for r in runs:
            if (
                r["experiment"].split(".")[-2] == kind
                and r.get(metric) is not None
                and (r.get("grasp_stable") if kind == "end_to_end" else r.get("solved"))
            ):
                data.setdefault(_short(r["planner"]), []).append(float(r[metric]))
        if not data:
            continue
        names = sorted(data)
        fig, ax = plt.subplots(figsize=(max(5, 1.6 * len(names)), 4))
        ax.boxplot([data[n] for n in names], tick_labels=[_wrap(n) for n in names])
        ax.tick_params(axis="x", labelsize=8)
        ax.set_ylabel(label)
        if metric.startswith("time"):
            ax.set_yscale("log")
        ax.set_title(f"{kind.replace('_', ' ')}: successful runs, all scenes", fontsize=9)
        fig.tight_layout()
        p = out / f"{kind}_{metric}.png"
        fig.savefig(p, dpi=110)
        plt.close(fig)
        written.append(p)
    summary = summarize(db)
    for kind in EXPERIMENTS:
        rows = [r for r in summary["rows"] if r["experiment"] == kind]
        if not rows:
            continue
        fig, ax = plt.subplots(figsize=(max(5, 1.6 * len(rows)), 3.5))
        ax.bar([_wrap(r["planner"]) for r in rows], [r["success_pct"] for r in rows], color="tab:green")
        ax.tick_params(axis="x", labelsize=8)
        ax.set_ylim(0, 100)
        ax.set_ylabel("success (%)")
        ax.set_title(
            f"{kind.replace('_', ' ')}: runs that ended in a "
            f"{'stable grasp' if kind == 'end_to_end' else 'pre-grasp'}",
            fontsize=9,
        )
        fig.tight_layout()
        p = out / f"{kind}_success.png"
        fig.savefig(p, dpi=110)
        plt.close(fig)
        written.append(p)
    return written


def _wrap(name: str) -> str:
    """Planner names on two lines under a plot: the planner, then its inner planner or parameters."""
    return name.replace("[", "\n[")


# -- command line -------------------------------------------------------------------------------------
def run_benchmark_cli(args, say) -> int:
    planners = [p.strip() for p in args.planners.split(",")] if args.planners else None
    suite = load_suite(args.config, planners=planners, runs=args.runs, time_limit=args.time_limit)
    if getattr(args, "overrides", None):
        from .config import apply_override

        for scene in suite["scenes"]:
            for item in args.overrides:
                apply_override(scene["raw"], item)
    _output_folder(args.out)
    if not isinstance(args.jobs, int) or args.jobs < 1:
        raise ConfigError(f"--jobs: {args.jobs!r} must be a whole number >= 1")
    n = len(units_of(suite))
    say(
        f"{len(suite['scenes'])} scenes x {len(suite['planners'])} planners x {suite['runs']} runs "
        f"({n} units, {args.jobs} jobs)"
    )
    bar = _progress_bar(n, quiet=args.quiet)
    t0 = time.perf_counter()
    summary = run_suite(
        suite, args.out, jobs=args.jobs, executor=args.executor, scheduler=args.scheduler, progress=bar
    )
    if hasattr(bar, "close"):
        bar.close()
    print(format_summary(summary))
    db = Path(args.out) / "benchmark.db"
    if db.exists():
        print()
        print(format_scene_table(scene_table(db)))
    say(
        f"wrote {Path(args.out) / 'benchmark.db'} (open it in Planner Arena) and plots in {args.out}; "
        f"{time.perf_counter() - t0:.0f} s"
    )
    return 0


def _output_folder(out: str) -> None:
    """Make the benchmark's output folder, or a one-line :class:`OutputError`
    (a regular file, a folder under a file, no permission)."""
    from .errors import OutputError

    path = Path(out)
    if path.exists() and not path.is_dir():
        raise OutputError(f"--out: {out!r} is not a folder; give a folder for the logs, database and plots")
    try:
        path.mkdir(parents=True, exist_ok=True)
        (path / "logs").mkdir(exist_ok=True)
    except OSError as exc:
        raise OutputError(f"--out: cannot make the folder {out!r} ({exc.strerror}); choose another") from None
    if not os.access(path, os.W_OK | os.X_OK):
        raise OutputError(f"--out: {out!r} is not a folder you can write to; choose another")


def _progress_bar(total: int, *, quiet: bool):
    if quiet or not sys.stderr.isatty():
        return lambda done, total, unit: None
    from tqdm import tqdm

    bar = tqdm(total=total, unit="unit", file=sys.stderr)

    class Tick:
        def __call__(self, done, total_, unit):
            bar.set_postfix_str(f"{unit['scene']} {unit['planner']}", refresh=False)
            bar.update(1)

        def close(self):
            bar.close()

    return Tick()


def _main() -> None:
    import argparse

    ap = argparse.ArgumentParser(description="run one benchmark unit (internal)")
    ap.add_argument("--unit", required=True)
    args = ap.parse_args()
    out = _unit_main(json.loads(args.unit))
    sys.stdout.write(json.dumps(out) + "\n")
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(0)


if __name__ == "__main__":
    _main()
