"""Invariants under fuzzing: random scenes, grippers and starts (hypothesis, seeded).

Whatever the scene, planning either raises one of the typed errors or returns
a result whose every grasp re-verifies as stable and collision-free, whose
path runs from the start to the best grasp with every checked state free by
FCL (independent of the grid), and which is the same for the same seed.  The
search is stopped by a count of termination calls, not the clock, so each
example does the same work on every machine.
"""

from __future__ import annotations

import copy
import math
import warnings

import numpy as np
import pytest
import shapely
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from ompl import base as ob
from shapely import affinity
from support import dense_collisions, dense_states, fcl_with_band

from omplgrasp.config import parse_config
from omplgrasp.errors import OmplgraspError
from omplgrasp.plan import run_problem, same_q, verify_path
from omplgrasp.problem import build_problem
from omplgrasp.warmup import warmup

STATUSES = {"exact_solution", "timeout", "exhausted", "infeasible"}
FUZZ = settings(
    max_examples=30,
    derandomize=True,  # seeded: the same examples on every run
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
    database=None,
)


@st.composite
def shapes(draw, h: int, w: int, small: float, large: float):
    kind = draw(st.sampled_from(["box", "disc", "hull"]))
    cx = draw(st.floats(0.1 * w, 0.9 * w))
    cy = draw(st.floats(0.1 * h, 0.9 * h))
    a = draw(st.floats(small, large))
    b = draw(st.floats(small, large))
    if kind == "box":
        g = shapely.box(cx - a / 2, cy - b / 2, cx + a / 2, cy + b / 2)
    elif kind == "disc":
        g = affinity.scale(shapely.Point(cx, cy).buffer(1.0, quad_segs=8), a / 2, b / 2)
    else:
        pts = draw(st.lists(st.tuples(st.floats(-1, 1), st.floats(-1, 1)), min_size=3, max_size=8))
        g = shapely.MultiPoint([(cx + a * u / 2, cy + b * v / 2) for u, v in pts]).convex_hull.buffer(0.6)
    return affinity.rotate(g, draw(st.floats(0, 180)), origin=(cx, cy))


@st.composite
def problems(draw):
    h = draw(st.integers(48, 96))
    w = draw(st.integers(48, 96))
    t = draw(st.floats(1.5, 5))
    length = draw(st.floats(4, 20))
    max_opening = draw(st.floats(4, 36))
    gripper = {
        "finger_length": length,
        "finger_thickness": t,
        "palm_thickness": draw(st.floats(1.5, 5)),
        "min_opening": draw(st.sampled_from([0.0, 0.25 * max_opening])),
        "max_opening": max_opening,
    }
    target = draw(shapes(h, w, 1.5, 30))
    obstacles = draw(st.lists(shapes(h, w, 2, 20), max_size=5))
    start = [
        draw(st.floats(0, w - 1)),
        draw(st.floats(0, h - 1)),
        draw(st.floats(-math.pi, math.pi)),
        draw(st.floats(gripper["min_opening"], max_opening)),
    ]
    return {
        "scene": {
            "polygons": {"shape": [h, w], "target": target.wkt, "obstacles": [o.wkt for o in obstacles]}
        },
        "gripper": gripper,
        # mostly a free start found by :func:`free_start`; else the drawn one, often invalid
        "start": start if draw(st.integers(0, 3)) == 3 else "free",
        "planner": {"name": "potential_bfs", "seed": draw(st.integers(1, 1000)), "time_limit": 60.0},
    }


@st.composite
def thick_problems(draw):
    """Thick fingers and palm (as a camera at fine resolution sees them) among
    debris of one to four cells, for either kind of planner."""
    h = draw(st.integers(110, 160))
    w = draw(st.integers(110, 160))
    t = draw(st.floats(6, 16))
    max_opening = draw(st.floats(16, 44))
    gripper = {
        "finger_length": draw(st.floats(16, 40)),
        "finger_thickness": t,
        "palm_thickness": draw(st.floats(6, 16)),
        "min_opening": 0.0,
        "max_opening": max_opening,
    }
    target = draw(shapes(h, w, 6, 0.8 * max_opening))
    debris = draw(
        st.lists(
            st.tuples(st.floats(0, w - 1), st.floats(0, h - 1), st.floats(0.6, 4.0)), min_size=4, max_size=30
        )
    )
    obstacles = [shapely.box(x, y, x + s, y + s) for x, y, s in debris]
    obstacles = [o for o in obstacles if o.distance(target) > 1.0]
    planner = draw(st.sampled_from(["potential_bfs", "potential_bfs", "rrtconnect"]))
    return {
        "scene": {
            "polygons": {"shape": [h, w], "target": target.wkt, "obstacles": [o.wkt for o in obstacles]}
        },
        "gripper": gripper,
        "start": "free",
        "planner": {"name": planner, "seed": draw(st.integers(1, 1000)), "time_limit": 60.0},
    }


def free_start(raw: dict) -> dict:
    """``raw`` with ``start: free`` replaced by the first collision-free one of
    a seeded sample of configurations (the drawn start kept if none is free)."""
    if raw["start"] != "free":
        return raw
    from omplgrasp.collision import GridCollider
    from omplgrasp.problem import build_gripper, build_scene

    raw = copy.deepcopy(raw)
    probe = parse_config({**raw, "start": None})
    scene, gripper = build_scene(probe), build_gripper(probe)
    h, w = scene.shape
    rng = np.random.default_rng(raw["planner"]["seed"])
    qs = rng.uniform(
        [0, 0, -math.pi, gripper.min_opening], [w - 1, h - 1, math.pi, gripper.max_opening], (400, 4)
    )
    free = np.flatnonzero(GridCollider(scene, gripper).codes(qs) == 0)
    raw["start"] = [float(v) for v in qs[free[0]]] if len(free) else [0.0, 0.0, 0.0, gripper.max_opening]
    return raw


def counted(n: int):
    """A termination condition that says stop at its n-th call (and after)."""
    calls = {"n": 0, "after": 0}

    def stop() -> bool:
        calls["n"] += 1
        if calls["n"] > n:
            calls["after"] += 1
        return calls["n"] >= n

    return stop, calls


def solve(raw, calls: int = 40):
    """(problem, result) or None when the config or scene is refused (typed error)."""
    try:
        cfg = parse_config(free_start(raw))
        problem = build_problem(cfg)
    except OmplgraspError as e:
        assert str(e) and "\n" not in str(e)
        return None
    stop, _ = counted(calls)
    return problem, run_problem(problem, cfg, termination=stop)


def check_result(problem, res) -> None:
    assert res.status in STATUSES
    if not res.solved:
        assert res.grasps == [] and len(res.path) == 0 and res.reason
        return
    h, w = problem.scene.shape
    for g in res.grasps:
        check = problem.checker.check(g.q)
        assert check.stable, (g.q, check.reason)
        assert problem.collider.is_free(g.q)
    path = np.asarray(res.path)
    assert same_q(path[0], problem.start)
    assert same_q(path[-1], res.grasps[0].q)
    assert ((path[:, 0] >= 0) & (path[:, 0] <= w - 1) & (path[:, 1] >= 0) & (path[:, 1] <= h - 1)).all()
    assert verify_path(problem, path) == -1
    # free at every half cell of footprint travel, on the grid and by FCL
    assert len(dense_collisions(problem, path, 0.5)) == 0
    fcl = fcl_with_band(problem)
    for q in dense_states(problem, path, 0.5):
        assert fcl.is_free((q[0] + 1.0, q[1] + 1.0, q[2], q[3])), tuple(q)


@pytest.fixture(scope="module", autouse=True)
def _kernels():
    warmup()


@FUZZ
@given(problems())
def test_random_problems_keep_the_invariants(raw):
    out = solve(raw)
    if out is not None:
        check_result(*out)


@settings(FUZZ, max_examples=20)
@given(thick_problems())
def test_thick_parts_among_debris_keep_the_invariants(raw):
    out = solve(raw, calls=200 if raw["planner"]["name"] == "potential_bfs" else 4000)
    if out is not None:
        check_result(*out)


@settings(FUZZ, max_examples=12)
@given(problems())
def test_same_seed_same_result(raw):
    first = solve(copy.deepcopy(raw))
    if first is None:
        return
    second = solve(copy.deepcopy(raw))
    a, b = first[1], second[1]
    assert (a.status, a.reason) == (b.status, b.reason)
    assert [g.q for g in a.grasps] == [g.q for g in b.grasps]
    assert np.array_equal(a.path, b.path)


@settings(FUZZ, max_examples=12)
@given(problems(), st.integers(1, 60))
def test_solve_stops_when_told(raw, n):
    """After the termination condition first says stop, the search asks once
    more at most and expands nothing more (the time it then takes is measured
    by benchmarks/termination.py)."""
    try:
        problem = build_problem(parse_config(free_start(raw)))
    except OmplgraspError:
        return
    from omplgrasp.planners import make_planner

    planner = make_planner("potential_bfs", problem.si, {"seed": 1})
    problem.ss.setPlanner(planner)
    stop, calls = counted(n)
    seen = {}

    def work() -> tuple:  # what the search did so far (its stats are up to date during a solve)
        st = planner.stats()
        return st["expansions"], st["evaluations"], st["local_closings"], len(planner.search_tree()[1])

    def watch() -> bool:
        done = stop()
        if done and not seen:
            seen["work"] = work()
        return done

    problem.ss.solve(ob.PlannerTerminationCondition(watch))
    assert calls["after"] <= 1
    if seen:
        assert work() == seen["work"]


def test_fuzz_scenes_are_not_all_refused():
    """The strategies make real problems: most examples plan, some find grasps."""
    from hypothesis import find

    solved = find(
        problems(),
        lambda raw: (out := solve(raw)) is not None and out[1].solved,
        settings=settings(FUZZ, max_examples=200),
    )
    assert solved["scene"]["polygons"]["target"]


# -- random values for the config's keys -------------------------------------------------------
KEYS = [
    "units",
    "scene.polygons.shape",
    "scene.polygons.target",
    "scene.polygons.obstacles",
    "scene.focus",
    "scene.exclude_contour",
    "scene.resolution_m",
    "scene.target",
    "scene.max_pixels",
    "gripper.finger_length",
    "gripper.finger_thickness",
    "gripper.palm_thickness",
    "gripper.min_opening",
    "gripper.max_opening",
    "gripper.face_points",
    "gripper.min_overlap",
    "gripper.finger_polygon",
    "fields.connectivity",
    "fields.alpha",
    "fields.beta",
    "start",
    "planner.name",
    "planner.time_limit",
    "planner.seed",
    "planner.params",
    "planner.orientations",
    "planner.goals",
    "output.json",
]
VALUES = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-5, 400),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=6),
    st.lists(st.one_of(st.integers(-5, 200), st.floats(-5, 200)), max_size=5),
    st.lists(st.lists(st.integers(0, 120), min_size=2, max_size=2), max_size=5),
    st.dictionaries(
        st.sampled_from(["select", "label", "point", "max_grasps", "range", "x"]), st.integers(-2, 50)
    ),
)
VALID = {
    "scene": {"polygons": {"shape": [90, 90], "target": [[35, 40], [55, 40], [55, 60], [35, 60]]}},
    "gripper": {
        "finger_length": 16,
        "finger_thickness": 3,
        "palm_thickness": 3,
        "min_opening": 0,
        "max_opening": 30,
    },
    "start": [45, 12, 0.0, 30],
    "planner": {"name": "potential_bfs", "time_limit": 5.0},
}


@settings(FUZZ, max_examples=150)
@given(st.lists(st.tuples(st.sampled_from(KEYS), VALUES), min_size=1, max_size=3))
def test_random_config_values_give_typed_errors_or_a_plan(changes):
    from omplgrasp.config import set_key
    from omplgrasp.errors import ConfigError

    raw = copy.deepcopy(VALID)
    try:
        for key, value in changes:
            set_key(raw, key, value)
        cfg = parse_config(raw)
    except ConfigError as e:
        assert e.problems and all(p and "\n" not in p for p in e.problems)
        return
    try:
        problem = build_problem(cfg)
    except OmplgraspError as e:
        assert str(e) and "\n" not in str(e)
        return
    stop, _ = counted(5)
    check_result(problem, run_problem(problem, cfg, termination=stop))


# -- render documents: a result of plan, then random values at the keys a picture reads ---------
DOC_KEYS = [
    ["scene"],
    ["scene", "shape"],
    ["scene", "focus_points"],
    ["gripper"],
    ["gripper", "friction"],
    ["stats"],
    ["stats", "time_s"],
    ["planner"],
    ["status"],
    ["reason"],
    ["start"],
    ["path"],
    ["path", 0],
    ["grasps"],
    ["grasps", 0],
    ["grasps", 0, "q"],
    ["grasps", 0, "fingers"],
    ["grasps", 0, "fingers", 0, 0],
    ["grasps", 0, "palm"],
    ["grasps", 0, "contacts"],
    ["grasps", 0, "contacts", 1, 0],
    ["grasps", 0, "quality"],
    ["grasps", 0, "focus_distance"],
    ["grasps", 0, "stable"],
]
DOC_VALUES = st.recursive(
    st.one_of(
        st.none(),
        st.booleans(),
        st.integers(-(2**70), 2**70),
        st.floats(allow_nan=True, allow_infinity=True),
        st.text(max_size=4),
    ),
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=3), inner, max_size=3),
    max_leaves=12,
)


@pytest.fixture(scope="module")
def box_document():
    from support import BOX_CONFIG

    from omplgrasp.plan import plan

    cfg = parse_config(BOX_CONFIG)
    return cfg, plan(cfg).to_dict()


def _set_at(doc, path, value) -> bool:
    """Set ``doc`` at ``path`` (keys and indices); False when the path is not there."""
    node = doc
    for part in path[:-1]:
        try:
            node = node[part]
        except (KeyError, IndexError, TypeError):
            return False
    if isinstance(node, dict) or (
        isinstance(node, list) and isinstance(path[-1], int) and path[-1] < len(node)
    ):
        node[path[-1]] = value
        return True
    return False


@settings(FUZZ, max_examples=150, suppress_health_check=list(HealthCheck))
@given(st.lists(st.tuples(st.sampled_from(range(len(DOC_KEYS))), DOC_VALUES), min_size=1, max_size=3))
def test_random_result_documents_are_drawn_or_refused_in_one_line(box_document, changes):
    from omplgrasp.errors import ConfigError
    from omplgrasp.problem import build_gripper, build_scene
    from omplgrasp.render import render_result
    from omplgrasp.resultdoc import check_result_doc

    cfg, original = box_document
    doc = copy.deepcopy(original)
    for i, value in changes:
        _set_at(doc, DOC_KEYS[i], value)
    try:
        check_result_doc("r.json", doc)
    except ConfigError as e:
        assert str(e).startswith("render: 'r.json': ") and str(e).isprintable()
        return
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no numpy warning either
        img = render_result(build_scene(cfg), build_gripper(cfg), doc, scale=1)
    assert img.ndim == 3 and img.dtype == np.uint8


# -- suite files: random values at the benchmark's keys -------------------------------------------
SUITE_VALUES = st.recursive(
    st.one_of(
        st.none(),
        st.booleans(),
        st.integers(-3, 30),
        st.floats(allow_nan=True, allow_infinity=True),
        st.sampled_from(["end_to_end", "approach", "rrtconnect", "potential_bfs", "paper_fig2.yaml", "a"]),
    ),
    lambda inner: (
        st.lists(inner, max_size=3) | st.dictionaries(st.text("abc._", max_size=4), inner, max_size=2)
    ),
    max_leaves=8,
)
SCENE_ENTRIES = st.dictionaries(
    st.sampled_from(["name", "config", "set", "clutter", "coins", "x"]), SUITE_VALUES, max_size=3
) | st.fixed_dictionaries(
    {
        "clutter": st.dictionaries(
            st.sampled_from(["seed", "obstacles", "size", "q"]), SUITE_VALUES, max_size=2
        )
    }
)
VALID_SCENES = st.sampled_from([{"clutter": {"obstacles": 2}}, {"config": "paper_fig2.yaml"}])
SUITES = st.fixed_dictionaries(
    {"scenes": st.lists(VALID_SCENES | SCENE_ENTRIES, min_size=1, max_size=2) | SUITE_VALUES},
    optional={
        k: SUITE_VALUES | st.lists(st.sampled_from(["end_to_end", "rrtconnect", "x"]), max_size=2)
        for k in ("planners", "runs", "time_limit", "experiments", "seed", "other")
    },
)


@settings(FUZZ, max_examples=120)
@given(SUITES)
def test_random_suite_files_are_read_or_refused_in_one_line(suite):
    import tempfile
    from pathlib import Path

    import yaml

    from omplgrasp.benchmark import EXPERIMENTS, load_suite
    from omplgrasp.errors import ConfigError

    root = Path(__file__).resolve().parents[1]
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "s.yaml"
        (Path(folder) / "paper_fig2.yaml").write_text(
            (root / "configs" / "paper_fig2.yaml").read_text().replace("../examples", str(root / "examples"))
        )
        path.write_text(yaml.safe_dump({"benchmark": suite}), encoding="utf-8")
        try:
            out = load_suite(path)
        except ConfigError as e:
            assert str(e) and str(e).isprintable() and e.problems
            return
    assert out["planners"] and all(isinstance(p, str) for p in out["planners"])
    assert isinstance(out["runs"], int) and out["runs"] >= 1 and out["time_limit"] > 0
    assert out["experiments"] and set(out["experiments"]) <= set(EXPERIMENTS)
    assert out["scenes"] and all(
        isinstance(s["name"], str) and isinstance(s["raw"], dict) for s in out["scenes"]
    )


# -- library arrays: random arrays as the scene's image or masks ----------------------------------
ARRAY_DTYPES = st.sampled_from([np.bool_, np.uint8, np.uint16, np.int32, np.int64, np.float32, np.float64])


@st.composite
def scene_arrays(draw):
    from hypothesis.extra import numpy as hnp

    shape = draw(
        st.sampled_from(
            [(0, 0), (5,), (1, 1), (3, 40), (40, 40), (40, 48, 1), (40, 48, 3), (40, 48, 4), (2, 3, 5)]
        )
    )
    dtype = draw(ARRAY_DTYPES)
    if draw(st.booleans()):  # a box on a background, so that some arrays make a scene
        a = np.zeros(shape, dtype)
        if a.ndim >= 2 and a.shape[0] >= 40:
            a[15:26, 18:30] = 1 if dtype is np.bool_ else draw(st.sampled_from([1, 200]))
        return a
    return draw(
        hnp.arrays(dtype, shape, elements={"allow_nan": True} if dtype in (np.float32, np.float64) else None)
    )


@settings(FUZZ, max_examples=120)
@given(
    key=st.sampled_from(["image", "target_mask"]),
    first=scene_arrays(),
    second=st.none() | scene_arrays(),
)
def test_random_arrays_give_typed_errors_or_a_valid_plan(key, first, second):
    scene = {key: first}
    if second is not None:
        scene["obstacle_mask" if key == "target_mask" else "target_mask"] = second
    raw = {
        "scene": scene,
        "gripper": {
            "finger_length": 6,
            "finger_thickness": 2,
            "palm_thickness": 2,
            "min_opening": 0,
            "max_opening": 14,
        },
        "start": "auto",
        "planner": {"name": "potential_bfs", "seed": 1, "time_limit": 60.0},
    }
    if key == "image":
        raw["scene"]["segmentation"] = {"min_area": 1}
    import warnings

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error", RuntimeWarning)  # no overflow on the way to a gray image
            cfg = parse_config(raw)
            problem = build_problem(cfg)
    except OmplgraspError as e:
        assert str(e) and str(e).isprintable()
        return
    stop, _ = counted(5)
    check_result(problem, run_problem(problem, cfg, termination=stop))


def test_an_image_of_huge_floats_is_made_gray_without_overflow():
    from omplgrasp.imageio import to_gray8

    img = np.zeros((4, 4, 3))
    img[0, 0] = 1e308
    img[1, 1] = -1e308
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        gray = to_gray8(img)
    assert gray[0, 0] == 255 and gray[1, 1] == 0 and gray[2, 2] == 128
