"""Invariants under fuzzing for the navigation-guided search and the warm plan's shortcuts.

* ``planner.params.potential: navigation`` and ``combined`` on random scenes,
  grippers and starts (the strategies of :mod:`test_fuzz`): every returned grasp
  stable by the project's checker and free by FCL, the path in bounds and free by
  FCL at every quarter cell of footprint travel; also on narrow targets in
  pockets only narrower openings reach into (:func:`pocket_problems`: the layered
  bitmap, the descents, the gathering after ``planner.stop: converged``, custom
  fingers, ``quality.rank``);
* the gripper data shared by equal grippers and the memoised kernel entry
  points: two grippers planned alternately in one process give what each gives
  with those caches cleared;
* the swept-hull early-out (clearance discs) answers as the plain row scan on
  random hulls and grids.

Searches stop by a count of termination calls, never the clock; hypothesis is seeded.
"""

from __future__ import annotations

import copy
import math

import numba
import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st
from shapely import affinity
from support import fcl_collisions
from test_fuzz import FUZZ, check_result, counted, free_start, problems, solve, thick_problems

from omplgrasp import gripper as gripper_module
from omplgrasp import raster
from omplgrasp.config import parse_config
from omplgrasp.errors import OmplgraspError
from omplgrasp.plan import run_problem
from omplgrasp.problem import build_problem


def guided(raw: dict, potential: str, extra: dict | None = None) -> dict:
    raw = copy.deepcopy(raw)
    raw["planner"]["name"] = "potential_bfs"
    raw["planner"]["params"] = {"potential": potential, **(extra or {})}
    return raw


def check_fine(problem, res) -> None:
    """:func:`test_fuzz.check_result`, and FCL at every quarter cell of footprint travel."""
    check_result(problem, res)
    if res.solved:
        assert fcl_collisions(problem, np.asarray(res.path), 0.25) == []


@st.composite
def guided_problems(draw, base=problems):
    raw = draw(base())
    extra = {}
    if draw(st.booleans()):
        extra["nav_orientations"] = draw(st.sampled_from([16, 36, 72]))
    if draw(st.integers(0, 3)) == 0:
        extra["nav_exhaust"] = True
    if draw(st.integers(0, 3)) == 0:
        extra["nav_whole_cells"] = True
    return guided(raw, draw(st.sampled_from(["navigation", "combined"])), extra)


def guided_property(base, examples: int, calls: int):
    """A property: ``examples`` guided problems drawn from ``base``, each search stopped
    at its ``calls``-th termination call, keep the invariants (:func:`check_fine`)."""

    @settings(FUZZ, max_examples=examples)
    @given(guided_problems(base))
    def prop(raw):
        out = solve(raw, calls=calls)
        if out is not None:
            check_fine(*out)

    return prop


test_guided_search_on_random_problems_keeps_the_invariants = guided_property(problems, 30, 200)
test_guided_search_among_debris_keeps_the_invariants = guided_property(thick_problems, 10, 300)
test_guided_search_on_many_random_problems_keeps_the_invariants = pytest.mark.slow(
    guided_property(problems, 200, 400)
)
test_guided_search_among_much_debris_keeps_the_invariants = pytest.mark.slow(
    guided_property(thick_problems, 60, 600)
)


@st.composite
def pocket_problems(draw):
    """A narrow target at the bottom of a U-shaped pocket, turned at random: its side
    walls a finger and a little more from the target, so that only openings below the
    transit one reach in (the transit opening joins no goal there: the layered bitmap),
    its floor too near for a finger; specks of debris.  Default or custom fingers
    (``finger_polygon``), ``quality.rank`` focus, ``epsilon`` or ``robust``, and
    ``planner.stop: converged`` (the descents and the gathering)."""
    n = draw(st.integers(80, 120))
    t, top = draw(st.floats(1.5, 5)), draw(st.floats(12, 36))
    length = draw(st.floats(8, 24))
    a = draw(st.floats(1.0, top / 4))  # the target's half width
    g = t + draw(st.floats(0.8, top / 2 - a - 0.5))  # the side walls' gap
    below, wall, tall = (
        draw(st.floats(1.0, max(1.1, t - 0.2))),
        draw(st.floats(2, 6)),
        draw(st.floats(3, 0.8 * length)),
    )
    cx, cy = draw(st.floats(0.3 * n, 0.7 * n)), draw(st.floats(0.3 * n, 0.7 * n))
    target = shapely.box(cx - a, cy, cx + a, cy + tall)
    side = tall + draw(st.floats(1, 4))  # the target wholly inside
    walls = [
        shapely.box(cx - a - g - wall, cy - below, cx - a - g, cy + side),
        shapely.box(cx + a + g, cy - below, cx + a + g + wall, cy + side),
        shapely.box(cx - a - g - wall, cy - below - wall, cx + a + g + wall, cy - below),
    ]
    turn = draw(st.floats(0, 360))
    target, walls = (affinity.rotate(o, turn, origin=(cx, cy)) for o in (target, shapely.unary_union(walls)))
    specks = draw(
        st.lists(st.tuples(st.floats(0, n - 1), st.floats(0, n - 1), st.floats(0.6, 3.0)), max_size=10)
    )
    debris = [b for b in (shapely.box(x, y, x + s, y + s) for x, y, s in specks) if b.distance(target) > 1.0]
    gripper = {
        "finger_length": length,
        "finger_thickness": t,
        "palm_thickness": draw(st.floats(1.5, 5)),
        "min_opening": draw(st.sampled_from([0.0, 0.0, 0.25 * top])),
        "max_opening": top,
    }
    # a custom finger, a quadrilateral on the inner face, down to under a cell wide (the grid
    # tests it widened: omplgrasp.footparts)
    if draw(st.integers(0, 2)) == 0:
        p, q, c = draw(st.floats(0.3, t)), draw(st.floats(0.3, t)), draw(st.floats(0, 0.4))
        gripper["finger_polygon"] = [
            [0, -length / 2],
            [p, (c - 0.5) * length],
            [q, length / 2],
            [0, length / 2],
        ]
    rank = draw(st.sampled_from(["focus", "focus", "epsilon", "robust"]))
    return {
        "scene": {
            "polygons": {
                "shape": [n, n],
                "target": target.wkt,
                "obstacles": [walls.wkt] + [o.wkt for o in debris],
            }
        },
        "gripper": gripper,
        "start": "free",
        "quality": {"rank": rank, **({"samples": 8} if rank == "robust" else {})},
        "planner": {
            "name": "potential_bfs",
            "seed": draw(st.integers(1, 1000)),
            "stop": "converged",
            "time_limit": 60.0,
        },
    }


test_guided_search_into_pockets_keeps_the_invariants = guided_property(pocket_problems, 30, 600)
test_guided_search_into_many_pockets_keeps_the_invariants = pytest.mark.slow(
    guided_property(pocket_problems, 80, 1500)
)


def test_a_custom_finger_under_a_cell_wide_keeps_out_of_the_target():
    """Found by fuzzing (:func:`pocket_problems`, a finger 0.75 cells wide): the grid covers
    the cells whose centres a part holds, and a part thinner than a cell slipped between
    them into the target (the grasp's finger 1.5 cells inside it, stable and free for the
    grid).  The grid now tests such parts widened (:mod:`omplgrasp.footparts`)."""
    raw = {
        "scene": {
            "polygons": {
                "shape": [111, 111],
                "target": "POLYGON ((36 34, 36 39, 32 39, 32 34, 36 34))",
                "obstacles": [
                    "POLYGON ((40.5 31, 27.5 31, 27.5 33, 27.5 40, 29.5 40, 29.5 33, "
                    "38.5 33, 38.5 40, 40.5 40, 40.5 33, 40.5 31))"
                ],
            }
        },
        "gripper": {
            "finger_length": 14.0,
            "finger_thickness": 1.5,
            "palm_thickness": 1.5,
            "min_opening": 0.0,
            "max_opening": 12.0,
            "finger_polygon": [[0, -7.0], [0.75, -7.0], [0.75, 7.0], [0, 7.0]],
        },
        "start": "free",
        "planner": {"name": "potential_bfs", "seed": 1, "time_limit": 60.0},
    }
    problem, res = solve(guided(raw, "navigation", {"nav_whole_cells": True}), calls=200)
    assert res.solved
    assert fcl_collisions(problem, np.asarray(res.path), 0.25) == []


# -- shared gripper data and memoised entry points ---------------------------------------------


def outcome(raw: dict, calls: int = 40):
    """What a plan returns, as comparable values (None: refused with a typed error)."""
    try:
        cfg = parse_config(free_start(raw))
        problem = build_problem(cfg)
    except OmplgraspError as e:
        return ("refused", str(e))
    stop, _ = counted(calls)
    res = run_problem(problem, cfg, termination=stop)
    return (
        res.status,
        res.reason,
        [tuple(g.q) for g in res.grasps],
        [g.potential for g in res.grasps],
        np.asarray(res.path).tobytes(),
    )


def cleared():
    """Forget the shared gripper data and the bound entry points (a fresh process's state)."""
    gripper_module._DERIVED.clear()  # noqa: SLF001 - the test resets the cache it checks
    raster._BOUND.clear()  # noqa: SLF001


@settings(FUZZ, max_examples=10)
@given(problems(), problems(), st.sampled_from(["paper", "navigation", "combined"]))
def test_two_grippers_planned_alternately_give_what_each_gives_alone(a, b, potential):
    """Scene and gripper of ``a`` and ``b`` (their grippers drawn apart), planned a, b, a, b
    in one process, then each after the caches are cleared: the same results."""
    a, b = guided(a, potential), guided(b, potential)
    b["scene"] = copy.deepcopy(a["scene"])  # the same scene, another gripper
    alone = []
    for raw in (a, b):
        cleared()
        alone.append(outcome(raw))
    cleared()
    mixed = [outcome(raw) for raw in (a, b, a, b)]
    assert mixed == alone + alone


# -- the swept-hull early-out against the plain row scan ----------------------------------------


@numba.njit(cache=False)
def plain_swept(foot, qa, qb, grid, s):
    """:func:`omplgrasp.raster.swept_code` without its early-outs: every part's grown hull scanned."""
    k = foot.u0.shape[1]
    both = np.empty((2 * k, 2))
    hull = np.empty((2 * k + 1, 2))
    ca, sa, cb, sb = math.cos(qa[2]), math.sin(qa[2]), math.cos(qb[2]), math.sin(qb[2])
    for p in range(foot.u0.shape[0]):
        nv = raster.place_turned(foot, p, qa[0], qa[1], ca, sa, 0.5 * qa[3], both, 0)
        raster.place_turned(foot, p, qb[0], qb[1], cb, sb, 0.5 * qb[3], both, nv)
        m = raster.convex_hull(both, 2 * nv, hull)
        code = raster._grown_code(hull, m, s, grid.target, grid.obstacles)  # noqa: SLF001
        if code != raster.FREE:
            return code
    return raster.FREE


@numba.njit(cache=False)
def early_swept(foot, qa, qb, grid, s):
    return raster.swept_code(foot, qa, qb, grid, s)


@st.composite
def sweeps(draw):
    """A random gripper, a random grid of debris and a target, a random short motion."""
    from omplgrasp.collision import GridCollider
    from omplgrasp.gripper import Gripper
    from omplgrasp.scene import Scene

    h, w = draw(st.integers(24, 90)), draw(st.integers(24, 90))
    rng = np.random.default_rng(draw(st.integers(0, 2**31)))
    obstacles = rng.random((h, w)) < draw(st.sampled_from([0.0, 0.001, 0.004, 0.02]))
    target = np.zeros((h, w), bool)
    y0, x0 = int(rng.integers(0, h - 4)), int(rng.integers(0, w - 4))
    target[y0 : y0 + int(rng.integers(2, 12)), x0 : x0 + int(rng.integers(2, 12))] = True
    obstacles &= ~target
    t = draw(st.floats(1.0, 6.0))
    top = draw(st.floats(2.0, 30.0))
    gripper = Gripper(
        finger_length=draw(st.floats(3.0, 20.0)),
        finger_thickness=t,
        palm_thickness=draw(st.floats(1.0, 6.0)),
        min_opening=0.0,
        max_opening=top,
    )
    collider = GridCollider(Scene.from_masks(target, obstacles), gripper)
    qa = np.array(
        [
            draw(st.floats(-5, w + 5)),
            draw(st.floats(-5, h + 5)),
            draw(st.floats(-4, 4)),
            draw(st.floats(0, top)),
        ]
    )
    step = draw(st.floats(0.0, 12.0))
    turn = draw(st.sampled_from([0.0, 0.0, draw(st.floats(-0.6, 0.6))]))
    a = draw(st.floats(-math.pi, math.pi))
    qb = np.array(
        [qa[0] + step * math.cos(a), qa[1] + step * math.sin(a), qa[2] + turn, draw(st.floats(0, top))]
    )
    s = draw(st.sampled_from([0.0, 0.0, 0.2, 1.0, 3.0]))
    return collider, qa, qb, s


@settings(FUZZ, max_examples=300)
@given(sweeps())
def test_the_swept_hull_early_out_answers_as_the_plain_scan(case):
    """The early-outs skip only parts they prove free: a hit is the plain scan's first
    hit; without a turn or growth (the hulls are then the swept area) the answers are
    equal; and a free answer where the grown hulls of the plain scan touch a cell (the
    whole-footprint disc holds the true sweep, which the grown hulls exceed) is a
    motion whose every footprint, a tenth of a cell of travel apart, is free."""
    from omplgrasp.motion import sweep_bound
    from omplgrasp.ompl.space import interpolate

    collider, qa, qb, s = case
    foot, grid = collider.foot, collider.grid
    early, plain = early_swept(foot, qa, qb, grid, s), plain_swept(foot, qa, qb, grid, s)
    if early != raster.FREE or (s == 0.0 and qa[2] == qb[2]):
        assert early == plain
    elif plain != raster.FREE:
        n = max(2, math.ceil(sweep_bound(qa, qb, grid.radius) / 0.1))
        states = interpolate(qa, qb, n)
        assert (collider.codes(states) == raster.FREE).all(), (qa.tolist(), qb.tolist(), s)


FRESH = """
import hashlib, json, sys
sys.path.insert(0, "tests")
from test_fuzz_navigation import outcome
from omplgrasp.warmup import warmup
warmup()
raws = json.loads(sys.argv[1])
print(json.dumps([hashlib.sha256(repr(outcome(raw, 150)).encode()).hexdigest() for raw in raws]))
"""


def test_two_grippers_planned_alternately_give_what_a_fresh_process_gives():
    """Two grippers on one scene, each planned (both potentials) in a fresh process of
    its own, and here alternately, twice (the shared data and entry points warm)."""
    import hashlib
    import json
    import os
    import subprocess
    import sys
    from pathlib import Path

    scene = {"polygons": {"shape": [80, 80], "target": "POLYGON ((30 30, 48 32, 46 50, 31 47, 30 30))"}}

    def raw(length, t, top, potential):
        return guided(
            {
                "scene": scene,
                "gripper": {
                    "finger_length": length,
                    "finger_thickness": t,
                    "palm_thickness": t,
                    "min_opening": 0.0,
                    "max_opening": top,
                },
                "start": [40.0, 8.0 + length / 2, 0.0, top],
                "planner": {"name": "potential_bfs", "seed": 3, "time_limit": 60.0},
            },
            potential,
        )

    grippers = ((12.0, 3.0, 30.0), (9.5, 2.2, 36.0))
    root = Path(__file__).resolve().parents[1]
    fresh = {}
    for g in grippers:
        raws = [raw(*g, p) for p in ("paper", "navigation")]
        out = subprocess.run(
            [sys.executable, "-c", FRESH, json.dumps(raws)],
            cwd=root,
            env={**os.environ, "PYTHONPATH": str(root)},
            capture_output=True,
            text=True,
            timeout=300,
            check=True,
        )
        fresh[g, "paper"], fresh[g, "navigation"] = json.loads(out.stdout.splitlines()[-1])
    order = [(g, p) for p in ("paper", "navigation") for g in grippers] * 2
    outs = [outcome(raw(*g, p), 150) for g, p in order]
    assert [hashlib.sha256(repr(o).encode()).hexdigest() for o in outs] == [fresh[k] for k in order]
    assert [o[0] for o in outs[:4]] == ["exact_solution"] * 4, [o[:2] for o in outs]
