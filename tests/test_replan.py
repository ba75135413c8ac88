"""Re-planning in a loop (:class:`omplgrasp.Replanner`): what it reuses, and that
every path it returns is free in the frame it was returned for.

Each returned path is checked against a collision grid built here from the
frame's own bitmaps (not the replanner's), at states every half cell of
footprint travel (:func:`support.dense_states`), and its grasp with a grasp
checker of that grid.
"""

from __future__ import annotations

import copy
import math

import cv2
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from support import SMALL_GRIPPER, dense_states

from omplgrasp import ConfigError, PlanningError, Replanner, SceneError
from omplgrasp.angles import wrap
from omplgrasp.candidates import focus_distance
from omplgrasp.collision import GridCollider
from omplgrasp.grasp import GraspChecker
from omplgrasp.gripper import Gripper
from omplgrasp.plan import same_q
from omplgrasp.problem import Fields, GraspProblem
from omplgrasp.scene import Scene
from omplgrasp.tracking import estimate_motion, fields_hold

SIZE = 160
#: A 20 x 20 box at the centre, the small gripper above it, its fingertips towards it.
CONFIG = {
    "scene": {"polygons": {"shape": [SIZE, SIZE], "target": [[70, 70], [90, 70], [90, 90], [70, 90]]}},
    "gripper": SMALL_GRIPPER,
    "start": [80, 15, 0.0, 40],
    "planner": {"name": "potential_bfs", "time_limit": 20.0, "seed": 1, "stop": "first"},
}


def block(x0: int, y0: int, x1: int, y1: int) -> np.ndarray:
    """An obstacle bitmap: cells x0..x1-1, y0..y1-1."""
    mask = np.zeros((SIZE, SIZE), bool)
    mask[max(0, y0) : max(0, y1), max(0, x0) : max(0, x1)] = True
    return mask


def free_in(target: np.ndarray, obstacles: np.ndarray, gripper, path: np.ndarray) -> bool:
    """Whether every state every half cell along ``path`` is free on a grid of these bitmaps."""
    collider = GridCollider(Scene.from_masks(target, obstacles), gripper)
    qs = dense_states(_radius(gripper), path, 0.5)
    return bool((collider.codes(qs, early=True) == 0).all())


def stable_in(target: np.ndarray, obstacles: np.ndarray, gripper, q) -> bool:
    """Whether ``q`` is a stable, free grasp on a grid of these bitmaps."""
    scene = Scene.from_masks(target, obstacles)
    check = GraspChecker(scene, gripper, min_overlap=1.0).check(q)
    return bool(check.stable and GridCollider(scene, gripper).is_free(q))


class _radius:
    """What :func:`support.dense_states` reads of a problem: the gripper's radius."""

    def __init__(self, gripper):
        self.gripper = gripper


def assert_valid(rp: Replanner, res, target, obstacles) -> None:
    """A solved result: path from the start to its best grasp, free and stable on
    this frame's own grid (built here), as :func:`omplgrasp.plan` checks it."""
    assert res.solved, res.reason
    g = rp.problem.gripper
    assert same_q(res.path[0], rp.problem.start)
    assert same_q(res.path[-1], res.grasps[0].q)
    assert free_in(target, obstacles, g, res.path)
    for grasp in res.grasps:
        assert stable_in(target, obstacles, g, grasp.q)


@pytest.fixture
def first():
    rp = Replanner(copy.deepcopy(CONFIG))
    res = rp.plan()
    assert res.solved and not res.stats["reused"] and res.stats["replan"] == "first_frame"
    return rp, res


def test_an_unchanged_frame_keeps_the_problem_and_reuses_the_result(first):
    rp, res = first
    problem = rp.problem
    target, obstacles = problem.scene.target.copy(), problem.scene.obstacles.copy()
    again = rp.plan(obstacles=obstacles)
    assert again.stats["reused"] and again.stats["replan"] == "reused"
    assert rp.problem is problem  # nothing rebuilt
    assert np.array_equal(again.path, res.path)
    assert [g.q for g in again.grasps] == [g.q for g in res.grasps]
    assert_valid(rp, again, target, obstacles)
    assert (rp.frames, rp.reused) == (2, 1)


def test_an_obstacle_moved_far_away_reuses_the_old_result_verified(first):
    rp, res = first
    target = rp.problem.scene.target
    for x in (5, 8, 11):  # a block in the bottom-left corner, a few cells a frame
        obstacles = block(x, 140, x + 10, 150)
        again = rp.plan(obstacles=obstacles)
        assert again.stats["reused"] and again.stats["replan"] == "reused"
        assert again.stats["fields_s"] == 0.0  # far from the grasp: the last fields provably hold there
        assert np.array_equal(again.path, res.path)
        assert_valid(rp, again, target, obstacles)
        assert np.array_equal(rp.problem.scene.obstacles, obstacles)  # the frame's own problem
        # the records are the new frame's: its fields, not the first frame's
        assert again.grasps[0].focus_distance == focus_distance(rp.problem.fields.focus, again.grasps[0].q)
        assert again.grasps[0].potential == rp.problem.potential.value(again.grasps[0].q)
    assert rp.reused == 3


def test_a_moved_obstacle_that_cuts_the_old_path_forces_a_new_free_path(first):
    rp, res = first
    target = rp.problem.scene.target
    # a block on the old path's transit, away from the start and the grasp
    mid = res.path[len(res.path) // 2 - 1]
    cut = None
    for dy in range(-20, 21, 2):
        obstacles = block(int(mid[0]) - 6, int(mid[1]) + dy, int(mid[0]) + 6, int(mid[1]) + dy + 4)
        start_free = GridCollider(Scene.from_masks(target, obstacles), rp.problem.gripper).is_free(
            rp.problem.start
        )
        if start_free and not free_in(target, obstacles, rp.problem.gripper, res.path):
            cut = obstacles
            break
    assert cut is not None, "no block on the old path found"
    again = rp.plan(obstacles=cut)
    # the grasp holds: the path is repaired (its free prefix re-connected), not searched for anew
    assert not again.stats["reused"] and again.stats["replan"] == "repaired"
    assert again.stats["repaired"] and not again.stats["tracked"] and rp.repaired == 1
    assert same_q(again.grasps[0].q, res.grasps[0].q)
    assert_valid(rp, again, target, cut)
    assert not np.array_equal(again.path, res.path)


def test_an_obstacle_moved_onto_the_grasp_gives_a_new_grasp(first):
    rp, res = first
    target = rp.problem.scene.target
    g = rp.problem.gripper
    old = res.grasps[0].q
    f1, f2, _ = g.polygons(old)
    cx, cy = np.asarray(f1).mean(axis=0)  # where finger 1 closes on the target
    obstacles = block(int(cx) - 2, int(cy) - 2, int(cx) + 3, int(cy) + 3) & ~target
    assert not stable_in(target, obstacles, g, old)
    again = rp.plan(obstacles=obstacles)
    assert not again.stats["reused"] and again.stats["replan"] == "grasp_lost"
    assert_valid(rp, again, target, obstacles)
    assert not same_q(again.grasps[0].q, old)


def test_a_new_start_plans_from_it(first):
    rp, res = first
    again = rp.plan(start=[30, 30, 0.0, 40])
    assert again.stats["replan"] == "start_moved" and not again.stats["reused"]
    assert same_q(again.path[0], (30, 30, 0.0, 40))
    assert_valid(rp, again, rp.problem.scene.target, rp.problem.scene.obstacles)
    # and the next frame keeps that start
    assert rp.plan().stats["reused"]


def test_a_camera_frame_is_segmented_and_an_identical_one_reused():
    img = np.full((SIZE, SIZE), 220, np.uint8)
    img[70:90, 70:90] = 40  # the target, dark on a bright table
    img[140:150, 5:15] = 40  # an obstacle
    raw = copy.deepcopy(CONFIG)
    raw["scene"] = {"image": img}
    rp = Replanner(raw)
    res = rp.plan()
    assert res.solved
    target, obstacles = rp.problem.scene.target.copy(), rp.problem.scene.obstacles.copy()
    assert obstacles[145, 10] and target[80, 80]
    again = rp.plan(image=img.copy())
    assert again.stats["reused"] and rp.problem.scene.obstacles[145, 10]
    moved = img.copy()
    moved[140:150, 5:15] = 220
    moved[140:150, 9:19] = 40  # the obstacle moved 4 cells
    third = rp.plan(image=moved)
    assert third.stats["reused"] and rp.problem.scene.obstacles[145, 18]
    assert_valid(rp, third, rp.problem.scene.target, rp.problem.scene.obstacles)


def test_bad_frames_are_one_line_errors(first):
    rp, _ = first
    with pytest.raises(SceneError, match="new Replanner"):  # a frame is a scene (docs/LIBRARY.md), not config
        rp.plan(obstacles=np.zeros((SIZE, SIZE + 1), bool))
    with pytest.raises(SceneError, match="^replan: target is 161x160, the first frame 160x160"):
        Replanner(copy.deepcopy(CONFIG)).plan(target=np.zeros((SIZE, SIZE + 1), bool))  # its first frame
    with pytest.raises(ConfigError, match="not both"):
        rp.plan(image=np.zeros((SIZE, SIZE), np.uint8), obstacles=np.zeros((SIZE, SIZE), bool))
    with pytest.raises(ConfigError, match="obstacles"):
        rp.plan(obstacles=[[0, 1]])
    with pytest.raises(ConfigError, match="start"):
        rp.plan(start=[1, 2, 3])
    with pytest.raises(PlanningError, match="start"):
        rp.plan(obstacles=block(70, 5, 90, 25))  # onto the start
    assert rp.frames == 1  # failed frames change nothing


@settings(
    max_examples=12,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)
@given(
    moves=st.lists(
        st.tuples(
            st.integers(0, SIZE - 12), st.integers(30, SIZE - 12), st.integers(4, 12), st.integers(4, 12)
        ),
        min_size=2,
        max_size=4,
    )
)
def test_every_path_after_random_obstacle_moves_is_free_in_its_frame(first, moves):
    rp, _ = first
    target, gripper = rp.problem.scene.target, rp.problem.gripper
    for x, y, w, h in moves:
        obstacles = block(x, y, x + w, y + h) & ~target
        if not GridCollider(Scene.from_masks(target, obstacles), gripper).is_free(rp.problem.start):
            continue
        res = rp.plan(obstacles=obstacles)
        if res.solved:
            assert_valid(rp, res, target, obstacles)
        else:
            assert not res.stats["reused"] and len(res.path) == 0


def test_the_problem_of_a_frame_is_the_one_build_problem_makes(first):
    """The fields and the start of a re-planned frame are those a cold build gives."""
    from omplgrasp.config import parse_config
    from omplgrasp.problem import build_problem

    rp, _ = first
    target = rp.problem.scene.target
    obstacles = block(20, 100, 40, 120)
    rp.plan(obstacles=obstacles)
    raw = copy.deepcopy(CONFIG)
    raw["scene"] = {"target_mask": target, "obstacle_mask": obstacles}
    cold: GraspProblem = build_problem(parse_config(raw))
    assert np.array_equal(cold.fields.border, rp.problem.fields.border)
    assert np.array_equal(cold.fields.focus, rp.problem.fields.focus)
    assert cold.start == rp.problem.start


def _fields_problem(target, obstacles, connectivity):
    scene = Scene.from_masks(target, obstacles)
    gripper = Gripper(finger_length=8, finger_thickness=2, palm_thickness=2, min_opening=0, max_opening=12)
    fields = Fields.compute(scene, connectivity)
    return GraspProblem(scene, gripper, fields=fields), scene, fields


N = 64
_box = st.tuples(st.integers(0, N - 1), st.integers(0, N - 1), st.integers(1, 8), st.integers(1, 8))


@settings(max_examples=150, deadline=None, derandomize=True)
@given(
    boxes=st.lists(_box, min_size=1, max_size=5),
    shift=st.tuples(st.integers(-6, 6), st.integers(-6, 6)),
    toggles=st.lists(st.tuples(st.integers(0, N - 1), st.integers(0, N - 1)), max_size=4),
    q=st.tuples(st.integers(16, 48), st.integers(16, 48)),
    connectivity=st.sampled_from([4, 8]),
)
def test_fields_said_to_hold_near_a_grasp_are_the_new_fields_there(boxes, shift, toggles, q, connectivity):
    """Against a recomputation: where :func:`fields_hold` says the last fields hold,
    the new scene's fields are equal to them, cell by cell (the first box moved,
    a few cells toggled)."""
    target = np.zeros((N, N), bool)
    target[28:36, 26:38] = True

    def draw(bs):
        m = np.zeros((N, N), bool)
        for x, y, w, h in bs:
            m[max(0, y) : max(0, y + h), max(0, x) : max(0, x + w)] = True
        return m

    before = draw(boxes) & ~target
    (x, y, w, h), rest = boxes[0], boxes[1:]
    after = draw([(x + shift[0], y + shift[1], w, h), *rest])
    for tx, ty in toggles:
        after[ty, tx] = not after[ty, tx]
    after &= ~target
    base, _, old = _fields_problem(target, before, connectivity)
    scene = Scene.from_masks(target, after)
    qq = (float(q[0]), float(q[1]), 0.0, 12.0)
    if fields_hold(base, scene, [qq]):
        new = Fields.compute(scene, connectivity)
        r = int(np.ceil(base.gripper.radius)) + 3
        win = (slice(max(0, q[1] - r), q[1] + r + 1), slice(max(0, q[0] - r), q[0] + r + 1))
        assert np.array_equal(new.border[win], old.border[win])
        assert np.array_equal(new.focus[win], old.focus[win])


def test_fields_hold_far_from_a_change_and_not_near_it():
    target = np.zeros((120, 120), bool)
    target[50:70, 50:70] = True
    before = np.zeros_like(target)
    before[100:106, 5:11] = True
    base, _, _ = _fields_problem(target, before, 4)
    grasp = (60.0, 60.0, 0.0, 12.0)
    moved = np.zeros_like(target)
    moved[100:106, 8:14] = True  # far from the grasp: values there are below the change's
    assert fields_hold(base, Scene.from_masks(target, moved), [grasp])
    close = np.zeros_like(target)
    close[50:56, 40:46] = True  # within the grasp's reach
    assert not fields_hold(base, Scene.from_masks(target, close), [grasp])
    other = target.copy()
    other[70, 50] = True  # another target: other seeds
    assert not fields_hold(base, Scene.from_masks(other, moved), [grasp])


def test_a_gap_opened_far_from_the_grasp_that_shortens_its_fields_is_seen():
    """Freed cells count by their neighbours' values: a wall between the target
    and the grasp, opened outside the grasp's reach, shortens the fields there."""
    target = np.zeros((64, 64), bool)
    target[28:36, 8:16] = True
    wall = np.zeros_like(target)
    wall[:60, 30:32] = True  # the way round is by the bottom rows
    base, _, old = _fields_problem(target, wall, 4)
    grasp = (50.0, 10.0, 0.0, 12.0)
    opened = wall.copy()
    opened[30:34, 30:32] = False  # a gap 20 and more cells from the grasp's window
    scene = Scene.from_masks(target, opened)
    new = Fields.compute(scene, 4)
    assert new.focus[10, 50] < old.focus[10, 50] and new.border[10, 50] < old.border[10, 50]
    assert not fields_hold(base, scene, [grasp])


# -- tracking a moved target ---------------------------------------------------------


def moved(mask: np.ndarray, dx: float, dy: float, degrees: float) -> np.ndarray:
    """``mask`` turned by ``degrees`` about its centroid and shifted by (dx, dy), nearest cell."""
    cy, cx = np.argwhere(mask).mean(axis=0)
    m = cv2.getRotationMatrix2D((float(cx), float(cy)), degrees, 1.0)
    m[:, 2] += (dx, dy)
    return cv2.warpAffine(mask.astype(np.uint8), m, mask.shape[::-1], flags=cv2.INTER_NEAREST) > 0


def jittered(mask: np.ndarray, seed: int) -> np.ndarray:
    """A noisy segmentation of ``mask``: cells of its boundary dropped and cells just outside
    added at random (a cell of jitter)."""
    rng = np.random.default_rng(seed)
    m = mask.astype(np.uint8)
    edge = mask & ~(cv2.erode(m, np.ones((3, 3), np.uint8)) > 0)
    ring = (cv2.dilate(m, np.ones((3, 3), np.uint8)) > 0) & ~mask
    return (mask & ~(edge & (rng.random(mask.shape) < 0.3))) | (ring & (rng.random(mask.shape) < 0.3))


@pytest.fixture
def bar():
    return bar_frame()


def bar_frame():
    """A first frame whose target is a 14 x 30 bar, obstacles in a corner."""
    target = block(73, 65, 87, 95)
    obstacles = block(5, 140, 15, 150)
    raw = copy.deepcopy(CONFIG)
    raw["scene"] = {"target_mask": target, "obstacle_mask": obstacles}
    rp = Replanner(raw)
    res = rp.plan()
    assert res.solved
    return rp, res, target, obstacles


def test_a_moving_target_is_tracked_not_planned_again(bar):
    rp, res, target, obstacles = bar
    for k in range(1, 6):  # drifting 1.5 cells and turning 0.5 degrees a frame
        t = moved(target, 1.2 * k, 0.9 * k, 0.5 * k)
        again = rp.plan(target=t, obstacles=obstacles & ~t)
        assert again.stats["replan"] == "tracked", (k, again.stats["replan"])
        assert again.stats["tracked"] and not again.stats["reused"] and not again.stats["repaired"]
        assert_valid(rp, again, t, obstacles & ~t)
        # measured in the frame's own fields, as a cold build of the frame makes them
        assert again.grasps[0].potential == rp.problem.potential.value(again.grasps[0].q)
        assert again.grasps[0].focus_distance == focus_distance(rp.problem.fields.focus, again.grasps[0].q)
    assert (rp.frames, rp.tracked, rp.reused) == (6, 5, 0)
    # the grasp moved with the target
    cx0, cy0 = np.argwhere(target).mean(axis=0)[::-1]
    cx, cy = np.argwhere(t).mean(axis=0)[::-1]
    q0, q = res.grasps[0].q, again.grasps[0].q
    assert abs((q[0] - q0[0]) - (cx - cx0)) < 2 and abs((q[1] - q0[1]) - (cy - cy0)) < 2


def test_an_obstacle_on_the_carried_grasp_falls_back_to_a_full_plan(bar):
    rp, res, target, obstacles = bar
    t = moved(target, 2, 1, 1.0)
    motion = estimate_motion(target, t)
    assert motion is not None
    carried = motion.configuration(res.grasps[0].q)
    f1, _, _ = rp.problem.gripper.polygons(carried)
    cx, cy = np.asarray(f1).mean(axis=0)  # where finger 1 would close on the moved target
    o = (obstacles | block(int(cx) - 3, int(cy) - 3, int(cx) + 4, int(cy) + 4)) & ~t
    assert not stable_in(t, o, rp.problem.gripper, carried)
    again = rp.plan(target=t, obstacles=o)
    assert again.stats["replan"] == "grasp_lost"
    assert not (again.stats["tracked"] or again.stats["reused"] or again.stats["repaired"])
    assert_valid(rp, again, t, o)
    assert rp.tracked == 0


def test_a_target_turned_a_lot_gives_a_valid_result_either_way(bar):
    rp, res, target, obstacles = bar
    for degrees in (40, 80):
        t = moved(target, 0, 0, degrees)
        again = rp.plan(target=t, obstacles=obstacles & ~t)
        assert_valid(rp, again, t, obstacles & ~t)
        if again.stats["tracked"]:  # carried with the estimated turn: the bar's own
            assert abs(wrap(again.grasps[0].q[2] - res.grasps[0].q[2] - math.radians(-degrees))) < 0.15


def test_segmentation_noise_is_tracked_through(bar):
    rp, res, target, obstacles = bar
    for k in range(1, 6):
        t = jittered(moved(target, k, 0.5 * k, 0.4 * k), seed=k)
        again = rp.plan(target=t, obstacles=obstacles & ~t)
        assert_valid(rp, again, t, obstacles & ~t)
        assert again.stats["replan"] != "shape_changed"
    assert rp.tracked + rp.repaired >= 4


def test_the_motion_estimate_is_the_motion_under_noise():
    target = block(60, 50, 74, 80)
    for k, (dx, dy, deg) in enumerate([(0, 0, 0), (3, -2, 0), (1.5, 1, 2.0), (-2, 4, -5.0), (0, 0, 20.0)]):
        t = moved(target, dx, dy, deg)
        for a, b in ((target, t), (jittered(target, 2 * k), jittered(t, 2 * k + 1))):
            m = estimate_motion(a, b)
            assert m is not None
            # cv2 turns counter-clockwise on screen (y down): our angle is minus its own
            assert abs(wrap(m.angle + math.radians(deg))) < 0.05
            cy, cx = np.argwhere(target).mean(axis=0)
            x, y, _, _ = m.configuration((cx, cy, 0.0, 0.0))
            cyn, cxn = np.argwhere(t).mean(axis=0)
            assert math.hypot(x - cxn, y - cyn) < 1.0


def test_a_shape_change_is_not_taken_for_a_motion(bar):
    rp, res, target, obstacles = bar
    assert estimate_motion(target, block(66, 72, 96, 86)) is not None  # the bar turned a quarter: a motion
    longer = block(73, 65, 87, 105)  # a third longer
    ell = block(73, 65, 87, 95) & ~block(80, 65, 87, 80)  # an L
    assert (
        estimate_motion(target, block(70, 70, 90, 91)) is None
    )  # 14 x 30 -> 20 x 21: the area, not the shape
    for changed in (longer, ell):
        assert estimate_motion(target, changed) is None
        again = rp.plan(target=changed, obstacles=obstacles & ~changed)
        assert not again.stats["tracked"]
        assert_valid(rp, again, changed, obstacles & ~changed)
        if changed is longer:  # the last grasp, near the top, holds as it is: kept, checked exactly
            assert again.stats["replan"] == "reshaped" and not again.stats["reused"]
            assert same_q(again.grasps[0].q, res.grasps[0].q)
        else:  # the L cut it away: a grasp closed again near it, or a full plan
            assert not stable_in(changed, obstacles & ~changed, rp.problem.gripper, res.grasps[0].q)
            assert again.stats["replan"] in ("reshaped", "shape_changed") and not again.stats["reused"]
        back = rp.plan(target=target, obstacles=obstacles)  # back for the next
        assert_valid(rp, back, target, obstacles)


def test_a_grid_updated_from_the_last_frame_answers_as_a_new_one(bar):
    """The collision grid and grasp checker made incrementally over frames answer every
    footprint test, grasp test and closing as ones built whole for the frame."""
    rp, _, target, obstacles = bar
    g = rp.problem.gripper
    checker = rp.problem.checker
    rng = np.random.default_rng(3)
    for k in range(1, 6):
        t = moved(target, 2 * k, -k, 3.0 * k)
        o = (obstacles | block(20 + 9 * k, 30, 32 + 9 * k, 44)) & ~t
        scene = Scene.from_masks(t, o)
        checker = checker.updated(scene)
        fresh = GraspChecker(scene, g, min_overlap=1.0)
        qs = np.column_stack(
            [
                rng.uniform(40, 120, 4000),
                rng.uniform(30, 120, 4000),
                rng.uniform(-np.pi, np.pi, 4000),
                rng.uniform(g.min_opening, g.max_opening, 4000),
            ]
        )
        assert np.array_equal(checker.collider.codes(qs, early=False), fresh.collider.codes(qs, early=False))
        for a, b in zip(checker.close_many(qs[:1500]), fresh.close_many(qs[:1500])):
            assert np.array_equal(a, b, equal_nan=True)
        assert [checker.check(q).reason for q in qs[:300]] == [fresh.check(q).reason for q in qs[:300]]
