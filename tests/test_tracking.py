"""Tracking through segmentation noise and shape changes: the carried grasp closed
again from a wider ring, a reshaped target carried as it last moved, and every
result of a noisy, reshaped, cluttered sequence valid in its own frame."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from test_replan import assert_valid, bar_frame, block, jittered, moved, stable_in

import omplgrasp.tracking as tracking
from omplgrasp.grasp import GraspChecker
from omplgrasp.plan import same_q
from omplgrasp.scene import Scene
from omplgrasp.tracking import estimate_motion, regrasp


@pytest.fixture
def bar():
    return bar_frame()


def bulge(target: np.ndarray, q, gripper) -> np.ndarray:
    """``target`` with a blob of segmentation noise where finger 1 of the grasp ``q``
    stands, a few cells deep: the grasp collides with the target there."""
    f1, _, _ = gripper.polygons(q)
    cx, cy = np.asarray(f1).mean(axis=0)
    out = target.copy()
    cv2.circle(out.view(np.uint8), (int(round(cx)), int(round(cy))), 3, 1, -1)
    return out


def test_a_grasp_a_bulge_hits_is_closed_again_from_the_wider_ring(bar, monkeypatch):
    rp, res, target, obstacles = bar
    g = rp.problem.gripper
    q = res.grasps[0].q
    t = bulge(target, q, g)
    scene = Scene.from_masks(t, obstacles & ~t)
    checker = GraspChecker(scene, g, min_overlap=1.0)
    assert not stable_in(t, obstacles & ~t, g, q)
    out = regrasp(checker, q)
    assert out is not None and out.stable
    assert stable_in(t, obstacles & ~t, g, out.q)  # on a grid built whole for the frame
    with monkeypatch.context() as m:  # the near ring alone: the bulge is in its way
        m.setattr(tracking, "REGRASP_RINGS", tracking.REGRASP_RINGS[:1])
        near = regrasp(checker, q)
    assert near is None  # the wider ring found what the near one could not


def test_a_grown_target_keeps_the_grasp_and_is_tracked_on_from_its_new_shape(bar):
    rp, res, target, obstacles = bar
    for k in range(1, 4):  # drifting: a velocity to carry a reshaped frame with
        t = moved(target, 1.0 * k, 0.5 * k, 0.3 * k)
        again = rp.plan(target=t, obstacles=obstacles & ~t)
        assert again.stats["replan"] in ("tracked", "repaired"), again.stats["replan"]
    grown = moved(block(73, 65, 87, 105), 4.0, 2.0, 1.2)  # a third longer, away from the grasp
    assert estimate_motion(t, grown) is None
    again = rp.plan(target=grown, obstacles=obstacles & ~grown)
    assert_valid(rp, again, grown, obstacles & ~grown)
    assert again.stats["replan"] == "reshaped" and not (again.stats["tracked"] or again.stats["reused"])
    for k in range(1, 3):  # the grown bar drifts on: tracked from its new shape
        t = moved(block(73, 65, 87, 105), 4.0 + k, 2.0 + 0.5 * k, 1.2 + 0.3 * k)
        on = rp.plan(target=t, obstacles=obstacles & ~t)
        assert_valid(rp, on, t, obstacles & ~t)
        assert on.stats["replan"] in ("tracked", "repaired"), on.stats["replan"]


def test_a_target_replaced_by_another_is_never_served_an_invalid_grasp(bar):
    rp, res, target, obstacles = bar
    other = np.zeros_like(target)  # elsewhere, another shape: the carried grasp misses it
    cv2.circle(other.view(np.uint8), (40, 115), 11, 1, -1)
    assert estimate_motion(target, other) is None
    again = rp.plan(target=other, obstacles=obstacles & ~other)
    assert_valid(rp, again, other, obstacles & ~other)
    assert again.stats["replan"] == "shape_changed"
    assert not same_q(again.grasps[0].q, res.grasps[0].q)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_every_result_of_a_noisy_reshaped_cluttered_sequence_is_valid(bar, seed):
    """Drift, jitter, every fourth frame grown or cut, an obstacle sweeping across the
    workspace: each result checked on a grid built whole for its frame."""
    rp, res, target, obstacles = bar
    rng = np.random.default_rng(seed)
    served = 0
    for k in range(1, 13):
        src = target
        if k % 4 == 0:
            src = block(73, 65, 87, 105) if rng.random() < 0.5 else block(73, 75, 87, 95)
        t = jittered(moved(src, 0.8 * k, 0.6 * k, 0.4 * k), seed=100 * seed + k)
        x = 20 + 9 * k
        o = (obstacles | block(x, 40 + int(rng.integers(-8, 9)), x + 8, 52)) & ~t
        if not GraspChecker(Scene.from_masks(t, o), rp.problem.gripper).collider.is_free(rp.problem.start):
            continue
        again = rp.plan(target=t, obstacles=o)
        assert_valid(rp, again, t, o)
        served += again.stats["replan"] in ("tracked", "repaired", "reshaped", "reused")
    assert served >= 6


def test_a_jittered_box_below_the_solidity_threshold_is_tracked_without_the_contour_lattice(bar, monkeypatch):
    """The border field of a tracked frame is narrowed as the track's shape is: a nearly
    convex bar whose jittered boundary lowers its solidity costs no lattice of closings."""
    import omplgrasp.replan as replan
    from omplgrasp.feasibility import MIN_SOLIDITY, solidity

    rp, res, target, obstacles = bar
    t = moved(target, 1.0, 0.5, 0.3)
    rows = np.flatnonzero(t.any(axis=1))
    for r in rows[2:-2:2]:  # every other row of the bar's sides dented 3 cells deep: a comb
        cols = np.flatnonzero(t[r])
        t[r, cols[:3]] = t[r, cols[-3:]] = False
    assert solidity(t) < MIN_SOLIDITY <= solidity(target)
    seen = []
    real = replan.Fields.compute

    def compute(scene, connectivity=4, checker=None, stop=None):
        seen.append(checker)
        return real(scene, connectivity, checker, stop)

    monkeypatch.setattr(replan.Fields, "compute", staticmethod(compute))
    again = rp.plan(target=t, obstacles=obstacles & ~t)
    assert again.stats["replan"] in ("tracked", "repaired", "reshaped"), again.stats["replan"]
    assert seen == [None]  # the frame's fields, unnarrowed
    assert_valid(rp, again, t, obstacles & ~t)  # (its cold build narrows them: a second call)


@pytest.mark.parametrize("q", [(100.0, 200.0, 0.3, 40.0), (311.5, 47.25, 3.1, 78.0), (5.0, 9.0, -3.14, 2.0)])
def test_a_rings_poses_are_its_shifts_turns_and_openings_nearest_first(q):
    """The closing poses of each ring: every turn, shift across and along, and opening
    (capped at the widest), in the order of their cost, ties as enumerated; bit for bit."""
    import math

    from omplgrasp.angles import wrap

    top, radius = 60.0, 23.5
    x, y, theta, d = q
    for ring in tracking.REGRASP_RINGS:
        rows, cost = [], []
        for dth in ring["turns"]:
            c, s = math.cos(theta + dth), math.sin(theta + dth)
            for du in ring["across"]:
                for dv in ring["along"]:
                    for extra in ring["openings"]:
                        pose = (
                            x + du * c - dv * s,
                            y + du * s + dv * c,
                            wrap(theta + dth),
                            min(top, d + extra),
                        )
                        rows.append(pose)
                        cost.append(abs(du) + abs(dv) + radius * abs(dth) + 0.01 * extra)
        want = np.array(rows, float)[np.argsort(cost, kind="stable")]
        got = tracking._ring(q, ring, top, radius)
        assert got.shape == want.shape and got.tobytes() == want.tobytes()


def test_a_bridges_free_rest_is_the_first_later_state_the_rest_of_the_transit_is_free_from():
    """``_free_rest``'s backward scan gives the index the quadratic definition does: the first
    state after ``bad`` that is free and from which the rest verifies (random walks through
    a cluttered scene, some with a non-finite state, openings out of bounds, turns past pi)."""
    from omplgrasp.benchmark import clutter_scene
    from omplgrasp.config import parse_config
    from omplgrasp.ompl.validity import verify_path
    from omplgrasp.problem import build_problem

    p = build_problem(parse_config(clutter_scene(2, 25, 200)))
    g = p.gripper

    def first(transit, bad):
        for j in range(bad + 1, len(transit)):
            if p.collider.is_free(transit[j]) and verify_path(p, transit[j:]) < 0:
                return j
        return None

    rng = np.random.default_rng(4)
    found = 0
    for trial in range(60):
        m = int(rng.integers(2, 16))
        start = [
            rng.uniform(0, 200),
            rng.uniform(0, 200),
            rng.uniform(-4, 4),
            rng.uniform(g.min_opening, g.max_opening),
        ]
        transit = np.array(start) + np.cumsum(rng.normal(0, [6, 6, 0.4, 3], (m, 4)), axis=0)
        if trial % 10 == 0:
            transit[rng.integers(m)] = np.nan
        for bad in range(-1, m - 1):
            want = first(transit, bad)
            assert tracking._free_rest(p, transit, bad) == want, (trial, bad)
            found += want is not None
    assert found > 20  # not only transits without a free rest
