"""Invariants under fuzzing for re-planning (:class:`omplgrasp.Replanner`): random
first frames, grippers and potentials, then a few frames whose target moves,
turns, changes shape or is segmented with noise, and whose obstacles move.

Every result a frame returns is checked in that frame alone, with objects built
here from the frame's own bitmaps: each grasp stable by a grasp checker of the
frame's scene and free by FCL, the path from the start to the best grasp, in
bounds and free by FCL at every quarter cell of footprint travel.  A full search
inside the replanner stops by a count of termination calls (never the clock);
hypothesis is seeded.
"""

from __future__ import annotations

import copy
from types import SimpleNamespace
from unittest import mock

import cv2
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from support import fcl_collisions
from test_fuzz import FUZZ, counted
from test_replan import jittered, moved

import omplgrasp.replan
from omplgrasp import PlanningError, Replanner
from omplgrasp.collision import GridCollider
from omplgrasp.grasp import GraspChecker
from omplgrasp.gripper import Gripper
from omplgrasp.plan import same_q
from omplgrasp.scene import Scene

SIZE = 120


def polygon_mask(cx: float, cy: float, a: float, b: float, degrees: float, kind: str) -> np.ndarray:
    mask = np.zeros((SIZE, SIZE), np.uint8)
    if kind == "ellipse":
        cv2.ellipse(mask, (round(cx), round(cy)), (round(a / 2), round(b / 2)), degrees, 0, 360, 1, -1)
    else:
        box = cv2.boxPoints(((cx, cy), (a, b), degrees))
        cv2.fillConvexPoly(mask, np.round(box).astype(np.int32), 1)
    return mask > 0


@st.composite
def first_frames(draw):
    length = draw(st.floats(8, 20))
    top = draw(st.floats(14, 40))
    gripper = {
        "finger_length": length,
        "finger_thickness": draw(st.floats(2, 5)),
        "palm_thickness": draw(st.floats(2, 5)),
        "min_opening": 0.0,
        "max_opening": top,
    }
    target = polygon_mask(
        draw(st.floats(45, 75)),
        draw(st.floats(45, 75)),
        draw(st.floats(6, 0.8 * top)),
        draw(st.floats(6, 30)),
        draw(st.floats(0, 180)),
        draw(st.sampled_from(["box", "box", "ellipse"])),
    )
    blocks = draw(
        st.lists(st.tuples(st.integers(0, SIZE - 8), st.integers(0, SIZE - 8), st.integers(3, 8)), max_size=4)
    )
    potential = draw(st.sampled_from(["paper", "navigation", "combined"]))
    raw = {
        "scene": {"target_mask": target, "obstacle_mask": obstacles_of(blocks, target)},
        "gripper": gripper,
        "start": [SIZE / 2, 8 + length / 2, 0.0, top],
        "planner": {
            "name": "potential_bfs",
            "seed": draw(st.integers(1, 1000)),
            "time_limit": 600.0,
            "stop": "first",
            "params": {"potential": potential},
        },
    }
    return raw, blocks


def obstacles_of(blocks, target: np.ndarray) -> np.ndarray:
    """Square obstacles, none within two cells of the target."""
    mask = np.zeros((SIZE, SIZE), bool)
    for x, y, s in blocks:
        mask[max(0, y) : max(0, y + s), max(0, x) : max(0, x + s)] = True
    near = cv2.dilate(target.astype(np.uint8), np.ones((5, 5), np.uint8)) > 0
    return mask & ~near


CHANGES = st.one_of(
    st.tuples(st.just("move"), st.floats(-4, 4), st.floats(-4, 4), st.floats(-8, 8)),
    st.tuples(st.just("jitter"), st.floats(-3, 3), st.floats(-3, 3), st.integers(0, 1000)),
    st.tuples(st.just("grow"), st.integers(-1, 1), st.integers(-1, 1), st.integers(2, 6)),
    st.tuples(st.just("cut"), st.integers(0, 3), st.integers(2, 8), st.just(0)),
    st.tuples(st.just("obstacle"), st.integers(0, SIZE - 8), st.integers(0, SIZE - 8), st.integers(3, 10)),
    st.tuples(st.just("on_path"), st.floats(0.2, 0.9), st.floats(-6, 6), st.integers(2, 6)),
)


def changed(target: np.ndarray, blocks: list, change, path) -> tuple[np.ndarray, list]:
    """The next frame's target and obstacle squares; ``path`` the last frame's."""
    kind, a, b, c = change
    if kind == "on_path":  # a square across the last path (a repair, or a full plan)
        if len(path) < 2:
            return target, blocks
        q = path[min(len(path) - 1, int(a * len(path)))]
        return target, [*blocks[1:], (int(q[0] + b) - c // 2, int(q[1] - b) - c // 2, c)]
    if kind == "move":
        return moved(target, a, b, c), blocks
    if kind == "jitter":
        return jittered(moved(target, a, b, 0.0), seed=c), blocks
    if kind == "grow":  # a bulge on one side
        ys, xs = np.nonzero(target)
        cy, cx = int(ys.mean()), int(xs.mean())
        x = (xs.max() if a > 0 else xs.min() if a < 0 else cx) - c // 2
        y = (ys.max() if b > 0 else ys.min() if b < 0 else cy) - c // 2
        out = target.copy()
        out[max(0, y) : y + c, max(0, x) : x + c] = True
        return out, blocks
    if kind == "cut":  # a strip off one side
        ys, xs = np.nonzero(target)
        out = target.copy()
        if a == 0:
            out[:, xs.min() : xs.min() + b] = False
        elif a == 1:
            out[:, xs.max() - b + 1 :] = False
        elif a == 2:
            out[ys.min() : ys.min() + b, :] = False
        else:
            out[ys.max() - b + 1 :, :] = False
        return (out if out.sum() >= 12 else target), blocks
    return target, [*blocks[1:], (a, b, c)]  # the oldest obstacle moved elsewhere


def assert_valid_in_frame(raw: dict, res, target: np.ndarray, obstacles: np.ndarray, start) -> None:
    """The result checked by objects of this frame's own bitmaps (none of the replanner's)."""
    assert res.status in {"exact_solution", "timeout", "exhausted", "infeasible"}, res.status
    if not res.solved:
        assert res.grasps == [] and len(res.path) == 0 and res.reason
        return
    g = raw["gripper"]
    gripper = Gripper(**g)
    scene = Scene.from_masks(target, obstacles)
    frame = SimpleNamespace(scene=scene, gripper=gripper)
    collider = GridCollider(scene, gripper)
    checker = GraspChecker(scene, gripper, collider=collider)
    for grasp in res.grasps:
        check = checker.check(grasp.q)
        assert check.stable, (grasp.q, check.reason)
        assert collider.is_free(grasp.q)
        assert fcl_collisions(frame, np.asarray([grasp.q]), 0.25) == []
    path = np.asarray(res.path)
    assert same_q(path[0], start)
    assert same_q(path[-1], res.grasps[0].q)
    assert ((path[:, :2] >= 0) & (path[:, :2] <= SIZE - 1)).all()
    assert fcl_collisions(frame, path, 0.25) == []


def counted_plans(calls: int):
    """``omplgrasp.replan``'s full plans stopped by a count of termination calls."""
    run = omplgrasp.replan.run_problem

    def run_counted(problem, cfg, **keywords):
        return run(problem, cfg, termination=counted(calls)[0], **keywords)

    return mock.patch.object(omplgrasp.replan, "run_problem", run_counted)


def replay(raw: dict, blocks: list, changes: list, calls: int) -> None:
    target = raw["scene"]["target_mask"]
    start = raw["start"]
    with counted_plans(calls):
        rp = Replanner(copy.deepcopy(raw))
        try:
            res = rp.plan()
        except PlanningError:  # a start in collision: said so, and nothing planned
            assert not GridCollider(
                Scene.from_masks(target, raw["scene"]["obstacle_mask"]), Gripper(**raw["gripper"])
            ).is_free(start)
            return
        assert_valid_in_frame(raw, res, target, raw["scene"]["obstacle_mask"], start)
        for change in changes:
            new, blocks = changed(target, blocks, change, np.asarray(res.path))
            if not new.any():
                continue
            obstacles = obstacles_of(blocks, new)
            if not GridCollider(Scene.from_masks(new, obstacles), Gripper(**raw["gripper"])).is_free(start):
                continue
            target = new
            res = rp.plan(target=target, obstacles=obstacles)
            assert_valid_in_frame(raw, res, target, obstacles, start)


@settings(FUZZ, max_examples=40)
@given(first_frames(), st.lists(CHANGES, min_size=2, max_size=4))
def test_every_replanned_frame_is_valid_in_its_own_scene(frame, changes):
    raw, blocks = frame
    replay(raw, blocks, changes, calls=300)


@pytest.mark.slow
@settings(FUZZ, max_examples=200)
@given(first_frames(), st.lists(CHANGES, min_size=3, max_size=8))
def test_every_replanned_frame_of_many_is_valid_in_its_own_scene(frame, changes):
    raw, blocks = frame
    replay(raw, blocks, changes, calls=600)
