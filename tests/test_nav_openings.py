"""The navigation function at a few openings (:func:`omplgrasp.navigation.layered_cells`):
layers of the transit opening down to the narrowest the enumeration tries, joined at
each pose, built by the guide only when the transit opening alone joins no goal (or a
worse one than the enumeration's best).

A scene where the transit opening joins no goal and a narrower one does (a part in a
channel only the narrower fingers enter), the layers' free cells against the exact
footprint test and FCL, and the opening moves between layers against the exact motion
test.
"""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest
from ompl import base as ob
from support import BOX_CONFIG, fcl_collisions, fcl_with_band
from support import solve_counted as _solve

from omplgrasp.candidates import enumerate_lattice
from omplgrasp.collision import GridCollider
from omplgrasp.config import parse_config
from omplgrasp.fieldmaps import render_navigation
from omplgrasp.gripper import Gripper
from omplgrasp.navigation import build_navigation, free_cells, layer_openings, layered_cells
from omplgrasp.plan import verify_path
from omplgrasp.planners.potential_bfs import navigation_of
from omplgrasp.problem import build_problem
from omplgrasp.scene import Scene


def _channel_config() -> dict:
    """A 12-cell part at the bottom of a channel 28 cells wide: the small gripper's
    fingers (4 thick) enter it at an opening of at most 20, not at the transit 40;
    the palm stays above the channel."""
    raw = copy.deepcopy(BOX_CONFIG)
    walls = [
        [[30, 71], [46, 71], [46, 100], [30, 100]],
        [[74, 71], [90, 71], [90, 100], [74, 100]],
        [[30, 93], [90, 93], [90, 100], [30, 100]],
    ]
    target = [[54, 74], [66, 74], [66, 86], [54, 86]]
    raw["scene"]["polygons"] = {"shape": [120, 120], "target": target, "obstacles": walls}
    raw["start"] = [60, 20, 0.0, 40]
    return raw


def test_layer_openings_run_from_the_transit_opening_a_finger_thickness_apart_at_most():
    g = Gripper(20, 4, 4, 0, 40)
    ops = layer_openings(g)
    assert ops[0] == 40 and ops[-1] == pytest.approx(40 / 3)
    assert (np.diff(ops) < 0).all() and (-np.diff(ops) <= 4 + 1e-9).all()
    np.testing.assert_array_equal(layer_openings(Gripper(20, 4, 4, 38, 40)), [40, 38])  # to min_opening


def test_the_transit_opening_joins_no_goal_in_the_channel_but_the_layers_do_and_the_plan_grasps():
    raw = _channel_config()
    problem = build_problem(parse_config(copy.deepcopy(raw)))
    sc = problem.scene
    occupied = sc.target | sc.obstacles
    fargs = (problem.collider.foot, problem.collider.grid)
    # the reference: the best stable grasp of a fine lattice (144 orientations, half-cell lines)
    enum = enumerate_lattice(problem.checker, problem.fields.focus, orientations=144, spacing=0.5, openings=8)
    assert enum.candidates
    lower = enum.candidates[0].focus_distance
    # ... which the transit opening alone does not reach, and the layers do
    kw = dict(orientations=72, cell=1, whole_cells=False, start=problem.start)
    one = build_navigation(occupied, problem.gripper, enum.candidates, fargs, **kw)
    assert one.best_reachable(problem.start) is None
    layered = layered_cells(
        occupied,
        problem.gripper,
        orientations=72,
        openings=layer_openings(problem.gripper),
        whole_cells=False,
    )
    nav = build_navigation(occupied, problem.gripper, enum.candidates, fargs, space=layered, **kw)
    assert nav.best_reachable(problem.start) is not None
    assert "openings 40, 36.2" in nav.covered
    # the plan, led by the navigation function: the guide adds the layers, joins the start to a
    # goal and ends at the best grasp within the tolerance of the reference
    problem, planner, status = _solve(raw, {"potential": "navigation", "converge": 4.0}, 3000)
    st = planner.stats()
    assert status == ob.PlannerStatus.EXACT_SOLUTION
    assert st["nav_best"] is not None and st.get("nav_reached")
    assert "openings 40, 36.2" in st["navigation"]
    tol = max(3.0, 0.1 * math.sqrt(sc.target.sum() / math.pi))
    best = planner.grasps()[0]
    assert best.focus_distance <= lower + tol
    assert best.q[3] < 20  # closed in the channel
    for grasp in planner.grasps():
        path = planner.grasp_path(grasp)
        assert verify_path(problem, path) < 0  # every motion free by the exact test
        assert fcl_collisions(problem, np.asarray(path), 0.25) == []  # and by FCL


def test_combined_reaches_the_part_in_the_channel_through_the_layers():
    problem, planner, status = _solve(_channel_config(), {"potential": "combined", "converge": 4.0}, 3000)
    st = planner.stats()
    assert status == ob.PlannerStatus.EXACT_SOLUTION and st["nav_best"] is not None
    for grasp in planner.grasps():
        path = np.asarray(planner.grasp_path(grasp))
        assert verify_path(problem, path) < 0 and fcl_collisions(problem, path, 0.25) == []


def test_a_scene_the_transit_opening_serves_builds_no_layers():
    problem, planner, _ = _solve(copy.deepcopy(BOX_CONFIG), {"potential": "navigation"}, 2000)
    st = planner.stats()
    assert (
        st["nav_best"] is not None and "opening 40 " in st["navigation"] and "layered" not in st["navigation"]
    )


def _clutter(seed: int, shape=(90, 110), density=0.004) -> np.ndarray:
    rng = np.random.default_rng(seed)
    occ = np.zeros(shape, bool)
    for r, c in np.argwhere(rng.random(shape) < density):
        occ[max(0, r - 2) : r + 3, max(0, c - 2) : c + 3] = True
    occ[40:48, 50:58] = True
    return occ


def _problem_like(occ: np.ndarray, gripper: Gripper):
    """What :func:`support.fcl_with_band` reads of a problem: its scene and gripper."""
    target = np.zeros_like(occ)
    target[40:48, 50:58] = True

    class P:
        scene = Scene.from_masks(target, occ & ~target)

    P.gripper = gripper
    return P, GridCollider(P.scene, gripper)


@pytest.mark.parametrize(
    "gripper",
    [Gripper(14, 3, 4, 0, 20), Gripper(14, 3, 4, 0, 20, finger_polygon=((0, -7), (3, -5), (3, 5), (0, 7)))],
    ids=["rectangles", "tapered"],
)
@pytest.mark.parametrize("whole", [False, True])
def test_every_layer_s_free_cells_are_free_poses_and_their_opening_moves_free_motions(gripper, whole):
    occ = _clutter(3)
    problem, coll = _problem_like(occ, gripper)
    ops = layer_openings(gripper)
    assert len(ops) >= 3
    space = layered_cells(occ, gripper, orientations=24, cell=1, openings=ops, whole_cells=whole)
    assert space.layers == len(ops) and space.free.shape[0] == 24 * len(ops)
    fcl = fcl_with_band(problem)
    rng = np.random.default_rng(1)
    for layer, d in enumerate(ops):
        rows = space.free[layer * 24 : (layer + 1) * 24]
        ks, js, is_ = np.nonzero(rows)
        assert len(ks) > 100
        pick = rng.choice(len(ks), size=60, replace=False)
        poses = np.array([space.centre(layer * 24 + ks[n], js[n], is_[n]) for n in pick])
        assert (poses[:, 3] == d).all()
        assert (coll.codes(poses) == 0).all()  # the exact footprint test
        assert all(fcl.is_free((q[0] + 1.0, q[1] + 1.0, q[2], q[3])) for q in poses)  # and FCL
        if layer == 0:
            # the first layer is the single-opening bitmap itself
            one = free_cells(occ, gripper, orientations=24, cell=1, whole_cells=whole)
            np.testing.assert_array_equal(rows, one.free)
            continue
        # where both layers' cells are free, the opening changes between them freely
        both = rows & space.free[(layer - 1) * 24 : layer * 24]
        ks, js, is_ = np.nonzero(both)
        assert len(ks) > 50
        pick = rng.choice(len(ks), size=min(200, len(ks)), replace=False)
        lo = np.array([space.centre(layer * 24 + ks[n], js[n], is_[n]) for n in pick])
        hi = lo.copy()
        hi[:, 3] = ops[layer - 1]
        assert coll.motions_free(hi, lo).all()


def test_the_layered_wave_crosses_layers_only_where_both_cells_are_free_and_reads_the_layer_of_d():
    occ = _clutter(4)
    gripper = Gripper(14, 3, 4, 0, 20)
    ops = layer_openings(gripper)
    space = layered_cells(occ, gripper, orientations=12, cell=2, openings=ops, whole_cells=False)
    k, j, i = space.index((50.0, 10.0, 0.0, ops[-1]))
    assert k // space.orientations == len(ops) - 1
    assert space.index((50.0, 10.0, 0.0, ops[0]))[0] == k % space.orientations
    free = space.free.reshape(-1)
    seed = int(np.flatnonzero(free)[0])
    wave = space.wave(np.array([seed]), np.zeros(1, np.int64))
    dist = wave.dist
    plane = space.free[0].size * space.orientations
    reached = np.flatnonzero(dist.reshape(-1) >= 0)
    assert free[reached].all()
    # each reached cell but the seed has a reached neighbour one nearer, in its layer or the next
    flat = dist.reshape(-1)
    for c in np.random.default_rng(0).choice(reached, size=200):
        if flat[c] == 0:
            continue
        kl, jj, ii = np.unravel_index(c, space.free.shape)
        near = [np.ravel_multi_index(n, space.free.shape) for n in space.neighbours(kl, jj, ii)]
        assert any(flat[n] == flat[c] - 1 for n in near)
    # the wave went through more than one layer
    layers = np.unique(reached // plane)
    assert len(layers) > 1


def test_the_picture_of_a_layered_function_draws_the_best_goal_s_layer_and_says_its_openings():
    problem = build_problem(parse_config(_channel_config()))
    nav = navigation_of(problem, {"potential": "navigation"})
    assert nav.space.layers > 1 and nav.best_reachable(problem.start) is not None
    assert "openings 40, 36.2" in nav.covered  # the picture's title line
    img = render_navigation(problem.scene, nav, problem.start, slices=2)
    assert img.ndim == 3 and img.shape[1] > 2 * problem.scene.shape[1]
