"""The configuration-space navigation function (:mod:`omplgrasp.navigation`) and the
paper's search led by it (``planner.params.potential: navigation``).

The wavefront is checked on small hand-made bitmaps with exact expectations; the
free-cell bitmap against the project's own footprint test; the guided search on
scenes with counted termination conditions (no clock).
"""

from __future__ import annotations

import copy
import math

import cv2
import numpy as np
import pytest
from ompl import base as ob
from support import BOX_CONFIG, GRIPPER, run_cli, write_box_config
from support import solve_counted as _solve

from omplgrasp.angles import lattice_angle
from omplgrasp.collision import GridCollider
from omplgrasp.config import parse_config
from omplgrasp.gripper import Gripper
from omplgrasp.navcells import every_cell, footprint_mask, footprint_masks, near_any
from omplgrasp.navigation import free_cells, wavefront
from omplgrasp.navwave import flood, zeroed
from omplgrasp.plan import plan, verify_path
from omplgrasp.planners import make_planner
from omplgrasp.problem import build_problem
from omplgrasp.scene import Scene

# -- the wavefront ---------------------------------------------------------------------------------


def test_wavefront_distances_around_a_wall_with_theta_wrapping():
    # one orientation slice of 3 x 5 cells, a wall in column 2 but for the bottom row
    free = np.ones((1, 3, 5), bool)
    free[0, :2, 2] = False
    goal = np.ravel_multi_index((0, 0, 0), free.shape)
    dist, level = wavefront(free, [goal], [0])
    expected = np.array([[0, 1, -1, 7, 8], [1, 2, -1, 6, 7], [2, 3, 4, 5, 6]])
    np.testing.assert_array_equal(dist[0], expected)
    np.testing.assert_array_equal(level[0] >= 0, expected >= 0)
    # four orientations, one cell each: theta wraps (3 is next to 0)
    ring = np.ones((4, 1, 1), bool)
    dist, _ = wavefront(ring, [0], [0])
    np.testing.assert_array_equal(dist.ravel(), [0, 1, 2, 1])


def test_wavefront_the_best_level_of_a_component_wins_and_components_stay_apart():
    free = np.ones((1, 1, 7), bool)
    free[0, 0, 3] = False  # two components: cells 0-2 and 4-6
    # goals: cell 0 of level 2, cell 2 of level 1 (better, same component), cell 6 of level 0
    dist, level = wavefront(free, [0, 2, 6], [2, 1, 0])
    np.testing.assert_array_equal(level.ravel(), [1, 1, 1, -1, 0, 0, 0])
    np.testing.assert_array_equal(dist.ravel(), [2, 1, 0, -1, 2, 1, 0])
    # a blocked goal cell seeds nothing
    dist, level = wavefront(free, [3], [0])
    assert (level < 0).all() and (dist < 0).all()


def test_the_wave_ends_slack_cells_past_the_stop_cell_and_keeps_its_level():
    free = np.ones((1, 3, 5), bool)
    free[0, :2, 2] = False
    # stop at (0, 0, 1), reached at distance 1: every cell within 1 + 1 is settled, no farther one
    dist, level = wavefront(free, [0], [0], stop=1, slack=1)
    expected = np.array([[0, 1, -1, -1, -1], [1, 2, -1, -1, -1], [2, -1, -1, -1, -1]])
    np.testing.assert_array_equal(dist[0], expected)
    # two components: the better level's (cells 4-6) is done first; the stop's level (cells 0-2)
    # is settled and the worse level after it never spreads
    free = np.ones((1, 1, 9), bool)
    free[0, 0, [3, 7]] = False
    dist, level = wavefront(free, [6, 0, 8], [0, 1, 2], stop=1, slack=0)
    np.testing.assert_array_equal(level.ravel(), [1, 1, -1, -1, 0, 0, 0, -1, -1])
    full_dist, full_level = wavefront(free, [6, 0, 8], [0, 1, 2])
    assert full_level.ravel()[8] == 2 and full_level.ravel()[1] == level.ravel()[1]


# -- the free cells ----------------------------------------------------------------------------------


def _clutter(seed: int, shape=(90, 110), density: float = 0.003) -> np.ndarray:
    rng = np.random.default_rng(seed)
    seeds = (rng.random(shape) < density).astype(np.uint8)
    return cv2.dilate(seeds, np.ones((5, 5), np.uint8)).astype(bool)


def _collider(occ: np.ndarray, gripper: Gripper) -> GridCollider:
    """The footprint test on ``occ`` (its first blob the target, the rest obstacles)."""
    target = np.zeros_like(occ)
    r, c = np.argwhere(occ)[0]
    target[r, c] = True
    return GridCollider(Scene.from_masks(target, occ), gripper)


@pytest.mark.parametrize("cell", [1, 2, 3])
def test_free_centre_poses_are_collision_free_by_the_footprint_test(cell):
    occ = _clutter(1)
    gripper = Gripper(14, 3, 4, 0, 20)
    coll = _collider(occ, gripper)
    space = free_cells(occ, gripper, orientations=24, cell=cell, whole_cells=False)
    ks, js, is_ = np.nonzero(space.free)
    assert len(ks) > 100
    centres = np.array([space.centre(k, j, i) for k, j, i in zip(ks, js, is_)])
    assert (coll.codes(centres) == 0).all()
    # centre poses: the test is the footprint test itself at the centres (the growth is 1e-6)
    kk, hh, ww = space.free.shape
    grid = np.array([space.centre(k, j, i) for k in range(kk) for j in range(hh) for i in range(ww)])
    exact = (coll.codes(grid) == 0).reshape(space.free.shape)
    assert (exact >= space.free).all() and (exact != space.free).mean() < 1e-3


@pytest.mark.parametrize("whole", [False, True])
@pytest.mark.parametrize("cell", [1, 2, 3])
def test_the_fft_bitmap_is_the_exact_per_cell_test_cell_for_cell(cell, whole):
    # the FFT correlations (single precision, read at the cells' centres in cell^2 phases)
    # against the same footprint masks tested one cell at a time on integer prefix sums and
    # an exact distance transform: no rounding may free a cell the mask does not
    for seed, shape, density, k in ((3, (97, 113), 0.003, 36), (4, (80, 64), 0.002, 20)):
        occ = _clutter(seed, shape, density)
        gripper = Gripper(14, 3, 4, 0, 20)
        space = free_cells(occ, gripper, orientations=k, cell=cell, whole_cells=whole)
        lazy = free_cells(occ, gripper, orientations=k, cell=cell, whole_cells=whole, lazy=True)
        assert space.margin == lazy.margin and 0 < space.free.sum() < space.free.size
        np.testing.assert_array_equal(every_cell(lazy.lazy.tables), space.free)


def test_a_lazy_bitmap_tests_only_what_its_waves_reach_and_gives_the_same_function():
    occ = _clutter(5, (100, 120), 0.002)
    occ[40:60, 50:70] = True  # the target
    gripper = Gripper(14, 3, 4, 0, 20)
    dense = free_cells(occ, gripper, orientations=24, cell=1, whole_cells=False)
    lazy = free_cells(occ, gripper, orientations=24, cell=1, whole_cells=False, lazy=True)
    q = (60.0, 10.0, 0.0, 20.0)
    np.testing.assert_array_equal(lazy.component(q), dense.component(q))
    assert lazy.tested < lazy.free.size  # the blocked cells' far side was never tested
    assert (lazy.free <= dense.free).all()  # a cell not tested counts as blocked
    near = np.zeros(dense.free.shape, bool)
    near[:, 30:34, 55:65] = True  # free cells above the target
    cells = np.flatnonzero(near & dense.free)
    assert len(cells) > 5
    levels = np.arange(len(cells)) % 3
    for stop, slack in ((-1, 0), (np.ravel_multi_index((0, 10, 60), dense.free.shape), 4)):
        w0, w1 = dense.wave(cells, levels, stop, slack), lazy.wave(cells, levels, stop, slack)
        np.testing.assert_array_equal(w0.dist, w1.dist)
        np.testing.assert_array_equal(w0.level, w1.level)
        assert w0.reached > 1000
        assert (w0.span, w0.reached) == (w1.span, w1.reached) == (w0.dist.max() + 1, (w0.dist >= 0).sum())


def test_the_masks_at_theta_plus_pi_are_the_half_turned_ones_the_footprint_gives_there():
    # free_cells reads theta + pi off theta's kernel transform with the mask turned half a
    # turn: that is the mask the footprint gives at theta + pi (the bitmap is unchanged)
    for gripper in (Gripper(30, 6, 8, 0, 50), Gripper(26, 5, 6, 0, 52), Gripper(13, 3, 4, 2, 21)):
        for k, grow, step in ((24, 1e-6, 1), (72, 1e-6, 1), (36, 1.6, 1), (20, 2.3, 2), (15, 1e-6, 1)):
            half = int(math.ceil((gripper.radius + grow) / step)) + 2
            masks = footprint_masks(gripper, k, gripper.max_opening, grow, half, step)
            for kk in range(k):
                direct = footprint_mask(gripper, lattice_angle(kk, k), gripper.max_opening, grow, half, step)
                np.testing.assert_array_equal(masks[kk], direct)


def test_the_near_test_and_the_flood_are_the_grown_mask_and_the_wave():
    from scipy import ndimage

    rng = np.random.default_rng(7)
    mask = rng.random((6, 9, 11)) < 0.04
    grown = ndimage.maximum_filter(mask, size=(1, 3, 3), mode="constant")
    grown = grown | np.roll(grown, 1, axis=0) | np.roll(grown, -1, axis=0)
    k, j, i = (a.ravel() for a in np.meshgrid(*(np.arange(n) for n in mask.shape), indexing="ij"))
    np.testing.assert_array_equal(near_any(mask, k, j, i), grown.ravel())
    free = rng.random((6, 30, 40)) < 0.7
    seeds = np.flatnonzero(free)[[0, 500, 3000]]
    dist, _ = wavefront(free, seeds, np.zeros(3, np.int64))
    np.testing.assert_array_equal(flood(free, seeds), dist >= 0)
    z = zeroed((5, 1000, 3), np.int32)
    assert z.flags.c_contiguous and z.flags.writeable and not z.any()


@pytest.mark.parametrize("cell", [1, 2])
def test_every_pose_of_a_whole_free_cell_is_collision_free(cell):
    occ = _clutter(2, (100, 120), 0.001)
    gripper = Gripper(14, 3, 4, 0, 20)
    coll = _collider(occ, gripper)
    space = free_cells(occ, gripper, orientations=48, cell=cell, whole_cells=True)
    ks, js, is_ = np.nonzero(space.free)
    assert len(ks) > 200
    rng = np.random.default_rng(0)
    pick = rng.choice(len(ks), size=min(400, len(ks)), replace=False)
    step = 2 * math.pi / 48
    poses = []
    for n in pick:
        c = space.centre(ks[n], js[n], is_[n])
        for _ in range(5):
            dx, dy = rng.uniform(-cell / 2, cell / 2, 2)
            poses.append((c[0] + dx, c[1] + dy, c[2] + rng.uniform(-step / 2, step / 2), c[3]))
    assert (coll.codes(np.array(poses)) == 0).all()


# -- the guided search ---------------------------------------------------------------------------------


def _pegs_config() -> dict:
    """A box inside a ring of pegs with one way in, on the side away from the start."""
    raw = copy.deepcopy(BOX_CONFIG)
    pegs = []
    for k in range(16):
        a = 2 * math.pi * k / 16
        if abs(math.remainder(a - math.pi / 2, 2 * math.pi)) < 0.5:
            continue  # the way in faces +y, the start is at -y
        x, y = 80 + 44 * math.cos(a), 80 + 44 * math.sin(a)
        pegs.append([[x - 5, y - 5], [x + 5, y - 5], [x + 5, y + 5], [x - 5, y + 5]])
    box = [[70, 70], [90, 70], [90, 90], [70, 90]]
    raw["scene"]["polygons"] = {"shape": [160, 160], "target": box, "obstacles": pegs}
    raw["start"] = [80, 18, 0.0, 40]
    return raw


def test_navigation_leads_through_the_way_into_a_ring_of_pegs_to_the_best_reachable_grasp():
    raw = _pegs_config()
    _, paper, _ = _solve(raw, {"potential": "paper", "converge": 4.0}, 4000)
    problem, planner, status = _solve(raw, {"potential": "navigation", "converge": 4.0}, 4000)
    st = planner.stats()
    assert status == ob.PlannerStatus.EXACT_SOLUTION
    assert st["nav_best"] is not None and st.get("nav_reached")
    best = planner.grasps()[0]
    assert best.focus_distance <= st["nav_best"] + 3.0  # the stop rule: the best reachable
    # the paper's search falls into the ring's local minima; the guided one goes round
    assert paper.stats()["local_minima"] >= 5 and st["local_minima"] <= 1
    assert st["expansions"] * 4 < paper.stats()["expansions"]
    path = planner.grasp_path(best)
    assert verify_path(problem, path) < 0  # every motion of the returned path is free


def test_the_guided_potential_reads_the_navigation_function_cell_by_cell():
    from omplgrasp.planners.potential_bfs import navigation_of
    from omplgrasp.potential import nav_goal_at

    problem = build_problem(parse_config(_pegs_config()))
    nav = navigation_of(problem, {"potential": "navigation"})
    assert nav.best_reachable(problem.start) is not None
    base = problem.potential
    guided = base.guided(nav)
    value, goal = nav.value, nav.goal
    assert guided.nav_top == value.max() and (goal >= 0).sum() == len(nav.goal_cells) > 0
    rng = np.random.default_rng(3)
    reached = np.flatnonzero(nav.dist >= 0)
    cells = np.concatenate([rng.choice(reached, 40), rng.integers(0, value.size, 40), nav.goal_cells[:40]])
    scale = guided.kernel.nav_scale
    for flat in cells.tolist():
        q = nav.space.centre(*np.unravel_index(flat, value.shape))
        k, j, i = np.unravel_index(flat, value.shape)
        assert guided.value(q) - base.value(q) == pytest.approx(scale * value[k, j, i], rel=1e-12, abs=1e-6)
        assert nav_goal_at(guided.kernel, q) == goal[k, j, i]


def test_combined_builds_the_guide_at_the_first_minimum_or_grasp_and_stops_at_the_best():
    raw = _pegs_config()
    _, paper, _ = _solve(raw, {"potential": "paper", "converge": 4.0}, 4000)
    problem, planner, status = _solve(raw, {"potential": "combined", "converge": 4.0}, 4000)
    st = planner.stats()
    assert status == ob.PlannerStatus.EXACT_SOLUTION
    assert st["nav_best"] is not None and st.get("nav_reached")  # the guide was built and reached
    assert planner.grasps()[0].focus_distance <= st["nav_best"] + 3.0
    assert st["expansions"] * 2 < paper.stats()["expansions"]
    assert verify_path(problem, planner.grasp_path(planner.grasps()[0])) < 0


def _debris_config(debris_seed: int = 2) -> dict:
    """A thick part (44 wide for an opening of 50) among debris: the paper's potential
    stops at a grasp 8 cells from the focus, the best reachable one is 1 away."""
    from shapely import affinity, box

    part = affinity.rotate(box(106, 113, 150, 143), 20, origin=(128, 128))
    rng, obs = np.random.default_rng(debris_seed), []
    while len(obs) < 40:
        x, y = rng.uniform(8, 248, 2)
        if math.hypot(x - 128, y - 128) < 48 or math.hypot(x - 128, y - 24) < 40:
            continue
        s = rng.uniform(3, 7)
        obs.append([[x - s, y - s], [x + s, y - s], [x + s, y + s], [x - s, y + s]])
    raw = copy.deepcopy(BOX_CONFIG)
    raw["scene"]["polygons"] = {
        "shape": [256, 256],
        "target": [list(p) for p in part.exterior.coords[:-1]],
        "obstacles": obs,
    }
    raw["gripper"] = {**GRIPPER, "max_opening": 50}
    raw["start"] = [128.0, 24.0, 0.0, 50.0]
    return raw


def test_combined_descends_from_where_the_paper_stood_to_the_best_reachable_grasp():
    raw = _debris_config()
    _, paper, _ = _solve(raw, {"potential": "paper", "converge": 4.0}, 20000)
    problem, planner, status = _solve(raw, {"potential": "combined", "converge": 4.0}, 20000)
    st, best = planner.stats(), planner.grasps()[0]
    assert status == ob.PlannerStatus.EXACT_SOLUTION and st["nav_best"] is not None
    tol = max(3.0, 0.1 * math.sqrt(problem.scene.target.sum() / math.pi))
    # the paper's potential stops farther; combined reaches the best reachable grasp
    assert paper.grasps()[0].focus_distance > st["nav_best"] + tol
    assert st.get("nav_reached") and best.focus_distance <= st["nav_best"] + tol
    assert verify_path(problem, planner.grasp_path(best)) < 0


def test_combined_keeps_the_paper_first_grasp_on_an_open_scene():
    params = {"first_grasp_only": True}
    _, paper, _ = _solve(BOX_CONFIG, {**params, "potential": "paper"}, 2000)
    problem, planner, status = _solve(BOX_CONFIG, {**params, "potential": "combined"}, 2000)
    assert status == ob.PlannerStatus.EXACT_SOLUTION and "navigation_s" not in planner.stats()
    assert planner.stats()["expansions"] == paper.stats()["expansions"]
    g = planner.grasps()[0]
    assert np.array_equal(g.q, paper.grasps()[0].q)
    assert verify_path(problem, planner.grasp_path(g)) < 0


def test_combined_for_the_first_grasp_builds_the_guide_only_once_the_paper_search_stalls():
    """For the first grasp only, the guide (tens of milliseconds and more) waits until the
    paper's search has gone ``join_after`` expansions without a grasp: in the ring of pegs
    the paper's search meets local minima, and finds its grasp long before that."""
    raw = _pegs_config()
    params = {"first_grasp_only": True}
    _, paper, _ = _solve(raw, {**params, "potential": "paper"}, 4000)
    assert paper.stats()["local_minima"] >= 3
    problem, planner, status = _solve(raw, {**params, "potential": "combined"}, 4000)
    assert status == ob.PlannerStatus.EXACT_SOLUTION and "navigation_s" not in planner.stats()
    assert planner.stats()["expansions"] == paper.stats()["expansions"]
    assert np.array_equal(planner.grasps()[0].q, paper.grasps()[0].q)
    # stalled after 50 expansions without a grasp: the guide leads from there
    problem, planner, status = _solve(raw, {**params, "potential": "combined", "join_after": 50}, 4000)
    assert status == ob.PlannerStatus.EXACT_SOLUTION and "navigation_s" in planner.stats()
    assert planner.stats()["expansions"] < paper.stats()["expansions"]
    assert verify_path(problem, planner.grasp_path(planner.grasps()[0])) < 0


def test_combined_is_the_default_potential_and_paper_ignores_the_guide():
    _, planner, _ = _solve(BOX_CONFIG, {}, 50)
    assert planner.params()["potential"] == "combined"
    _, planner, _ = _solve(BOX_CONFIG, {"potential": "paper"}, 50)
    assert "navigation_s" not in planner.stats()


def test_a_bad_potential_is_a_one_line_error():
    from omplgrasp.errors import PlanningError

    with pytest.raises(PlanningError, match="potential.*paper, navigation, combined"):
        make_planner(
            "potential_bfs", build_problem(parse_config(copy.deepcopy(BOX_CONFIG))).si, {"potential": "nf1"}
        )


def test_no_goal_joined_to_the_start_says_what_the_guide_covered():
    # a wall between the start and the box, with a slot the cells pass but not the gripper
    raw = copy.deepcopy(BOX_CONFIG)
    wall = [[[0, 40], [57, 40], [57, 44], [0, 44]], [[63, 40], [120, 40], [120, 44], [63, 44]]]
    raw["scene"]["polygons"]["obstacles"] = wall
    params = {"potential": "navigation", "nav_exhaust": True}
    raw["planner"] = {"name": "potential_bfs", "time_limit": 30.0, "params": params}
    res = plan(parse_config(raw))
    assert not res.grasps and res.status == "exhausted"  # never "infeasible": no proof
    assert res.reason_code == "navigation_exhausted"
    assert "the navigation function joins no goal to the start" in res.reason
    assert "72 orientations" in res.reason and "opening 40" in res.reason
    assert res.stats["expansions"] == 0  # it ended at once
    # without nav_exhaust the paper's potential leads on, and the reason still says what the guide saw
    _, planner, status = _solve(raw, {"potential": "navigation"}, 300)
    assert not planner.grasps() and planner.stats()["expansions"] > 0
    assert planner.exhausted_code == "lattice_exhausted"
    exhausted = status == ob.PlannerStatus.INFEASIBLE
    assert "the navigation function joins no goal to the start" in planner.failure_reason(exhausted)


# -- the coins photo (issue 21) -------------------------------------------------------------------------


def _coins_config(tmp_path, start) -> dict:
    data = pytest.importorskip("skimage.data")
    path = tmp_path / "coins.png"
    cv2.imwrite(str(path), data.coins())
    gripper = {
        "finger_length": 26,
        "finger_thickness": 5,
        "palm_thickness": 6,
        "min_opening": 0,
        "max_opening": 52,
    }
    return {"scene": {"image": str(path), "target": {"select": "center"}}, "gripper": gripper, "start": start}


def test_coins_photo_the_guide_reaches_a_stable_grasp_within_a_counted_budget(tmp_path):
    # a start 114 bitmap cells (of the guide) from the best reachable grasp, between the coins
    raw = _coins_config(tmp_path, [120.0, 96.0, 0.0, 52.0])
    problem, planner, status = _solve(raw, {"potential": "navigation", "converge": 4.0}, 400)
    st = planner.stats()
    assert status == ob.PlannerStatus.EXACT_SOLUTION
    assert st["nav_best"] is not None  # the guide joined the start to a goal
    assert st["expansions"] <= 3000 and st["local_minima"] <= 2
    best = planner.grasps()[0]
    assert best.focus_distance <= st["nav_best"] + 3.0
    assert verify_path(problem, planner.grasp_path(best)) < 0


def test_coins_photo_from_the_first_free_start_ends_exhausted_at_once(tmp_path):
    # the first free pose from the top-left lies in a pocket no goal is joined to: the paper's
    # search spends its lattice there (33723 expansions); the guide says so before any expansion
    raw = _coins_config(tmp_path, [272.0, 36.0, 0.0, 52.0])
    _, planner, status = _solve(raw, {"potential": "navigation", "nav_exhaust": True}, 400)
    assert status == ob.PlannerStatus.INFEASIBLE  # plan() reports it "exhausted", not a proof
    assert planner.stats()["expansions"] == 0
    assert planner.exhausted_code == "navigation_exhausted"
    assert "joins no goal to the start" in planner.failure_reason(True)


def test_fields_navigation_draws_the_slices(tmp_path):
    cfg = write_box_config(tmp_path)
    out = tmp_path / "nav.png"
    r = run_cli("fields", str(cfg), "--navigation", "--png", str(out), cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    img = cv2.imread(str(out))
    assert img is not None and img.shape[1] > 4 * 120  # four slices side by side
    assert (img == (40, 40, 230)).all(axis=2).any()  # goal cells drawn
