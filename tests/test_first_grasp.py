"""What makes a warm first grasp cheaper gives the same answers: the pieces' discs of a
swept hull, the shared derived data of equal grippers, the bound entry points kept by
argument kinds, a context's shortcuts made once, and the search that tests no motion
to a neighbour it has visited."""

from __future__ import annotations

import math

import numpy as np
import pytest

from omplgrasp import raster
from omplgrasp.gripper import Gripper


def _grid(seed: int = 0, size: int = 160) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Row prefix sums of a random target and obstacles, and their clearance map."""
    rng = np.random.default_rng(seed)
    target = np.zeros((size, size), bool)
    target[70:90, 60:100] = True
    obstacles = (rng.random((size, size)) < 0.004) & ~target
    return raster.prefix_rows(target), raster.prefix_rows(obstacles), raster.clearance(target | obstacles)


@pytest.mark.parametrize("seed", [0, 1])
def test_the_discs_of_a_hulls_pieces_never_clear_what_the_row_scan_finds(seed):
    tpre, opre, clearance = _grid(seed)
    rng = np.random.default_rng(10 + seed)
    cleared = 0
    for _ in range(3000):
        # a rectangle (a finger or the palm) at two nearby places, as a motion sweeps it
        length, width = rng.uniform(2, 70), rng.uniform(1, 10)
        theta = rng.uniform(-math.pi, math.pi)
        x, y = rng.uniform(-5, 165, 2)
        corners = []
        for dx, dy, dt in ((0.0, 0.0, 0.0), tuple(rng.normal(0, 1.5, 2)) + (rng.normal(0, 0.05),)):
            cc, ss = math.cos(theta + dt), math.sin(theta + dt)
            for u, v in ((0, 0), (length, 0), (length, width), (0, width)):
                corners.append((x + dx + u * cc - v * ss, y + dy + u * ss + v * cc))
        pts = np.array(corners)
        hull = np.empty((len(pts) + 1, 2))
        m = raster.convex_hull(pts, len(pts), hull)
        grow = float(rng.choice([0.0, 0.05, 0.4]))
        if raster._clear_pieces(clearance, hull, m, math.cos(theta), math.sin(theta), grow):
            cleared += 1
            assert raster._grown_code(hull, m, grow, tpre, opre) == raster.FREE
    assert cleared > 100  # the test proves something


def test_equal_grippers_share_their_derived_data_and_others_do_not():
    a = Gripper(30.0, 6.0, 8.0, 0.0, 60.0)
    b = Gripper(30.0, 6.0, 8.0, 0.0, 60.0)
    assert a.probes is b.probes and a.templates is b.templates
    c = Gripper(30.0, 6.0, 8.0, 0.0, 61.0)
    assert c.radius != a.radius
    d = Gripper(30, 6, 8, 0, 60)  # ints: their own data, of the same values
    assert d.templates is not a.templates
    for x, y in zip(d.templates, a.templates):
        assert np.array_equal(x, y)
    assert np.array_equal(d.probes, a.probes)
    custom = Gripper(30.0, 6.0, 8.0, 0.0, 60.0, finger_polygon=((0, -15), (6, -15), (6, 15), (0, 15)))
    assert custom.templates is not a.templates


def test_bound_entry_points_follow_the_arguments_kinds():
    grid = raster.Grid(*_grid(), 5.0)
    foot = Gripper(10.0, 2.0, 2.0, 0.0, 12.0).templates
    first = raster.bound(raster.footprint_code, foot, 1.0, 1.0, 0.0, 4.0, grid, True)
    assert raster.bound(raster.footprint_code, foot, 2.0, 3.0, 0.0, 4.0, grid, False) is first
    assert first(foot, 80.0, 80.0, 0.0, 4.0, grid, True) == raster.footprint_code(
        foot, 80.0, 80.0, 0.0, 4.0, grid, True
    )
    strided = raster.Grid(grid.target[:, ::1], np.asfortranarray(grid.obstacles), grid.clearance, 5.0)
    assert raster.bound(raster.footprint_code, foot, 1.0, 1.0, 0.0, 4.0, strided, True) is not first


def test_a_context_shortcuts_a_path_once_and_hands_out_copies():
    from pathlib import Path

    from ompl import base as ob

    from omplgrasp.config import load_config
    from omplgrasp.plan import configured_planner
    from omplgrasp.problem import build_problem

    root = Path(__file__).resolve().parents[1]
    cfg = load_config(root / "configs" / "paper_fig3_far.yaml", overrides={"planner.stop": "first"})
    problem = build_problem(cfg)
    planner = configured_planner(cfg, problem.si)
    problem.ss.setPlanner(planner)
    calls = iter(range(40))
    problem.ss.solve(ob.PlannerTerminationCondition(lambda: next(calls, None) is None))
    path = planner.path_to(planner.grasps()[0].node)
    ctx = planner.context
    ctx.shortcuts.clear()
    one = ctx.shortcut(path)
    assert len(one) < len(path) and problem.collider.path_free(one) < 0
    one[:] = -1.0
    two = ctx.shortcut(path)
    assert len(ctx.shortcuts) == 1 and not np.array_equal(one, two)
    assert problem.collider.path_free(two) < 0 and np.array_equal(two[[0, -1]], path[[0, -1]])
