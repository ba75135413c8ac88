"""Motions are free at every instant, whatever the sizes (omplgrasp.motion).

The swept-footprint test must never accept a motion along which some
footprint covers an occupied cell centre, for thick fingers and palms, debris
of one to four cells and long motions; OMPL's ``checkMotion`` must be the
same test; every legal gripper must build a problem.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
from ompl import base as ob
from ompl import geometric as og
from support import dense_collisions, dense_states

from omplgrasp import raster
from omplgrasp.collision import GridCollider
from omplgrasp.gripper import Gripper
from omplgrasp.motion import TOLERANCE, motion_free, sweep_bound
from omplgrasp.ompl.space import interpolate
from omplgrasp.plan import run_problem, verify_path
from omplgrasp.planners import PLANNERS, make_pipeline
from omplgrasp.problem import GraspProblem
from omplgrasp.scene import Scene

#: fingers and palm 14-18 cells thick, as a camera at fine resolution sees them
THICK = Gripper(finger_length=36, finger_thickness=14, palm_thickness=18, min_opening=0, max_opening=44)


def debris_scene(seed: int, n: int = 90, size: int = 240) -> Scene:
    """A disc target in a field of 1-4-cell debris."""
    rng = np.random.default_rng(seed)
    c = size / 2
    target = shapely.Point(c, c).buffer(16, quad_segs=8)
    debris = []
    while len(debris) < n:
        x, y = rng.uniform(0, size, 2)
        s = rng.uniform(0.6, 4.0)
        box = shapely.box(x, y, x + s, y + s)
        if box.distance(target) > 2:
            debris.append(box)
    return Scene.from_polygons(target, debris, shape=(size, size))


def random_free(collider: GridCollider, rng, n: int, lo: float, hi: float) -> np.ndarray:
    g = collider.gripper
    qs = rng.uniform([lo, lo, -math.pi, g.min_opening], [hi, hi, math.pi, g.max_opening], (20 * n, 4))
    return qs[collider.codes(qs) == 0][:n]


def _foot(collider):
    return collider.foot, collider.grid


# -- the grown footprint ----------------------------------------------------------------------


def _part_hulls(qa, qb):
    pa, pb = THICK.templates.place(qa), THICK.templates.place(qb)
    return [shapely.MultiPoint(np.vstack([a, b])).convex_hull for a, b in zip(pa, pb)]


def test_swept_hulls_are_exact_for_translations_and_hold_every_point_within_the_growth():
    scene = debris_scene(0, n=60, size=160)
    collider = GridCollider(scene, THICK)
    occupied = shapely.points(np.argwhere(scene.target | scene.obstacles)[:, ::-1].astype(float))
    rng = np.random.default_rng(1)
    foot = _foot(collider)
    hits = exact = 0
    for _ in range(300):
        qa = rng.uniform([55, 55, -math.pi, 0], [105, 105, math.pi, 44])
        # the plain test when the two places coincide
        plain = raster.footprint_code(foot[0], *qa, foot[1], True)
        assert raster.swept_code(foot[0], qa, qa.copy(), foot[1], 0.0) == plain
        qb = qa + np.append(rng.uniform(-6, 6, 2), [0.0, rng.uniform(-6, 6)])
        qb[3] = np.clip(qb[3], 0, 44)
        hulls = _part_hulls(qa, qb)
        # a translation: the hulls are the swept area, exactly (up to 1e-6 at their edges)
        code = raster.swept_code(foot[0], qa, qb, foot[1], 0.0)
        inside = any(shapely.covers(h.buffer(1e-6), occupied).any() for h in hulls)
        outside = not any(shapely.covers(h.buffer(-1e-6), occupied).any() for h in hulls)
        if inside == (not outside):
            exact += 1
            assert (code != raster.FREE) == inside, (qa, qb)
        # grown by s: every point within s of a hull counts
        s = float(rng.choice([0.2, 1.0, 3.0]))
        grown = raster.swept_code(foot[0], qa, qb, foot[1], s)
        if any((shapely.distance(h, occupied) <= s - 1e-6).any() for h in hulls):
            hits += 1
            assert grown != raster.FREE, (qa, qb, s)
    assert hits > 50 and exact > 250  # the cases do test something


# -- the swept test -----------------------------------------------------------------------------


def _old_style_free(collider, q1, q2, step):
    """States every ``step`` cells of footprint travel only (the test this replaces)."""
    n = max(1, math.ceil(sweep_bound(q1, q2, collider.gripper.radius) / step))
    return bool((collider.codes(interpolate(q1, q2, n)[1:]) == 0).all())


def test_an_accepted_motion_is_free_at_every_instant():
    accepted = refused = sampled_wrongly = 0
    for seed in range(3):
        scene = debris_scene(seed)
        collider = GridCollider(scene, THICK)
        rng = np.random.default_rng(seed)
        qs = random_free(collider, rng, 4000, 40, 200)
        foot = _foot(collider)
        for q1, q2 in zip(qs[0::2], qs[1::2]):
            # short and long motions, all degrees of freedom at once
            q2 = q1 + (q2 - q1) * rng.choice([0.02, 0.05, 0.1, 0.2, 0.5])
            if collider.codes(q2[None])[0] != 0:
                continue
            free, _ = motion_free(*foot, q1, q2)
            n = max(1, math.ceil(sweep_bound(q1, q2, THICK.radius) / 0.05))
            dense_free = bool((collider.codes(interpolate(q1, q2, n)) == 0).all())
            if free:
                accepted += 1
                assert dense_free, (q1.tolist(), q2.tolist())
            else:
                refused += 1
                # checked every (min(t, p) - 1) / 3 cells of travel, as before, some of these pass
                if not dense_free and _old_style_free(collider, q1, q2, (THICK.finger_thickness - 1) / 3):
                    sampled_wrongly += 1
    assert accepted > 200 and refused > 20
    assert sampled_wrongly > 0  # the scenes have motions that sampled states miss


def test_near_misses_are_accepted():
    """A finger sliding past a single cell is free however little room it has
    (a translation is decided exactly); one rotating past it is free with
    more than the tolerance to spare; either is refused when it touches."""
    target = np.zeros((120, 120), bool)
    target[60, 100] = True
    obstacles = np.zeros_like(target)
    obstacles[50, 60] = True
    scene = Scene.from_masks(target, obstacles)
    gripper = Gripper(finger_length=20, finger_thickness=8, palm_thickness=6, min_opening=0, max_opening=20)
    collider = GridCollider(scene, gripper)
    foot = _foot(collider)
    # finger 2 spans u in [d/2, d/2 + 8] = [10, 18] at theta = 0: its outer face at x = cx + 18
    for gap, free in [(0.3, True), (1e-3, True), (-0.3, False)]:
        cx = 60 - 18 - gap
        got, tests = motion_free(*foot, np.array([cx, 20.0, 0.0, 20.0]), np.array([cx, 90.0, 0.0, 20.0]))
        assert got is free and tests == 1, gap
    # a rotation about the grasp centre, the farthest corner (the palm's) passing the cell
    t = gripper.templates
    u = t.u0 + t.sg * 10.0
    used = np.arange(u.shape[1]) < t.nv[:, None]
    k = np.unravel_index(np.argmax(np.where(used, np.hypot(u, t.v), 0)), u.shape)
    assert math.hypot(u[k], t.v[k]) == pytest.approx(gripper.radius)
    corner = math.atan2(t.v[k], u[k])
    for gap, free in [(4 * TOLERANCE, True), (-0.2, False)]:
        cx = 60.0 - (gripper.radius + gap)
        q1 = np.array([cx, 50.0, -corner - 0.3, 20.0])
        q2 = np.array([cx, 50.0, -corner + 0.3, 20.0])
        got, _ = motion_free(*foot, q1, q2)
        assert got is free, gap
        assert (len(dense_collisions_of(collider, q1, q2)) == 0) is free


def dense_collisions_of(collider, q1, q2):
    n = max(1, math.ceil(sweep_bound(q1, q2, collider.gripper.radius) / 0.01))
    qs = interpolate(q1, q2, n)
    return qs[collider.codes(qs) != 0]


def test_far_from_everything_a_motion_costs_one_test():
    scene = Scene.from_polygons(shapely.box(10, 10, 14, 14), [], shape=(600, 600))
    collider = GridCollider(scene, THICK)
    q1, q2 = np.array([250.0, 300, 0, 40]), np.array([350.0, 300, 0.5, 10])
    free, tests = motion_free(*_foot(collider), q1, q2)
    assert free and tests == 1


# -- OMPL uses the same test --------------------------------------------------------------------


def test_ompl_check_motion_is_the_swept_test():
    p = GraspProblem(debris_scene(3, n=40), THICK, graspable_contour=False)
    rng = np.random.default_rng(4)
    qs = random_free(p.collider, rng, 2000, 40, 200)
    foot = _foot(p.collider)
    agree = 0
    for q1, q2 in zip(qs[0::2], qs[1::2]):
        q2 = q1 + (q2 - q1) * 0.2
        if p.collider.codes(q2[None])[0] != 0:
            continue
        expected, _ = motion_free(*foot, q1, q2)
        assert p.si.checkMotion(p.state(q1), p.state(q2)) == expected
        agree += 1
    assert agree > 30
    assert p.motion_validator.motions >= agree


@pytest.mark.parametrize("name", ["RRTConnect", "RRTstar", "KPIECE1", "BITstar", "FMT"])
def test_python_motion_validator_is_honoured(name):
    """OMPL pitfall guard: a Python ``ob.MotionValidator`` set on the space
    information is the one OMPL's planners call (a wall at x = 5 below y = 9)."""
    space = ob.RealVectorStateSpace(2)
    bounds = ob.RealVectorBounds(2)
    bounds.setLow(0)
    bounds.setHigh(10)
    space.setBounds(bounds)
    ss = og.SimpleSetup(space)
    si = ss.getSpaceInformation()

    def crosses(a, b):
        return min(a[0], b[0]) < 5 < max(a[0], b[0]) and max(a[1], b[1]) < 9

    class Wall(ob.MotionValidator):
        calls = 0

        def checkMotion(self, s1, s2, *_):
            Wall.calls += 1
            return not crosses(s1, s2)

    wall = Wall(si)
    si.setMotionValidator(wall)
    ss.setStateValidityChecker(ob.AllValidStateValidityChecker(si))
    start, goal = si.allocState(), si.allocState()
    start[0], start[1], goal[0], goal[1] = 1.0, 1.0, 8.0, 1.0
    ss.setStartAndGoalStates(start, goal, 0.1)
    ss.setPlanner(getattr(og, name)(si))
    solved = ss.solve(ob.timedPlannerTerminationCondition(1.0))
    assert Wall.calls > 0
    if name == "RRTConnect":
        assert solved
    if ss.haveExactSolutionPath():
        path = ss.getSolutionPath()
        pts = [(path.getState(i)[0], path.getState(i)[1]) for i in range(path.getStateCount())]
        assert not any(crosses(a, b) for a, b in zip(pts[:-1], pts[1:]))


# -- planners on thick grippers among debris -------------------------------------------------


def _counted(n):
    calls = iter(range(n))
    return lambda: next(calls, None) is None


def _thick_run(planner: str, seed: int):
    from omplgrasp.config import parse_config

    p = GraspProblem(debris_scene(seed, n=30), THICK, graspable_contour=planner == "potential_bfs")
    starts = random_free(p.collider, np.random.default_rng(seed), 50, 30, 210)
    start = next(q for q in starts if math.hypot(q[0] - 120, q[1] - 120) > 70)
    p.set_start(start)
    params = {"max_grasps": 1} if planner == "potential_bfs" else {}
    cfg = parse_config(
        {
            "scene": {"polygons": {"shape": [240, 240], "target": [[0, 0], [1, 0], [1, 1]]}},
            "start": [float(v) for v in start],
            "planner": {"name": planner, "seed": 1, "time_limit": 60.0, "params": params},
        }
    )
    return p, run_problem(p, cfg, termination=_counted(400 if planner == "potential_bfs" else 20000))


def _assert_free_at_half_cells(p, res):
    assert verify_path(p, res.path) == -1
    assert len(dense_collisions(p, res.path, 0.5)) == 0
    assert len(dense_states(p, res.path, 0.5)) > len(res.path)


@pytest.mark.parametrize("seed", [2, 3, 5, 7])
def test_thick_gripper_paths_of_the_papers_planner_are_free_at_half_cell_steps(seed):
    p, res = _thick_run("potential_bfs", seed)
    assert res.solved, res.reason
    _assert_free_at_half_cells(p, res)


def test_thick_gripper_paths_of_a_two_phase_pipeline_are_free_at_half_cell_steps():
    solved = 0
    for seed in (3, 5, 2):  # OMPL samples at random: check whatever it returns
        p, res = _thick_run("rrtconnect", seed)
        if res.solved:
            solved += 1
            _assert_free_at_half_cells(p, res)
    assert solved >= 1


# -- every legal gripper builds ------------------------------------------------------------------


@pytest.mark.parametrize(
    "sizes",
    [
        dict(finger_length=30, finger_thickness=40, palm_thickness=40, min_opening=0, max_opening=26),
        dict(finger_length=4, finger_thickness=0.5, palm_thickness=0.5, min_opening=10, max_opening=10.01),
        dict(finger_length=200, finger_thickness=1, palm_thickness=90, min_opening=0, max_opening=2),
    ],
)
def test_every_legal_gripper_builds_and_plans(sizes):
    gripper = Gripper(**sizes)
    scene = Scene.from_polygons(shapely.box(580, 580, 592, 620), [], shape=(800, 800))
    start = (300.0, 300.0, 0.0, sizes["max_opening"])
    p = GraspProblem(scene, gripper, start=start)
    a, b = p.state(start), p.state((310.0, 300.0, 0.5, sizes["min_opening"]))
    assert p.si.checkMotion(a, b)
    assert p.space.validSegmentCount(a, b) >= 1
    p.ss.setPlanner(make_pipeline("potential_bfs", p.si, {"seed": 1}))
    status = p.ss.solve(ob.PlannerTerminationCondition(_counted(20)))
    assert status.getStatus() in (
        ob.PlannerStatus.EXACT_SOLUTION,
        ob.PlannerStatus.TIMEOUT,
        ob.PlannerStatus.INFEASIBLE,
    )


def test_every_offered_planner_gets_the_swept_test():
    assert "rrtconnect" in PLANNERS
    p = GraspProblem(debris_scene(5, n=20), THICK, graspable_contour=False)
    assert p.si.getMotionValidator() is p.motion_validator


@pytest.mark.parametrize("shape", [(3, 5), (0, 4), (4, 0), (257, 131)])
def test_row_prefix_sums_are_numpys(shape):
    mask = np.random.default_rng(0).random(shape) < 0.3
    expected = np.zeros((shape[0], shape[1] + 1), np.int32)
    np.cumsum(mask, axis=1, dtype=np.int32, out=expected[:, 1:])
    assert np.array_equal(raster.prefix_rows(mask), expected)
    assert np.array_equal(raster.prefix_rows(mask[:, ::-1]), raster.prefix_rows(mask[:, ::-1].copy()))


def test_every_enumerated_grasp_closes_by_a_free_motion():
    """The two-phase candidates: the closing from the pre-grasp (the hand follows
    the first finger to touch) is free as a motion, not only at its ends, by the
    way the fingers close (nothing lies between the faces but the contacts)."""
    from omplgrasp.candidates import enumerate_grasps

    p = GraspProblem(debris_scene(1, n=60), THICK, graspable_contour=False)
    found = enumerate_grasps(p.checker, p.fields.focus, orientations=12)
    assert found
    for cand in found:
        assert verify_path(p, np.array([cand.pregrasp, cand.q])) == -1


# -- half turns: one angle convention with OMPL's SO2StateSpace --------------------------------
def test_turn_is_the_turn_of_so2_interpolation(rng):
    from omplgrasp.angles import turn, wrap

    so2 = ob.SO2StateSpace()
    a, b, s = so2.allocState(), so2.allocState(), so2.allocState()
    half = math.pi / 2
    pairs = [(-half, half), (half, -half), (0.0, -math.pi), (-math.pi, 0.0), (-3.0, 3.0), (3.0, -3.0)]
    pairs += [tuple(p) for p in wrap(rng.uniform(-math.pi, math.pi, (2000, 2)))]
    for ya, yb in pairs:
        a.value, b.value = ya, yb
        d = turn(ya, yb)
        assert abs(d) <= math.pi and turn(yb, ya) == -d
        for t in (0.25, 0.5, 0.75):
            so2.interpolate(a, b, t, s)
            assert abs(wrap(s.value - (ya + t * d))) < 1e-12, (ya, yb, t)


def half_turn_problem(obstacle: tuple[int, int]) -> GraspProblem:
    """100 x 100 cells, one obstacle cell, a small target far in a corner."""
    target = np.zeros((100, 100), bool)
    target[90:94, 90:94] = True
    obstacles = np.zeros((100, 100), bool)
    obstacles[obstacle[1], obstacle[0]] = True
    g = Gripper(finger_length=20, finger_thickness=4, palm_thickness=4, min_opening=0, max_opening=40)
    return GraspProblem(Scene.from_masks(target, obstacles), g)


@pytest.mark.parametrize("obstacle", [(50, 70), (50, 30)], ids=["below", "above"])
def test_a_half_turn_is_checked_on_the_arc_ompl_interpolates(obstacle):
    """(50, 50, -pi/2, 10) -> (50, 50, +pi/2, 10): the palm sweeps the upper half
    turning one way, the lower half turning the other; an obstacle cell below or
    above makes one of them collide.  checkMotion, both ways, and the path
    verification must say what OMPL's own interpolation (every one of 2001
    states of a -> b, and of b -> a) says."""
    problem = half_turn_problem(obstacle)
    si, space = problem.si, problem.space
    qa, qb = (50.0, 50.0, -math.pi / 2, 10.0), (50.0, 50.0, math.pi / 2, 10.0)
    a, b, s = problem.state(qa), problem.state(qb), si.allocState()
    assert si.isValid(a) and si.isValid(b)
    verdicts = []
    for u, w in ((a, b), (b, a)):
        states_free = True
        for t in np.linspace(0.0, 1.0, 2001):
            space.interpolate(u, w, float(t), s)
            states_free &= si.isValid(s)
        verdicts.append(states_free)
    assert verdicts[0] == verdicts[1]  # OMPL sweeps one arc, whichever way
    ompl_free = verdicts[0]
    assert ompl_free == (obstacle[1] > 50)  # OMPL turns a -> b through theta = 0: palm above
    assert si.checkMotion(a, b) == ompl_free
    assert si.checkMotion(b, a) == ompl_free
    assert (verify_path(problem, np.array([qa, qb])) < 0) == ompl_free
    assert (verify_path(problem, np.array([qb, qa])) < 0) == ompl_free
    path = og.PathGeometric(si, [a, b])
    path.interpolate(40)
    assert all(si.isValid(path.getState(i)) for i in range(path.getStateCount())) == ompl_free


@pytest.mark.parametrize("obstacle", [(30, 50), (70, 50)], ids=["left", "right"])
def test_a_path_is_verified_as_ompl_holds_it(obstacle):
    """theta = +pi is OMPL's -pi: the motion 0 -> +pi, once set in OMPL's states,
    turns by -pi (the palm passes the left, x < 50), and the verification checks
    that arc, not the +pi one (the palm passing the right)."""
    problem = half_turn_problem(obstacle)
    q0, q1 = (50.0, 50.0, 0.0, 10.0), (50.0, 50.0, math.pi, 10.0)
    ompl = problem.si.checkMotion(problem.state(q0), problem.state(q1))
    assert ompl == (obstacle[0] > 50)
    assert (verify_path(problem, np.array([q0, q1])) < 0) == ompl
    assert (verify_path(problem, np.array([q1, q0])) < 0) == ompl
