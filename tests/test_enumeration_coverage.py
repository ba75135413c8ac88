"""What the whole-target enumeration covers beyond a fixed lattice (issue 21): the
orientations of the target's faces, the tight fits between the fingers, a regular step
from the sizes, and the words that say what was covered."""

from __future__ import annotations

import math

import numpy as np
import shapely
import shapely.affinity

from omplgrasp.candidates import Enumeration, enumerate_lattice, regular_orientations
from omplgrasp.config import parse_config
from omplgrasp.coverage import face_orientations
from omplgrasp.plan import plan
from omplgrasp.problem import build_problem


def _problem(target, gripper: dict, shape: int = 200, start=None):
    raw = {
        "scene": {
            "polygons": {"shape": [shape, shape], "target": [list(p) for p in target.exterior.coords[:-1]]}
        },
        "gripper": gripper,
        "start": start or [shape / 2, 26.0, 0.0, gripper["max_opening"]],
    }
    return raw, build_problem(parse_config(raw))


def _apart(a, b) -> np.ndarray:
    """Angular distance (radians) of each of ``a`` to the nearest of ``b``."""
    a, b = np.atleast_1d(a)[:, None], np.atleast_1d(b)[None, :]
    return np.abs(np.remainder(a - b + math.pi, 2 * math.pi) - math.pi).min(axis=1)


def _rotated_box(width: float, length: float, degrees: float, c: float = 100.0):
    box = shapely.box(c - width / 2, c - length / 2, c + width / 2, c + length / 2)
    return shapely.affinity.rotate(box, degrees, origin=(c, c))


#: fingers long against the part: a 2.5-degree tilt widens it past the opening
LONG_FINGERS = {"finger_length": 40, "finger_thickness": 4, "palm_thickness": 4, "min_opening": 0}


def _tilted_part():
    """A part 30 wide and 80 long, its faces 2.5 degrees off every 5-degree step, and an
    opening 0.6 cells wider than its cells' extent across at its own tilt."""
    part = _rotated_box(30, 80, 2.5)
    _, probe = _problem(part, {**LONG_FINGERS, "max_opening": 40})
    rows, cols = np.nonzero(probe.scene.target)
    a = math.radians(2.5)
    across = cols * math.cos(a) + rows * math.sin(a)
    return part, float(np.ptp(across)) + 0.6


def test_face_orientations_of_a_tilted_rectangle():
    part, _ = _tilted_part()
    _, problem = _problem(part, {**LONG_FINGERS, "max_opening": 40})
    found = face_orientations(problem.scene.target)
    faces = np.radians([2.5, 92.5, -177.5, -87.5])
    assert len(found) == 4
    assert _apart(found, faces).max() < math.radians(0.6)
    # a disc has no dominant face
    disc = shapely.Point(100, 100).buffer(30, quad_segs=64)
    _, round_problem = _problem(disc, {**LONG_FINGERS, "max_opening": 70})
    assert len(face_orientations(round_problem.scene.target)) == 0


def test_face_aligned_grasp_of_a_part_off_every_lattice_step():
    """Across the part a grasp fits along the whole finger only aligned with its faces:
    72 orientations (5-degree steps) hold only grasps near its ends, the face-aligned
    orientations one along the fingers."""
    part, opening = _tilted_part()
    _, problem = _problem(part, {**LONG_FINGERS, "max_opening": opening})
    across = np.radians([2.5, -177.5])  # closing across the 30-wide part

    def grasps(faces: bool) -> list:
        enum = enumerate_lattice(
            problem.checker, problem.fields.focus, orientations=72, openings=1, faces=faces, tight=True
        )
        return [c for c in enum.candidates if _apart(c.q[2], across)[0] < math.radians(6)]

    lattice, aligned = grasps(False), grasps(True)
    assert not any(_apart(c.q[2], across)[0] < math.radians(2) for c in lattice)
    faced = [c for c in aligned if _apart(c.q[2], across)[0] < math.radians(0.6)]
    assert faced
    assert max(c.grasp.overlap for c in faced) > max(c.grasp.overlap for c in lattice) + 10


#: the issue's tight fit: a part 63.2 cells wide, an opening of 64
WIDE_GRIPPER = {
    "finger_length": 30,
    "finger_thickness": 6,
    "palm_thickness": 8,
    "min_opening": 0,
    "max_opening": 64,
}


def test_tight_fit_is_found():
    part = _rotated_box(63.2, 120, 0.0)
    _, problem = _problem(part, WIDE_GRIPPER)
    across = np.array([0.0, -math.pi])

    def enum(tight: bool) -> Enumeration:
        return enumerate_lattice(
            problem.checker, problem.fields.focus, orientations=72, openings=1, tight=tight
        )

    lattice, centred = enum(False), enum(True)
    assert not any(_apart(c.q[2], across)[0] < 1e-6 for c in lattice.candidates)
    fits = [c for c in centred.candidates if _apart(c.q[2], across)[0] < 1e-6]
    assert fits and centred.tight > 0
    for c in fits:
        assert problem.checker.check(c.q).stable  # the project's own test, at the grasp
        assert c.q[3] < 64


def test_pruned_poses_would_have_closed_on_nothing():
    """``prune`` passes by the poses with no target between the fingers: the same grasps
    from fewer poses (a concave part among obstacles, three openings)."""
    you = (
        shapely.box(60, 60, 80, 140)
        .union(shapely.box(60, 120, 140, 140))
        .union(shapely.box(120, 60, 140, 140))
    )
    raw, _ = _problem(you, {**LONG_FINGERS, "finger_length": 20, "max_opening": 34})
    raw["scene"]["polygons"]["obstacles"] = [
        [[95, 70], [105, 70], [105, 80], [95, 80]],
        [[40, 100], [48, 100], [48, 108], [40, 108]],
        [[150, 50], [156, 50], [156, 58], [150, 58]],
    ]
    problem = build_problem(parse_config(raw))
    kw = dict(orientations=36, openings=3, faces=True, tight=True)
    full = enumerate_lattice(problem.checker, problem.fields.focus, **kw)
    pruned = enumerate_lattice(problem.checker, problem.fields.focus, prune=True, **kw)
    assert full.candidates and pruned.poses < 0.7 * full.poses
    assert [(c.q, c.pregrasp) for c in pruned.candidates] == [(c.q, c.pregrasp) for c in full.candidates]


def test_regular_step_follows_the_sizes():
    small = _problem(_rotated_box(6, 6, 0.0), {**LONG_FINGERS, "max_opening": 16})[1]
    large = _problem(_rotated_box(30, 80, 0.0), {**LONG_FINGERS, "max_opening": 40})[1]
    assert regular_orientations(small.checker) == 36  # the fewest
    assert regular_orientations(large.checker) == 72  # the most
    rows, cols = np.nonzero(large.scene.target)
    radius = np.hypot(cols - cols.mean(), rows - rows.mean()).max() + 1.0
    reach = min(radius, large.gripper.radius)  # a finger's contact turns by a cell a step
    assert regular_orientations(large.checker, bounds=(36, 1000)) == math.ceil(2 * math.pi * reach) > 72


def test_describe_says_what_was_covered():
    plain = Enumeration([], 72, 1.0, 3, 72, 1000, True)
    assert plain.describe() == "72 orientations, spacing 1 cell, 3 openings, 1000 poses tried"
    more = Enumeration([], 72, 1.0, 1, 76, 900, True, faces=4, tight=12)
    assert more.describe() == (
        "76 orientations (72 regular, 4 face-aligned), spacing 1 cell, 1 openings, "
        "12 tight-fit centres, 900 poses tried"
    )
    cut = Enumeration([], 72, 0.5, 1, 10, 90, False, faces=2, tight=0)
    assert cut.describe().startswith("10 of 74 orientations (72 regular, 2 face-aligned), spacing 0.5 cells")


def test_navigation_guide_covers_faces_and_tight_fits_paper_mode_does_not():
    part, opening = _tilted_part()
    raw, _ = _problem(part, {**LONG_FINGERS, "max_opening": opening}, start=[100.0, 26.0, 0.0, opening])
    guided = {"name": "potential_bfs", "params": {"potential": "navigation"}, "time_limit": 10, "seed": 1}
    res = plan(parse_config({**raw, "planner": guided}))
    covered = res.stats["navigation"]
    assert "face-aligned" in covered and "tight-fit centres" in covered
    assert res.grasps
    paper = plan(parse_config({**raw, "planner": {**guided, "params": {"potential": "paper"}}}))
    assert "navigation" not in paper.stats
    # a finer regular step, when asked for (a finger's contact turns by at most a cell)
    finer = {**guided, "params": {"potential": "navigation", "nav_goal_orientations": 144}}
    res = plan(parse_config({**raw, "planner": finer}))
    assert "(144 regular, " in res.stats["navigation"] and res.grasps
